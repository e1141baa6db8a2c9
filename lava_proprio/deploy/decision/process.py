"""The Decision Process: per-trial output spike counts, the current class and the early flag.

ProcessModel in :mod:`lava_proprio.deploy.decision.models`; the counting itself
is :class:`~lava_proprio.deploy.decision.state.DecisionState`'s (shared with the
batch API).
"""

from __future__ import annotations

import typing as ty

import numpy as np
from lava.magma.core.process.ports.ports import InPort
from lava.magma.core.process.variable import Var

from lava_proprio.deploy.decision.state import HISTORY_FIELDS, STATUS_FIELDS
from lava_proprio.errors import positive_number
from lava_proprio.lava_types import CheckedProcess
from lava_proprio.models.decision import check_horizon


class Decision(CheckedProcess):
    """Accumulates output spikes per trial and decides, every step.

    Parameters
    ----------
    n_classes : int
        Output neurons.
    margin : int or None
        Lead over the runner-up (spikes) that raises the early flag; None
        (default): no early decisions (``lava-proprio run`` passes the margin
        calibrated at export, :attr:`~lava_proprio.deploy.netx_file.ModelInfo.early_margin`).
    trial_input : bool
        Add InPort ``trial_in``: trial index from the source (-1 between
        trials); counts reset when it changes. Without it the stream is cut
        into ``window``-step trials.
    window : int, optional
        Steps per decision window when there is no ``trial_in``.
    labels : array-like, optional
        Label per trial index, for the running accuracy.
    max_trials : int
        Rows of ``history``/``history_counts`` (a ring beyond that).
    reporter : object, optional
        Called from the ProcessModel: ``on_step(status)`` every
        ``reporter.every`` steps, ``on_early(record)``, ``on_end(record)``
        (e.g. :class:`lava_proprio.deploy.report.ConsoleReporter`).
    realtime_hz : float, optional
        Pace steps to the wall clock at this rate and count overruns.
    horizon : int, optional
        Count only the first ``horizon`` steps of each trial (the model's
        decision horizon, :attr:`~lava_proprio.deploy.netx_file.ModelInfo.decision_horizon`);
        None (default): the whole trial.

    Vars
    ----
    status : (8 + n_classes,) ``trial, step, decision, early, early_class,
        early_step, overruns, spikes`` then the per-class counts.
    history : (max_trials, 8) one row per finished trial: ``trial, label,
        decision, early_class, early_step, steps, spikes, margin``.
    history_counts : (max_trials, n_classes) class counts per finished trial.
    n_done : (1,) trials finished.
    """

    def __init__(self, n_classes: int, margin: ty.Optional[int] = None, trial_input: bool = True,
                 window: ty.Optional[int] = None, labels=None, max_trials: int = 1024,
                 reporter=None, realtime_hz: ty.Optional[float] = None,
                 horizon: ty.Optional[int] = None, name: ty.Optional[str] = None):
        if not trial_input and window is None:
            raise ValueError("a Decision without trial_in needs a window (steps)")
        if realtime_hz is not None:
            realtime_hz = positive_number(realtime_hz, "realtime_hz")
        super().__init__(n_classes=int(n_classes), margin=None if margin is None else int(margin),
                         trial_input=bool(trial_input), window=window,
                         labels=None if labels is None else np.asarray(labels, np.int64),
                         max_trials=int(max_trials), reporter=reporter,
                         realtime_hz=realtime_hz, horizon=check_horizon(horizon), name=name)
        self.s_in = InPort(shape=(int(n_classes),))
        self.trial_in = InPort(shape=(1,))  # read only when trial_input
        self.status = Var(shape=(len(STATUS_FIELDS) + int(n_classes),), init=-1)
        self.history = Var(shape=(int(max_trials), len(HISTORY_FIELDS)), init=-1)
        self.history_counts = Var(shape=(int(max_trials), int(n_classes)), init=0)
        self.n_done = Var(shape=(1,), init=0)
