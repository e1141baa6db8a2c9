"""Spindle inputs shared by the encoding tests (a module with a unique name, not conftest)."""

from lava_proprio.encoding.conditioning import calibrate, calibration_from_data, resample
from lava_proprio.encoding.demo import grasp_profile


def grasp_lengths(seed=0):
    """A noisy 3 s grasp profile (four sensors at 350 Hz) as fascicle lengths on the 1 ms grid."""
    raw = grasp_profile(duration_s=3.0, fs=350.0, seed=seed)[None]
    grid, _ = resample(raw, 350.0)
    cal = calibration_from_data(raw)
    length, _ = calibrate(grid[0], cal[:, 0:1], cal[:, 1:2], (0.95, 1.08))
    return length
