"""Lava Processes of the fused network: all layers in one process, and with the Decision inside.

ProcessModels are in :mod:`lava_proprio.deploy.fused_network.models`.
"""

from __future__ import annotations

import typing as ty

import numpy as np
from lava.magma.core.process.ports.ports import InPort, OutPort
from lava.magma.core.process.variable import Var

from lava_proprio.deploy.decision.state import HISTORY_FIELDS, STATUS_FIELDS
from lava_proprio.lava_types import CheckedProcess
from lava_proprio.models.decision import check_horizon


class FusedNetwork(CheckedProcess):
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
        margin = d.get("margin")
        params = dict(n_classes=n_classes, margin=None if margin is None else int(margin),
                      trial_input=bool(trial_input), window=d.get("window"),
                      labels=None if d.get("labels") is None else np.asarray(d["labels"], np.int64),
                      max_trials=int(d.get("max_trials", 1024)), reporter=d.get("reporter"),
                      realtime_hz=d.get("realtime_hz"), horizon=check_horizon(d.get("horizon")))
        if not trial_input and params["window"] is None:
            raise ValueError("a decision without trial_in needs a window (steps)")
        super().__init__(layers, limits=limits, trial_input=trial_input, name=name)
        self.proc_params.overwrite("decision", params)
        self.status = Var(shape=(len(STATUS_FIELDS) + n_classes,), init=-1)
        self.history = Var(shape=(params["max_trials"], len(HISTORY_FIELDS)), init=-1)
        self.history_counts = Var(shape=(params["max_trials"], n_classes), init=0)
        self.n_done = Var(shape=(1,), init=0)
