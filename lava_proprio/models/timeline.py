"""Time grids for early-stage classification (accuracy over time)."""

from __future__ import annotations

import numpy as np

from lava_proprio.errors import whole_number


def time_points(duration_ms: int, step_ms: int = 100) -> np.ndarray:
    """Evaluation times ``step, 2*step, ...`` up to ``duration_ms`` (ms).

    The trial's end is appended when the duration is not a multiple of the
    step, so the last point always uses the whole trial.
    """
    step_ms = whole_number(step_ms, "step_ms")
    duration_ms = whole_number(duration_ms, "duration_ms")
    t = np.arange(step_ms, duration_ms + 1, step_ms, dtype=np.int64)
    if t.size == 0 or t[-1] != duration_ms:
        t = np.append(t, duration_ms)
    return t
