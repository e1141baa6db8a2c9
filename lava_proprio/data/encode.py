"""Adding encoded spikes to a dataset file."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lava_proprio.data import format as F
from lava_proprio.data.dataset_file import DatasetFile, read_dataset
from lava_proprio.data.writer import write_data
from lava_proprio.timebase import grid_steps

__all__ = ["encode_dataset"]


def encode_dataset(path, out=None, seed: int = 0, gamma_dynamic: float = 70.0, gamma_static: float = 70.0,
                   params=None, batch_trials: int = 32, progress: bool = True, *,
                   afferents_per_sensor: int = 1, gamma_spread=0.0) -> str:
    """Encode every trial of a dataset file into spindle spikes and store them.

    Uses :func:`lava_proprio.encoding.encode` with the file's own sample rate,
    calibration and trial lengths. Trial ``k`` draws its Poisson randomness from
    its own stream seeded by ``(seed, k)``, so the result does not depend on
    ``batch_trials`` and one trial can be reproduced alone (and by the Lava
    graph FileSource -> SpindleEncoder). The spikes are ``(trials, 2 * C * N,
    steps)`` in the layout of :class:`~lava_proprio.encoding.Population`, which is
    recorded in the file with the encoder settings (``encoder["layout"]``).

    Parameters
    ----------
    path : str or Path
        Dataset file.
    out : str or Path, optional
        Where to write the encoded dataset; default: replace ``path`` (atomically).
    seed : int
        Base seed of the Poisson spike generation.
    gamma_dynamic, gamma_static : float
        Fusimotor drives in pulses per second (the paper: 70, 70).
    params : SpindleParams, optional
        Model parameters; default Table 1.
    batch_trials : int
        Trials encoded per call (memory vs overhead); a progress bar counts them.
    progress : bool
        Show a tqdm progress bar.
    afferents_per_sensor : int
        Spindles per sensor, N (population coding; 1: the paper's encoder).
    gamma_spread : float or (float, float)
        Half-width (pps) of the drive grid over a sensor's spindles.

    Returns
    -------
    str
        The path written.
    """
    from tqdm import tqdm

    from lava_proprio import __version__
    from lava_proprio.atomic import check_output
    from lava_proprio.encoding import Population, SpindleParams, encode

    params = params if params is not None else SpindleParams()
    population = Population(afferents_per_sensor, gamma_spread)  # bad values: error before reading
    target = path if out is None else out
    with DatasetFile(path) as f:
        device = f.has_spikes and (f.encoder or {}).get(F.ENCODED_ON) == "device"
    if out is None and device:
        raise ValueError(f"{path}: holds the spikes its board encoded (record --encoding device), which "
                         f"cannot be made again; encode into another file (--out)")
    check_output(target)  # before the encoding, not after
    data = read_dataset(path, spikes=False)
    try:  # a spread that makes a drive negative: error before any encoding
        layout = population.layout(data.n_channels, gamma_dynamic, gamma_static)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    n = data.n_trials
    steps = grid_steps(data.lengths, data.sample_rate_hz)
    n_steps = int(grid_steps(data.raw.shape[2], data.sample_rate_hz))
    width = population.n_outputs(data.n_channels)
    spikes = np.zeros((n, width, n_steps), dtype=bool)
    batch_trials = max(1, int(batch_trials))
    with tqdm(total=n, desc=f"encode {path}", unit="trial", disable=not progress, leave=False) as bar:
        for start in range(0, n, batch_trials):
            stop = min(start + batch_trials, n)
            kwargs = dict(calibration=data.calibration, seed=seed, gamma_dynamic=gamma_dynamic,
                          gamma_static=gamma_static, params=params, lengths=data.lengths[start:stop],
                          afferents_per_sensor=population.n, gamma_spread=population.gamma_spread,
                          trial_offset=start)
            s = np.asarray(encode(data.raw[start:stop], data.sample_rate_hz, **kwargs), dtype=bool)
            if s.shape != (stop - start, width, n_steps):
                raise ValueError(f"{path}: encoder returned spikes of shape {s.shape}, expected "
                                 f"{(stop - start, width, n_steps)}")
            spikes[start:stop] = s
            bar.update(stop - start)
    encoder = {
        "function": "lava_proprio.encoding.encode",
        "seed": int(seed),
        "gamma_dynamic": float(gamma_dynamic),
        "gamma_static": float(gamma_static),
        "afferents_per_sensor": population.n,
        "gamma_spread": list(population.gamma_spread),
        "layout": layout,
        "params": params.to_dict() if hasattr(params, "to_dict") else params,
        "calibration": np.asarray(data.calibration).tolist(),
        "sample_rate_hz": data.sample_rate_hz,
        "lava_proprio_version": __version__,
    }
    encoded = replace(data, spikes=spikes, spike_lengths=steps, encoder=encoder)
    return write_data(target, encoded)
