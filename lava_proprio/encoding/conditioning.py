"""Input conditioning: validation, calibration onto fascicle length, resampling.

The same functions serve the batch encoder and the streaming one, so a
reading becomes the same length (to the last bit) on either path:

* :func:`calibrate` maps a channel's (min, max) reading linearly onto
  ``params.length_range`` ([0.95, 1.08] L0 by default) and clips outside it;
* :func:`resample_indices` (:func:`lava_proprio.timebase.hold_indices`) brings
  samples at any rate ``fs`` onto the 1 ms grid by a causal zero-order hold: step ``n`` (the millisecond starting at
  ``n`` ms) holds sample ``floor(n * fs / 1000)``, the latest sample whose
  time stamp ``k / fs`` is not after the step;
* velocity and acceleration are not taken here but inside the kernel, from
  the smoothed length (see :mod:`lava_proprio.encoding.kernel`).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from lava_proprio.timebase import grid_steps, hold_indices

#: Step of the output grid (s).
DT = 1e-3


def check_fs(fs) -> float:
    """``fs`` as a float, or ValueError unless it is a finite rate > 0 Hz."""
    try:
        value = float(fs)
    except (TypeError, ValueError):
        raise ValueError(f"fs must be a sample rate in Hz (a number > 0), got {fs!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"fs must be a finite sample rate > 0 Hz, got {fs!r}")
    return value


def check_raw(raw) -> np.ndarray:
    """``raw`` as float64 (trials, channels, samples), or ValueError."""
    arr = np.asarray(raw)
    if arr.ndim != 3:
        hint = " (for one trial pass raw[None])" if arr.ndim == 2 else ""
        raise ValueError(f"raw must have rank 3 (trials, channels, samples), got shape "
                         f"{arr.shape} (rank {arr.ndim}){hint}")
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise ValueError(f"raw must hold numbers, got dtype {arr.dtype}")
    if np.issubdtype(arr.dtype, np.complexfloating):
        raise ValueError("raw must hold real numbers, got complex values")
    if 0 in arr.shape:
        raise ValueError(f"raw must have at least one trial, channel and sample, got shape {arr.shape}")
    return np.asarray(arr, dtype=np.float64)


def check_lengths(lengths, n_trials: int, n_samples: int) -> np.ndarray:
    """Valid samples per trial as int64 (n_trials,), or ValueError naming the trial."""
    if lengths is None:
        return np.full(n_trials, n_samples, dtype=np.int64)
    arr = np.asarray(lengths)
    if arr.shape != (n_trials,):
        raise ValueError(f"lengths must have one entry per trial, shape ({n_trials},), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            bad = int(np.flatnonzero(~np.isfinite(arr) | (arr != np.round(arr)))[0])
            raise ValueError(f"lengths[trial {bad}] must be a whole number of samples, got {arr[bad]!r}")
    arr = arr.astype(np.int64)
    bad = np.flatnonzero((arr < 1) | (arr > n_samples))
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"lengths[trial {k}] = {arr[k]} is outside 1..{n_samples} (samples per trial)")
    return arr


def check_finite(raw: np.ndarray, lengths: np.ndarray, trial_offset: int = 0) -> None:
    """ValueError naming trial, channel and sample of the first NaN/inf reading."""
    n_samples = raw.shape[2]
    valid = np.arange(n_samples)[None, None, :] < lengths[:, None, None]
    bad = ~np.isfinite(raw) & valid
    if bad.any():
        k, c, s = (int(v) for v in np.argwhere(bad)[0])
        kind = "NaN" if np.isnan(raw[k, c, s]) else "infinite"
        raise ValueError(f"raw reading of trial {k + trial_offset}, channel {c}, sample {s} is {kind} "
                         f"({int(bad.sum())} non-finite readings in all)")


def check_calibration(calibration, n_channels: int) -> np.ndarray:
    """``calibration`` as float64 (channels, 2) of (min, max), or ValueError naming the channel."""
    cal = np.asarray(calibration, dtype=np.float64) if calibration is not None else None
    if cal is None or cal.ndim != 2 or cal.shape[1] != 2:
        raise ValueError(f"calibration must be (channels, 2) of (min, max) readings, got "
                         f"{None if cal is None else cal.shape}")
    if cal.shape[0] != n_channels:
        raise ValueError(f"calibration has {cal.shape[0]} channels but the input has {n_channels} "
                         f"(channels 0..{n_channels - 1})")
    for c in range(n_channels):
        lo, hi = cal[c]
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"calibration of channel {c} must be finite, got (min={lo}, max={hi})")
        if lo >= hi:
            raise ValueError(f"calibration of channel {c}: min {lo} must be < max {hi}")
    return cal


def calibration_from_data(raw, lengths=None) -> np.ndarray:
    """Per-channel (min, max) over all trials' valid samples, (channels, 2).

    Raises ValueError for a channel whose readings are all equal (nothing to
    map onto the length range; pass ``calibration`` explicitly).
    """
    raw = check_raw(raw)
    lengths = check_lengths(lengths, raw.shape[0], raw.shape[2])
    valid = np.arange(raw.shape[2])[None, None, :] < lengths[:, None, None]
    check_finite(raw, lengths)
    lo = np.where(valid, raw, np.inf).min(axis=(0, 2))
    hi = np.where(valid, raw, -np.inf).max(axis=(0, 2))
    for c in range(raw.shape[1]):
        if not lo[c] < hi[c]:
            raise ValueError(f"channel {c} is constant ({lo[c]}) in the data, so no calibration can be "
                             f"taken from it: pass calibration=(channels, 2) explicitly")
    return np.stack([lo, hi], axis=1)


def calibrate(readings: np.ndarray, cal_min: np.ndarray, cal_max: np.ndarray,
              length_range: tuple, out: Optional[np.ndarray] = None) -> tuple:
    """Map readings onto fascicle length (L0) and clip to ``length_range``.

    Parameters
    ----------
    readings : ndarray (..., channels[, steps])
        Sensor readings; ``cal_min``/``cal_max`` broadcast against them.
    cal_min, cal_max : ndarray
        Calibration (min, max reading) per channel, shaped to broadcast.
    length_range : (float, float)
        Target interval in L0.
    out : ndarray, optional
        Where to write the lengths.

    Returns
    -------
    lengths : ndarray
        ``lo + (x - min) / (max - min) * (hi - lo)``, clipped to [lo, hi].
    clipped : ndarray of bool
        Where the reading was outside the calibration range.
    """
    lo, hi = length_range
    lengths = np.subtract(readings, cal_min, out=out)
    lengths /= (cal_max - cal_min)
    lengths *= (hi - lo)
    lengths += lo
    clipped = (lengths < lo) | (lengths > hi)
    np.maximum(lengths, lo, out=lengths)  # = np.clip, without its per-call overhead
    np.minimum(lengths, hi, out=lengths)
    return lengths, clipped


#: Sample index held at each 1 ms step: the time base's causal zero-order hold.
resample_indices = hold_indices


def resample(raw: np.ndarray, fs: float, lengths: Optional[np.ndarray] = None) -> tuple:
    """Zero-order hold of (trials, channels, samples) onto the 1 ms grid.

    Returns ``(grid, steps)``: grid (trials, channels, total_steps) readings and
    valid steps per trial; after a trial's end its last valid reading is held.
    """
    n_trials, _, n_samples = raw.shape
    lengths = check_lengths(lengths, n_trials, n_samples)
    total = int(grid_steps(n_samples, fs))
    idx = hold_indices(total, fs)
    idx = np.minimum(idx[None, :], lengths[:, None] - 1)  # hold the last valid sample
    grid = np.take_along_axis(raw, idx[:, None, :], axis=2)
    return grid, grid_steps(lengths, fs)
