"""The time base: readings sampled at ``fs`` Hz against Lava's 1 ms step grid.

The lowest layer of the package (it imports nothing of it): the encoder, the
file replay, the dataset writers, the models' accuracy-over-time and the netx
export all count samples, steps and milliseconds through these functions, so a
trial lasts as many steps on every path.

One step is one millisecond (``DT_MS``). A tiny guard (1e-9) keeps an exact
integer from flooring one low through rounding, e.g. 2100 samples at 350 Hz
-> 6000 steps.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DT_MS", "EPS", "MAX_AXON_DELAY", "duration_ms", "grid_steps", "hold_indices", "samples_by"]

DT_MS = 1.0   # one Lava step, in ms
EPS = 1e-9    # guards exact integers against flooring one low
#: The longest axonal delay, in steps, that netx builds and Loihi 2's synapses hold: the
#: SNNs learn delays within it and the deployed network runs them.
MAX_AXON_DELAY = 62


def grid_steps(n_samples, fs: float):
    """Steps on the 1 ms grid covered by ``n_samples`` readings at ``fs`` Hz (floored).

    Works elementwise on arrays (int64 result); ``int(grid_steps(n, fs))`` for one count.
    """
    return np.floor(np.asarray(n_samples, dtype=np.float64) * (1000.0 / float(fs)) + EPS).astype(np.int64)


def duration_ms(n_samples: int, fs: float) -> int:
    """Whole milliseconds (= steps) that ``n_samples`` readings at ``fs`` Hz last."""
    return int(grid_steps(int(n_samples), fs))


def hold_indices(n_steps: int, fs: float) -> np.ndarray:
    """Index of the reading visible at each 1 ms step (causal zero-order hold).

    Step ``n`` (at ``n`` ms) holds reading ``floor(n * fs / 1000)``: the latest one
    whose time stamp ``k / fs`` is not after ``n`` ms, so a step never sees a
    reading from its future.
    """
    return np.floor(np.arange(int(n_steps), dtype=np.float64) * float(fs) / 1000.0).astype(np.int64)


def samples_by(t_ms, fs: float) -> np.ndarray:
    """Number of readings taken by time ``t_ms`` at ``fs`` Hz (at least 1)."""
    n = np.floor(np.asarray(t_ms, dtype=np.float64) * float(fs) / 1000.0 + EPS)
    return np.maximum(n.astype(np.int64), 1)
