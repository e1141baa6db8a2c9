"""Decisions from output spikes as they arrive (numpy; used by the Decision process).

The rule is the torch models' (:mod:`lava_proprio.models.decision`, the same
:func:`~lava_proprio.models.decision.leading`): the class whose output neuron
has spiked most since the trial began, the lowest index on ties, no class
(-1) before the first output spike. An *early* decision is taken the first
time the leading count is ``margin`` spikes ahead of the runner-up; it is
latched for the rest of the trial. ``margin=None`` takes no early decisions
(what ``lava-proprio run`` does when the exported model holds no calibrated
margin, see :func:`~lava_proprio.models.decision.calibrate_margin`). A
``horizon`` stops the count after that many steps of a trial (the model's
decision horizon, :func:`~lava_proprio.models.decision.decisions_at`): later
spikes are not counted and the decision stays the one at the horizon.
"""

from __future__ import annotations

import numpy as np

from lava_proprio.errors import whole_number
from lava_proprio.models.decision import NO_CLASS, check_horizon, leading as _leading

#: Columns of :attr:`DecisionState.status`, before the per-class counts.
STATUS_FIELDS = ("trial", "step", "decision", "early", "early_class", "early_step",
                 "overruns", "spikes")
#: Columns of one finished trial's row in the history.
HISTORY_FIELDS = ("trial", "label", "decision", "early_class", "early_step", "steps",
                  "spikes", "margin")
__all__ = ["DecisionState", "decide_batch", "leading", "NO_CLASS", "STATUS_FIELDS", "HISTORY_FIELDS"]


def leading(counts) -> tuple[int, int]:
    """``(class, margin)`` of one count vector as ints (:func:`lava_proprio.models.decision.leading`)."""
    k, m = _leading(counts)
    return int(k), int(m)


class DecisionState:
    """Per-trial spike counting with an early-decision flag.

    Parameters
    ----------
    n_classes : int
        Output neurons.
    margin : int or None
        Lead (in spikes) over the runner-up that raises the early flag;
        None: never decide early.
    labels : array-like, optional
        Label of each trial index (for accuracy); -1 where unknown.
    window : int, optional
        Without trial boundaries (live sensors): restart the count every
        ``window`` steps, each window counting as a trial.
    max_trials : int
        Rows of the history (a ring for longer runs).
    horizon : int, optional
        Count only the first ``horizon`` steps of each trial (or window);
        None: all of them.
    """

    def __init__(self, n_classes: int, margin: int = 8, labels=None, window: int | None = None,
                 max_trials: int = 1024, horizon: int | None = None):
        self.n_classes = whole_number(n_classes, "n_classes")
        self.margin = None if margin is None else whole_number(margin, "margin")  # in spikes
        self.labels = None if labels is None else np.asarray(labels, np.int64)
        self.window = None if window is None else whole_number(window, "window")
        self.horizon = check_horizon(horizon)
        self.max_trials = int(max_trials)
        self.history = np.full((self.max_trials, len(HISTORY_FIELDS)), -1, np.int64)
        self.history_counts = np.zeros((self.max_trials, self.n_classes), np.int64)
        self.n_done = 0
        self.overruns = 0
        self._trial = -1
        self._windows = 0
        self._start(-1)

    # -- state ---------------------------------------------------------------
    def _start(self, trial: int) -> None:
        self._trial = int(trial)
        self.counts = np.zeros(self.n_classes, np.int64)
        self.step_in_trial = 0
        self.decision = NO_CLASS
        self.early = False
        self.early_class = NO_CLASS
        self.early_step = -1

    def label_of(self, trial: int) -> int:
        if self.labels is None or trial < 0 or trial >= self.labels.size:
            return -1
        return int(self.labels[trial])

    def _finish(self) -> dict:
        """Write the running trial to the history; returns its record."""
        k, m = leading(self.counts)
        row = np.array([self._trial, self.label_of(self._trial), k, self.early_class,
                        self.early_step, self.step_in_trial, int(self.counts.sum()), m], np.int64)
        slot = self.n_done % self.max_trials
        self.history[slot] = row
        self.history_counts[slot] = self.counts
        self.n_done += 1
        return dict(zip(HISTORY_FIELDS, row.tolist()))

    @property
    def trial(self) -> int:
        return self._trial

    @property
    def status(self) -> np.ndarray:
        head = [self._trial, self.step_in_trial, self.decision, int(self.early),
                self.early_class, self.early_step, self.overruns, int(self.counts.sum())]
        return np.concatenate([np.array(head, np.int64), self.counts])

    def confidence(self) -> float:
        """Share of the trial's output spikes on the leading class."""
        total = self.counts.sum()
        return 0.0 if total == 0 or self.decision < 0 else float(self.counts[self.decision] / total)

    # -- one step --------------------------------------------------------------
    def update(self, spikes, trial: int | None = None) -> list[tuple[str, dict]]:
        """Count one step's output spikes.

        Parameters
        ----------
        spikes : array-like (n_classes,)
            This step's output spikes (non-zero = spike).
        trial : int, optional
            Index of the trial being played (-1 between trials); None when the
            source gives no boundaries (then ``window`` splits the stream).

        Returns
        -------
        list of (event, record)
            'end' (a trial finished: its history record), 'early' (the early
            flag rose this step), in that order.
        """
        events = []
        if trial is None:
            if self.window is not None and self.step_in_trial >= self.window:
                events.append(("end", self._finish()))
                self._windows += 1
                self._start(self._windows)
            elif self._trial < 0:
                self._start(0)
        elif int(trial) != self._trial:
            if self._trial >= 0:
                events.append(("end", self._finish()))
            self._start(int(trial))
        if self._trial < 0:
            return events
        s = np.asarray(spikes).reshape(-1)
        counting = self.horizon is None or self.step_in_trial < self.horizon
        if counting and s.any():
            self.counts += s != 0
        self.step_in_trial += 1
        k, m = leading(self.counts)
        self.decision = k
        if not self.early and self.margin is not None and k >= 0 and m >= self.margin:
            self.early = True
            self.early_class = k
            self.early_step = self.step_in_trial
            events.append(("early", {"trial": self._trial, "class": k,
                                     "step": self.step_in_trial, "margin": m}))
        return events

    def flush(self) -> dict | None:
        """Close the running trial (end of a run); returns its record."""
        if self._trial < 0 or self.step_in_trial == 0:
            return None
        rec = self._finish()
        self._start(-1)
        return rec

    def finished(self) -> tuple[np.ndarray, np.ndarray]:
        """History rows and class counts of the finished trials, oldest first."""
        n = min(self.n_done, self.max_trials)
        order = (np.arange(n) + max(0, self.n_done - self.max_trials)) % self.max_trials
        return self.history[order], self.history_counts[order]


def decide_batch(output_spikes: np.ndarray, margin: int | None = 8, horizon: int | None = None) -> dict:
    """The Decision rule (with ``margin`` and ``horizon``) applied to whole trials (N, n_classes, T) at once.

    Returns dict of arrays: 'decision', 'early_class', 'early_step', 'counts'.
    """
    out = np.asarray(output_spikes)
    if out.ndim != 3:
        raise ValueError(f"expected (trials, classes, steps), got {out.shape}")
    st = DecisionState(out.shape[1], margin=margin, max_trials=max(1, out.shape[0]), horizon=horizon)
    for n in range(out.shape[0]):
        for t in range(out.shape[2]):
            st.update(out[n, :, t], trial=n)
    st.flush()
    hist, counts = st.finished()
    return {"decision": hist[:, 2], "early_class": hist[:, 3], "early_step": hist[:, 4],
            "counts": counts}
