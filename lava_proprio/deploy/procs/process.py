"""Lava Processes of the deployment graph: the fused network and Decision.

ProcessModels are in :mod:`lava_proprio.deploy.models`.
"""

from __future__ import annotations

import typing as ty

import numpy as np
from lava.magma.core.process.ports.ports import InPort, OutPort
from lava.magma.core.process.process import AbstractProcess
from lava.magma.core.process.variable import Var

from lava_proprio.deploy.decision import HISTORY_FIELDS, STATUS_FIELDS


class FusedNetwork(AbstractProcess):
    """All layers of an exported SNN in one Process.

    Runs :class:`~lava_proprio.deploy.fixed_point.FixedPointNetwork`, the
    same integer arithmetic as netx's per-layer Dense + LIF/RF_IZ processes
    (and SLAYER's fixed-point forward pass), one Lava step per time step, at
    the runtime cost of one process instead of two per layer.

    Parameters
    ----------
    layers : list of LayerSpec
        From :func:`lava_proprio.deploy.netx_file.load_layers`.
    limits : {'slayer', 'loihi'}
        State limits (see FixedPointNetwork).
    trial_input : bool
        Add InPort ``trial_in`` (shape (1,)): the state is reset whenever the
        trial index it carries changes, so each trial starts from rest as in
        training.

    Ports
    -----
    inp : InPort (n_inputs,)  input spikes
    out : OutPort (n_outputs,)  output spikes
    trial_in : InPort (1,)  optional trial index (-1 between trials)
    """

    def __init__(self, layers, limits: str = "slayer", trial_input: bool = False,
                 name: ty.Optional[str] = None):
        super().__init__(layers=list(layers), limits=limits, trial_input=bool(trial_input),
                         name=name)
        n_in, n_out = layers[0].n_in, layers[-1].n_out
        self.inp = InPort(shape=(n_in,))
        self.out = OutPort(shape=(n_out,))
        # always declared (a ProcessModel's ports are static); unused unless trial_input
        self.trial_in = InPort(shape=(1,))
        # output spikes per neuron since the start (cheap to keep, handy to read)
        self.spike_count = Var(shape=(n_out,), init=0)


class Decision(AbstractProcess):
    """Accumulates output spikes per trial and decides, every step.

    Parameters
    ----------
    n_classes : int
        Output neurons.
    margin : int
        Lead over the runner-up (spikes) that raises the early flag.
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

    Vars
    ----
    status : (8 + n_classes,) ``trial, step, decision, early, early_class,
        early_step, overruns, spikes`` then the per-class counts.
    history : (max_trials, 8) one row per finished trial: ``trial, label,
        decision, early_class, early_step, steps, spikes, margin``.
    history_counts : (max_trials, n_classes) class counts per finished trial.
    n_done : (1,) trials finished.
    """

    def __init__(self, n_classes: int, margin: int = 8, trial_input: bool = True,
                 window: ty.Optional[int] = None, labels=None, max_trials: int = 1024,
                 reporter=None, realtime_hz: ty.Optional[float] = None,
                 name: ty.Optional[str] = None):
        if not trial_input and window is None:
            raise ValueError("a Decision without trial_in needs a window (steps)")
        if realtime_hz is not None and realtime_hz <= 0:
            raise ValueError(f"realtime_hz must be positive, got {realtime_hz}")
        super().__init__(n_classes=int(n_classes), margin=int(margin),
                         trial_input=bool(trial_input), window=window,
                         labels=None if labels is None else np.asarray(labels, np.int64),
                         max_trials=int(max_trials), reporter=reporter,
                         realtime_hz=realtime_hz, name=name)
        self.s_in = InPort(shape=(int(n_classes),))
        self.trial_in = InPort(shape=(1,))  # read only when trial_input
        self.status = Var(shape=(len(STATUS_FIELDS) + int(n_classes),), init=-1)
        self.history = Var(shape=(int(max_trials), len(HISTORY_FIELDS)), init=-1)
        self.history_counts = Var(shape=(int(max_trials), int(n_classes)), init=0)
        self.n_done = Var(shape=(1,), init=0)


class DecidingNetwork(FusedNetwork):
    """:class:`FusedNetwork` and :class:`Decision` in one Process.

    On a CPU every Lava process costs a runtime round trip and its channels
    per step; merging the last two stages of the graph saves one process and
    two channels. The network and the decision are the same code as in the
    separate Processes (tests show identical results). Takes the parameters of
    both (``decision`` holds Decision's keyword arguments) and has both sets of
    ports and Vars (``out`` stays available for probing).
    """

    def __init__(self, layers, limits: str = "slayer", trial_input: bool = False,
                 decision: ty.Optional[dict] = None, name: ty.Optional[str] = None):
        d = dict(decision or {})
        n_classes = layers[-1].n_out
        params = dict(n_classes=n_classes, margin=int(d.get("margin", 8)),
                      trial_input=bool(trial_input), window=d.get("window"),
                      labels=None if d.get("labels") is None else np.asarray(d["labels"], np.int64),
                      max_trials=int(d.get("max_trials", 1024)), reporter=d.get("reporter"),
                      realtime_hz=d.get("realtime_hz"))
        if not trial_input and params["window"] is None:
            raise ValueError("a decision without trial_in needs a window (steps)")
        super().__init__(layers, limits=limits, trial_input=trial_input, name=name)
        self.proc_params.overwrite("decision", params)
        self.status = Var(shape=(len(STATUS_FIELDS) + n_classes,), init=-1)
        self.history = Var(shape=(params["max_trials"], len(HISTORY_FIELDS)), init=-1)
        self.history_counts = Var(shape=(params["max_trials"], n_classes), init=0)
        self.n_done = Var(shape=(1,), init=0)
