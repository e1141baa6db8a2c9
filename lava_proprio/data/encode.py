"""Adding encoded spikes to a dataset file, and drawing them again with other seeds."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lava_proprio.data import format as F
from lava_proprio.data.dataset_file import DatasetFile, read_dataset
from lava_proprio.data.writer import write_data
from lava_proprio.timebase import grid_steps

__all__ = ["encode_dataset", "encoder_draws"]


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
    from lava_proprio import __version__
    from lava_proprio.atomic import check_output
    from lava_proprio.encoding import Population, SpindleParams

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
    steps = grid_steps(data.lengths, data.sample_rate_hz)
    spikes, = _encode_trials(data, path, [seed], params, gamma_dynamic, gamma_static, population,
                             batch_trials=batch_trials, progress=progress, desc=f"encode {path}")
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


def _encode_trials(data, path, seeds, params, gamma_dynamic, gamma_static, population, rows=None,
                   batch_trials: int = 32, progress: bool = False, desc: str = "encode") -> list:
    """One spike array (len(rows), 2CN, steps) per seed of ``seeds``: ``data``'s trials ``rows``
    (default all) as :func:`encode_dataset` stores them with that seed; trial ``k`` draws from
    ``(seed, k)`` whichever rows are asked for. The spindles are integrated once for all seeds."""
    from tqdm import tqdm

    from lava_proprio.encoding import encode_draws

    seeds = list(seeds)
    rows = np.arange(data.n_trials) if rows is None else np.asarray(rows, dtype=np.int64).reshape(-1)
    n_steps = int(grid_steps(data.raw.shape[2], data.sample_rate_hz))
    width = population.n_outputs(data.n_channels)
    draws = [np.zeros((len(rows), width, n_steps), dtype=bool) for _ in seeds]
    wanted = np.zeros(data.n_trials, dtype=bool)
    wanted[rows] = True
    where = {int(k): i for i, k in enumerate(rows)}
    batch_trials = max(1, int(batch_trials))
    with tqdm(total=len(rows), desc=desc, unit="trial", disable=not progress, leave=False) as bar:
        for start in range(0, data.n_trials, batch_trials):
            stop = min(start + batch_trials, data.n_trials)
            if not wanted[start:stop].any():
                continue
            kwargs = dict(calibration=data.calibration, gamma_dynamic=gamma_dynamic,
                          gamma_static=gamma_static, params=params, lengths=data.lengths[start:stop],
                          afferents_per_sensor=population.n, gamma_spread=population.gamma_spread,
                          trial_offset=start)
            batch = encode_draws(data.raw[start:stop], data.sample_rate_hz, seeds, **kwargs)
            for spikes, s in zip(draws, batch):
                s = np.asarray(s, dtype=bool)
                if s.shape != (stop - start, width, n_steps):
                    raise ValueError(f"{path}: encoder returned spikes of shape {s.shape}, expected "
                                     f"{(stop - start, width, n_steps)}")
                for k in np.flatnonzero(wanted[start:stop]) + start:
                    spikes[where[int(k)]] = s[k - start]
            bar.update(int(wanted[start:stop].sum()))
    return draws


def check_redrawable(data, what: str = "other draws") -> None:
    """A ValueError naming the file when its spikes cannot be drawn again (:func:`encoder_draws`)."""
    enc = data.encoder or {}
    if data.spikes is None or enc.get("function") != "lava_proprio.encoding.encode" or enc.get(F.ENCODED_ON) == "device":
        name = getattr(data, "path", None) or "the dataset"
        raise ValueError(f"{name}: {what} need spikes that lava_proprio.encoding.encode made from the file's "
                         f"readings (encode_dataset records its settings), and these were not; train on the "
                         f"stored spikes alone (spike_draws=1, --spike-draws 1)")


def encoder_draws(data, n_draws: int, rows=None, progress: bool = False) -> list:
    """Other draws of a dataset's encoded spikes: its trials encoded again with other seeds.

    The encoder is stochastic (Poisson spikes): a trial's stored spikes are one
    draw of many equally likely ones. Training on a fresh draw every epoch
    (``train_torch(x_draws=...)``, the protocol's ``spike_draws``) keeps a
    network from learning one draw's noise.

    Parameters
    ----------
    data : ProprioData
        A dataset read with its raw readings and its spikes, encoded by
        :func:`encode_dataset` (the settings it recorded are reused).
    n_draws : int
        Draws in all, counting the stored one; ``n_draws - 1`` are made.
    rows : array of int, optional
        The trials to encode (default all).
    progress : bool
        A tqdm bar over the trials.

    Returns
    -------
    list of ndarray of bool (len(rows), channels, steps)
        Draw ``r`` (1 .. n_draws - 1) is what ``encode_dataset(seed=S + r)``
        would store for those trials, ``S`` being the file's encoder seed.
    """
    from lava_proprio.encoding import Population, SpindleParams

    n_draws = int(n_draws)
    if n_draws < 1:
        raise ValueError(f"n_draws must be at least 1, got {n_draws}")
    if n_draws == 1:
        return []
    check_redrawable(data)
    name = getattr(data, "path", None) or "the dataset"
    enc = data.encoder
    params = SpindleParams.from_dict(enc["params"]) if isinstance(enc.get("params"), dict) else SpindleParams()
    population = Population(int(enc.get("afferents_per_sensor", 1)), enc.get("gamma_spread", 0.0))
    seeds = [int(enc["seed"]) + r for r in range(1, n_draws)]
    draws = _encode_trials(data, name, seeds, params, float(enc["gamma_dynamic"]), float(enc["gamma_static"]),
                           population, rows=rows, progress=progress, desc=f"encoder draws 1-{n_draws - 1}")
    stored = np.asarray(data.spikes).shape[1:]
    if draws[0].shape[1:] != stored:
        raise ValueError(f"{name}: a new draw has shape {draws[0].shape[1:]} per trial, the stored spikes "
                         f"{stored}; encode the file again")
    return draws
