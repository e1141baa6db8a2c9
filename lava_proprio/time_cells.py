"""Elapsed-time afferents ("time cells"): a clock the spiking networks read beside the spindles.

A network read out by whole-trial output spike counts cannot tell *when* in a trial an
afferent rate changed unless some input says how much time has passed. ``TimeCells`` is
that input: ``n_cells`` channels that tile the first ``span`` steps of every trial, cell
``j`` active on ``[start_j, start_{j+1})`` with ``start_j = floor(j * span / n_cells)``
and firing one spike every ``interval`` steps there (the first at ``start_j``); after
``span`` all are silent. It is the spiking form of what a robot's controller knows anyway
(how far its exploration has got: an efference copy of the motor program), and of the
"time cells" of hippocampus and striatum, which fire in sequence after the start of a
trial.

The pattern is deterministic (no random draws), so the batch path (:meth:`spikes`, what the
SNNs prepend to their input in ``forward``) and the streaming path (:meth:`at`, what the
Lava ``SpindleEncoder`` appends to its output each step) are the same function of the step
index and give the same spikes bit for bit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import cached_property

import numpy as np


def _positive_int(value, name: str, minimum: int = 1) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"time cells: {name} must be an int >= {minimum}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class TimeCells:
    """``n_cells`` elapsed-time afferents tiling the first ``span`` steps of a trial.

    Parameters
    ----------
    n_cells : int
        Number of cells (channels), >= 1.
    span : int
        Steps (1 ms) the cells tile, >= n_cells: usually the training trials' length.
    interval : int
        Steps between two spikes of an active cell (10: 100 Hz).
    """

    n_cells: int
    span: int
    interval: int = 10

    def __post_init__(self):
        n = _positive_int(self.n_cells, "n_cells")
        span = _positive_int(self.span, "span", minimum=n)
        _positive_int(self.interval, "interval")
        object.__setattr__(self, "n_cells", n)
        object.__setattr__(self, "span", span)
        object.__setattr__(self, "interval", int(self.interval))

    @cached_property  # the encoder asks every step
    def starts(self) -> np.ndarray:
        """First step of each cell's window (int64, ``n_cells + 1`` entries, the last = ``span``)."""
        return (np.arange(self.n_cells + 1, dtype=np.int64) * self.span) // self.n_cells

    def _active(self, t: np.ndarray) -> np.ndarray:
        """bool (n_cells, len(t)): the spikes at steps ``t`` since the trial's start."""
        t = np.asarray(t, dtype=np.int64).reshape(1, -1)
        starts = self.starts
        lo, hi = starts[:-1, None], starts[1:, None]
        return (t >= lo) & (t < hi) & ((t - lo) % self.interval == 0)

    def spikes(self, n_steps: int) -> np.ndarray:
        """bool (n_cells, n_steps): the cells' spikes over a trial's first ``n_steps`` steps."""
        return self._active(np.arange(_positive_int(n_steps, "n_steps", minimum=0)))

    def at(self, t: int) -> np.ndarray:
        """bool (n_cells,): the cells' spikes at step ``t`` (>= 0) since the trial's start."""
        return self._active(np.array([_positive_int(t, "t", minimum=0)]))[:, 0]

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d) -> "TimeCells | None":
        """A ``TimeCells`` from :meth:`to_dict`'s output; None for None or an empty dict."""
        if not d:
            return None
        unknown = set(d) - {"n_cells", "span", "interval"}
        if unknown:
            raise ValueError(f"time cells: unknown settings {sorted(unknown)}")
        return cls(**{k: int(v) for k, v in d.items()})
