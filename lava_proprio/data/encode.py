"""Adding encoded spikes to a dataset file."""

from __future__ import annotations

import inspect
from dataclasses import replace

import numpy as np

from lava_proprio.data.dataset_file import read_dataset
from lava_proprio.data.writer import write_data
from lava_proprio.timebase import grid_steps

__all__ = ["encode_dataset"]


def encode_dataset(path, out=None, seed: int = 0, gamma_dynamic: float = 70.0, gamma_static: float = 70.0,
                   params=None, batch_trials: int = 32, progress: bool = True) -> str:
    """Encode every trial of a dataset file into spindle spikes and store them.

    Uses :func:`lava_proprio.encoding.encode` with the file's own sample rate,
    calibration and trial lengths. Trial ``k`` draws its Poisson randomness from
    its own stream seeded by ``(seed, k)``, so the result does not depend on
    ``batch_trials`` and one trial can be reproduced alone (and by the Lava
    graph FileSource -> SpindleEncoder).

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

    Returns
    -------
    str
        The path written.
    """
    from tqdm import tqdm

    from lava_proprio import __version__
    from lava_proprio.atomic import check_output
    from lava_proprio.encoding import SpindleParams, encode

    params = params if params is not None else SpindleParams()
    target = path if out is None else out
    check_output(target)  # before the encoding, not after
    data = read_dataset(path, spikes=False)
    n = data.n_trials
    steps = grid_steps(data.lengths, data.sample_rate_hz)
    n_steps = int(grid_steps(data.raw.shape[2], data.sample_rate_hz))
    spikes = np.zeros((n, 2 * data.n_channels, n_steps), dtype=bool)
    accepts = inspect.signature(encode).parameters
    if "trial_offset" not in accepts:  # the encoder seeds per batch: encode all trials in one call
        batch_trials = n
    batch_trials = max(1, int(batch_trials))
    with tqdm(total=n, desc=f"encode {path}", unit="trial", disable=not progress, leave=False) as bar:
        for start in range(0, n, batch_trials):
            stop = min(start + batch_trials, n)
            kwargs = dict(calibration=data.calibration, seed=seed, gamma_dynamic=gamma_dynamic,
                          gamma_static=gamma_static, params=params, lengths=data.lengths[start:stop])
            if "trial_offset" in accepts:
                kwargs["trial_offset"] = start
            s = np.asarray(encode(data.raw[start:stop], data.sample_rate_hz, **kwargs), dtype=bool)
            if s.shape != (stop - start, 2 * data.n_channels, n_steps):
                raise ValueError(f"{path}: encoder returned spikes of shape {s.shape}, expected "
                                 f"{(stop - start, 2 * data.n_channels, n_steps)}")
            spikes[start:stop] = s
            bar.update(stop - start)
    encoder = {
        "function": "lava_proprio.encoding.encode",
        "seed": int(seed),
        "gamma_dynamic": float(gamma_dynamic),
        "gamma_static": float(gamma_static),
        "params": params.to_dict() if hasattr(params, "to_dict") else params,
        "calibration": np.asarray(data.calibration).tolist(),
        "sample_rate_hz": data.sample_rate_hz,
        "lava_proprio_version": __version__,
    }
    encoded = replace(data, spikes=spikes, spike_lengths=steps, encoder=encoder)
    return write_data(target, encoded)
