"""Replaying sampled readings on Lava's 1 ms grid: the schedule of a FileSource.

The numpy side of :class:`~lava_proprio.sensors.FileSource`, usable without Lava
(and tested against it): which trial plays at which step, and which reading is
visible at each step. The step counts and the hold come from
:mod:`lava_proprio.timebase` (re-exported here), the encoder's own rule, so a
replayed trial lasts exactly as many steps as ``encode`` gives it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lava_proprio.timebase import grid_steps, hold_indices

__all__ = ["grid_steps", "hold_indices", "hold_on_grid", "Schedule"]


def hold_on_grid(readings: np.ndarray, fs: float, n_steps: int | None = None) -> np.ndarray:
    """Readings (..., S) at ``fs`` Hz held on the 1 ms grid: (..., n_steps)."""
    readings = np.asarray(readings)
    if n_steps is None:
        n_steps = int(grid_steps(readings.shape[-1], fs))
    idx = np.minimum(hold_indices(n_steps, fs), readings.shape[-1] - 1)
    return readings[..., idx]


@dataclass(frozen=True)
class Schedule:
    """Which trial a FileSource plays at each step.

    Trial ``trials[j]`` plays for ``n_steps[j]`` steps from ``starts[j]``; a pause
    of ``pause_ms`` steps follows each trial except the last. With ``loop`` the
    sequence repeats after a pause; otherwise the source idles (trial -1) after
    the last trial.
    """

    trials: np.ndarray    # file indices, in playing order
    starts: np.ndarray    # first step of each
    n_steps: np.ndarray   # steps of each
    pause_ms: int
    loop: bool = False

    @classmethod
    def build(cls, trials, n_steps, pause_ms: int, loop: bool = False) -> "Schedule":
        trials = np.asarray(trials, dtype=np.int64)
        n_steps = np.asarray(n_steps, dtype=np.int64)
        starts = np.concatenate([[0], np.cumsum(n_steps + int(pause_ms))[:-1]]).astype(np.int64)
        return cls(trials, starts, n_steps, int(pause_ms), bool(loop))

    @property
    def total_steps(self) -> int:
        """Steps to play every trial once (no pause after the last)."""
        return int(self.starts[-1] + self.n_steps[-1])

    @property
    def period(self) -> int:
        """Steps of one pass including the pause after the last trial (the loop period)."""
        return self.total_steps + self.pause_ms

    def locate(self, step: int):
        """``(j, k)`` at a step (0-based): the latest trial started, ``trials[j]``, and
        the steps since it started. It is playing while ``k < n_steps[j]``; after
        that the step is in the pause that follows it (or past the end)."""
        if self.loop:
            step = step % self.period
        j = int(np.searchsorted(self.starts, step, side="right")) - 1
        return j, int(step - self.starts[j])
