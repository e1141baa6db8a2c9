"""Spiking classifiers built from lava-dl SLAYER blocks.

``HybridSNN`` is the paper's network: resonate-and-fire Izhikevich neurons in
the first layer, CUBA leaky integrate-and-fire neurons in the second hidden
layer and the output layer. ``CubaSNN`` is the paper's ablation with CUBA
neurons in all three layers.

The blocks are built the way lava-dl's netx-exportable examples build them:
plain ``slayer.block.<neuron>.Dense`` blocks with their default 8-bit weight
quantisation ``pre_hook_fx`` (so training sees the weights that
``export_hdf5`` writes), no weight normalisation, axonal delays only when asked
for (``axon_delay``), and the one-step inter-layer delay (``delay_shift=True``)
that Loihi/netx applies.

Every neuron and loss parameter is a constructor parameter (saved with the
model, so a reloaded, exported or verified model is the network that was
trained). The defaults are the library's measured configuration
(docs/training.md, "The default network"); :data:`PAPER_NETWORK` holds the
seed paper's (Table II), which ``preset="paper"`` of the protocol uses.
"""

from __future__ import annotations

import inspect
import math
from typing import Sequence

import numpy as np
import torch

from lava_proprio.errors import positive_number, whole_number
from lava_proprio.models.augment import shift_trials
from lava_proprio.models.base import TorchClassifierMixin, check_from_data_settings
from lava_proprio.models.decision import calibrate_horizon, check_horizon, decisions_at
from lava_proprio.models.loss import SpikeRateLoss, check_onset, valid_mask
from lava_proprio.models.utils import check_values, json_like
from lava_proprio.time_cells import TimeCells
from lava_proprio.timebase import MAX_AXON_DELAY

#: The seed paper's network (Table II, labels un-swapped, see docs/training.md) on
#: lava-dl's plain initialisation: what ``preset="paper"`` builds.
PAPER_NETWORK = {
    "hidden": [400, 400],
    "rf_threshold": 1.0, "rf_period": 10.0, "rf_decay": 0.02,
    "cuba_threshold": 1.25, "cuba_current_decay": 0.25, "cuba_voltage_decay": 0.03,
    "true_rate": 0.5, "false_rate": 0.1, "rate_window": None,
    "balance": {}, "hold_balance": False, "input_gain": 1.0, "time_cells": 0,
}
#: The ``cpu`` preset's network, the library's default for training (docs/training.md, "The
#: default network"): 24 time cells give the network the time since the trial's start; both
#: networks get the same CUBA layers and the same data-dependent start, so the ablation
#: differs from the hybrid only in its first layer's neuron type and the initial scale that
#: type needs (``input_gain="default"``: 3 for the resonators, 1 for CUBA, each measured as
#: its type's better one). The loss asks for the target rates in every 1 s window
#: (``rate_window``), so the outputs answer during the trial, not only in its total. The first
#: layer learns at a rate that shrinks with its fan-in beyond the demo's (``first_layer_lr_scale``).
CPU_NETWORK = {
    "time_cells": 24, "time_cell_relay": 1.0,
    "cuba_voltage_decay": 0.03,
    "rf_period": 1000.0, "rf_decay": 0.01, "rf_tau_grad": 0.1, "rf_scale_grad": 3.0,
    "balance": {0: 3.0}, "hold_balance": False, "input_gain": "default",
    "rate_window": 1000,
    # the class asked for from a third of each trial on, every output at the false rate before it: the
    # simulated exploration holds little of the class before its strong grasp (docs/snn-validation.md,
    # "The class's target from a third of the trial")
    "rate_onset": 1 / 3,
    # 1 on the demo's encoding; slower for a wider input (docs/snn-validation.md, "Wider populations")
    "first_layer_lr_scale": "fan_in",
    # Adam's first full-rate steps silenced up to half the layer behind the first (docs/snn-validation.md,
    # "A warm-up of the learning rate")
    "lr_warmup": 30,
}
#: The relay weight of ``time_cell_relay="default"`` per first-layer type: the weight at which a relay
#: fires once for every time-cell spike with the constructor's neuron settings (tests/models/test_relays.py).
RELAY_WEIGHTS = {"rf_iz": 1.0, "cuba": 0.5}
#: The constructor's first layer and memory without time cells (docs/training.md, "The default network").
DEFAULT_RF_PERIOD = 100.0
DEFAULT_RF_DECAY = 0.005
DEFAULT_CUBA_VOLTAGE_DECAY = (0.03, 0.002, 0.002)
#: The first layer's fan-in (inputs and time cells) at which the ``cpu`` preset's learning rate was
#: chosen: the demo's 32 afferents (4 spindles per sensor) and 24 time cells. ``first_layer_lr_scale=
#: "fan_in"`` multiplies the first layer's rate by this over its fan-in, where that is wider.
REFERENCE_FAN_IN = 56
BALANCE_TRIALS = 64  # trials whose mean rates the balanced start uses (enough for a stable mean)
#: The spiking networks' keys. In a dict of SNN parameters, ``"KEY.NAME"`` sets parameter NAME for
#: network KEY alone (``"cuba.balance"``), over a shared ``"NAME"``: see :func:`network_parameters`.
SNN_KEYS = ("hybrid", "cuba")


def split_network_name(name) -> tuple[str | None, str]:
    """``("cuba", "balance")`` for the per-network name ``"cuba.balance"``, ``(None, "balance")``
    for the shared ``"balance"`` (the network part is not checked here)."""
    net, dot, base = str(name).partition(".")
    return (net, base) if dot else (None, net)


def network_parameters(snn: dict | None, key: str) -> dict:
    """The constructor parameters of network ``key`` from a dict of SNN parameters.

    Parameters
    ----------
    snn : dict or None
        Shared parameters (``"balance"``) and per-network ones (``"cuba.balance"``:
        for :class:`CubaSNN` alone), as ``lava-proprio train --snn`` collects them.
    key : str
        The network's key, one of :data:`SNN_KEYS`.

    Returns
    -------
    dict
        The shared parameters with network ``key``'s own in their place; the other
        networks' entries are dropped.

    Raises
    ------
    ValueError
        For a ``"KEY.NAME"`` entry whose KEY is no spiking network.
    """
    shared, own = {}, {}
    for name, value in (snn or {}).items():
        net, base = split_network_name(name)
        if net is None:
            shared[name] = value
        elif net not in SNN_KEYS:
            raise ValueError(f"SNN parameter {name!r}: {net!r} is no spiking network; prefix a parameter "
                             f"with one of {', '.join(k + '.' for k in SNN_KEYS)} to set it for that network alone")
        elif net == key:
            own[base] = value
    return {**shared, **own}


def _per_layer(value, n: int, name: str) -> list[float]:
    """One float per layer from a float or a sequence of ``n`` floats."""
    values = [float(value)] * n if np.isscalar(value) else [float(v) for v in value]
    if len(values) != n:
        raise ValueError(f"{name} needs one value or {n} (one per layer), got {value!r}")
    return values


def _rf_periods(value) -> list[float]:
    """``rf_period`` as one period or a ``(shortest, longest)`` bank, each at least 4 steps."""
    periods = [float(value)] if np.isscalar(value) else [float(v) for v in value]
    if len(periods) not in (1, 2) or min(periods) < 4 or (len(periods) == 2 and not periods[0] < periods[1]):
        raise ValueError(f"rf_period must be a period of at least 4 steps or a pair (shortest, longest) "
                         f"of them, shortest first, got {value!r}")
    return periods


def _nonnegative(value, name: str, expected: str) -> float:
    """``value`` as a float >= 0; else a ValueError saying what ``name`` must be (NaN included)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not number >= 0:  # also rejects NaN
        raise ValueError(f"{name} must be {expected}, got {value!r}")
    return number


#: The constructor's parameters by the kind of value each takes (the words each also takes), so that
#: a value of the wrong kind is refused by name before anything is built: a word where a number
#: belongs would otherwise fail inside ``float()``, and ``bool("no")`` would pass as True.
#: (The factors and the relay weight have their own checks, ``_nonnegative``.)
NUMBER_PARAMS = ("rf_threshold", "rf_decay", "rf_tau_grad", "rf_scale_grad", "cuba_current_decay",
                 "cuba_tau_grad", "cuba_scale_grad", "true_rate", "false_rate", "weight_scale", "dropout",
                 "weight_decay")
NUMBERS_PARAMS = ("rf_period", "cuba_threshold", "cuba_voltage_decay", "axon_delay")  # one, or one per layer
NUMBER_OR_WORD_PARAMS = {"input_gain": ("default",)}
FLAG_PARAMS = {"weight_norm": (), "hold_balance": ("default",)}


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _check_kinds(params: dict) -> None:
    """A ValueError naming the first parameter in ``params`` given a value of the wrong kind."""
    def refuse(name, expected):
        raise ValueError(f"{name} must be {expected}, got {params[name]!r}")

    def words(options):
        return "".join(f" or {w!r}" for w in options)

    for name in NUMBER_PARAMS:
        if not _is_number(params[name]):
            refuse(name, "a number")
    for name in NUMBERS_PARAMS:
        value = params[name]
        if not (_is_number(value) or (isinstance(value, (list, tuple, np.ndarray)) and len(value) > 0
                                      and all(_is_number(v) for v in value))):
            refuse(name, "a number or a sequence of numbers (one per layer)")
    for name, options in NUMBER_OR_WORD_PARAMS.items():
        value = params[name]
        if not (_is_number(value) or (isinstance(value, str) and value in options)):
            refuse(name, "a number" + words(options))
    for name, options in FLAG_PARAMS.items():
        value = params[name]
        if not (isinstance(value, (bool, np.bool_)) or (isinstance(value, str) and value in options)):
            refuse(name, "true or false" + words(options))
    hidden, balance = params["hidden"], params["balance"]
    if isinstance(hidden, (str, bytes)) or not isinstance(hidden, (Sequence, np.ndarray)) or not all(
            _is_number(h) and int(h) == h for h in hidden):
        refuse("hidden", "two whole layer sizes")
    if not (balance is None or balance == "default" or (isinstance(balance, dict) and all(
            ((_is_number(k) and int(k) == k) or (isinstance(k, str) and k.isdigit())) and _is_number(v)
            for k, v in balance.items()))):  # keys as JSON writes them too: "0"
        refuse("balance", "a dict of layer index: gain, 'default' or None")
    for name in ("time_cell_span", "rate_window"):
        if params[name] is not None:
            whole_number(params[name], name, minimum=0)
    whole_number(params["time_cell_interval"], "time_cell_interval")  # read only with time cells


def _check_decay(value: float, name: str) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must lie in [0, 1] (a fraction lost per 1 ms step), got {value}")


class SpikingClassifier(TorchClassifierMixin, torch.nn.Module):
    """Three-layer fully connected SNN; input spikes (N, n_inputs, T) at 1 ms a step.

    The constructor stores its parameters as given (``config()`` returns them,
    ``load_model`` rebuilds the network from them); ``"default"`` values are
    resolved when the blocks are built. Decays are lava-dl's: the fraction of
    the state lost per step (``0.002``: a time constant of 500 ms).

    Parameters
    ----------
    n_inputs : int
        Input channels: the dataset's spike channels, any width (Ia and II of
        each of N spindles per sensor; see lava_proprio.encoding.Population).
    n_classes : int
        Output neurons, one per class.
    hidden : sequence of two ints
        Sizes of the two hidden layers (the paper: 400, 400).
    rf_threshold, rf_period, rf_decay : float
        The RF-Izhikevich first layer of :class:`HybridSNN`: spike threshold,
        oscillation period (ms, >= 4) and decay per step (unused by
        :class:`CubaSNN`). The paper: 1.0, 10, 0.02. ``rf_period`` may also be
        a pair ``(shortest, longest)``: a bank of periods, one per neuron,
        log-spaced over that range (lava-dl's ``log_init``; neuron 0 has the
        longest), all at the decay ``rf_decay``. Such a network trains,
        saves and reloads, but does not export: netx's RF-IZ process holds
        one period per layer (``export`` says so).
    rf_tau_grad, rf_scale_grad : float
        Its surrogate gradient (the RF-Izhikevich module's own advice: 1, 1).
    rf_dynamics_lr_scale : float
        Learn the resonators' period and decay with the weights (lava-dl's
        ``requires_grad``), started at ``rf_period`` and ``rf_decay``, at this
        factor times the learning rate and without weight decay. They are
        held as ``(1 - decay) * sin`` and ``cos(2 pi / period)`` times 4096,
        which Adam moves by about the rate per step: on the demo's folds
        (1200 steps from 0.01, cosine) a factor of 10 took 1000 ms and 0.01
        to 1275-1500 ms and 0.0083-0.0090. One pair for the layer, which
        netx exports, or one per neuron for a bank. 0 (default): they stay
        as given.
    cuba_threshold : float or sequence of three floats
        The CUBA layers' spike threshold: one value for all, or one per layer
        (first hidden, second hidden, output; the hybrid ignores the first,
        as for ``cuba_voltage_decay``). The paper: 1.25. Each must be a
        multiple of 1/64 to export (netx holds ``threshold * 64`` as an
        integer mantissa; ``export`` says so otherwise).
    cuba_current_decay : float
        The CUBA layers' current decay (the paper: 0.25).
    cuba_voltage_decay : float or sequence of three floats
        The CUBA layers' voltage decay: one value for all, or one per layer
        (first hidden, second hidden, output; the hybrid's first layer is
        RF-IZ and ignores the first value, so both networks take the same
        list). The paper: 0.03.
    cuba_tau_grad, cuba_scale_grad : float
        The CUBA surrogate gradient (lava-dl's tutorials: 0.03, 3).
    true_rate, false_rate : float
        Targets of SLAYER's spike-rate loss (spikes per step) for the true
        class's output neuron and the others (the paper: 0.5, 0.1).
    rate_window : int, optional
        SLAYER's moving-window spike rate, in steps: the loss asks for the
        target rates in every window of this length that ends on a valid
        step (a target at every step) instead of over the whole trial; a
        trial shorter than the window is one window. None (default, the
        paper's): one rate per trial. The decision is the whole-trial count
        either way.
    rate_onset : int or float
        With ``rate_window``: the step from which the loss asks the true
        class's output for ``true_rate``; before it every output's target is
        ``false_rate``, so the network is not pushed to name the class before
        the trials can hold it. A float in (0, 1) is a fraction of each
        trial's valid length. 0 (default): from the first step.
    weight_scale : float
        lava-dl's weight initialisation scale for every block.
    weight_norm : bool
        lava-dl's weight normalisation (as in its NMNIST tutorial); export
        writes the effective (quantised) weights either way.
    balance : dict or "default"
        Data-dependent start applied by :meth:`fit` (see
        :meth:`balance_weights`): ``{layer index: gain}``; ``{}`` keeps
        lava-dl's plain random init. ``"default"``: the first CUBA layer that
        sees the afferents' rate code, gain 3 (layer 0 of CubaSNN, layer 1 of
        the hybrid).
    hold_balance : bool or "default"
        Keep the balanced layers balanced during training: after every
        optimiser step their weight rows are made orthogonal to the input
        mean rates measured at the start again (:meth:`after_optimizer_step`).
        ``"default"``: on for the hybrid, off for CUBA (docs/training.md).
    input_gain : float or "default"
        Factor applied to the first layer's initial weights; ``"default"``: 3
        for the hybrid's resonators, 1 (lava-dl's init) for CUBA.
    time_cells : int
        Elapsed-time afferents (:class:`~lava_proprio.time_cells.TimeCells`)
        appended to the input spikes inside :meth:`forward` (the Lava
        ``SpindleEncoder`` of an exported model appends the same ones); 0: none.
        The first layer then has ``n_inputs + time_cells`` inputs.
    time_cell_span : int, optional
        Steps the time cells tile; None (default): the training trials' length
        (``from_data``: the dataset's; else the first ``fit``'s input), kept
        in the state dict so a saved model keeps it.
    time_cell_interval : int
        Steps between two spikes of an active time cell.
    time_cell_relay : float or "default"
        First-layer weight of the relays: neuron ``j < R`` of the first hidden
        layer is wired to time cell ``j`` alone with this weight and kept so
        during training (``R = min(time_cells, hidden[0] // 2)``: at least half
        the layer stays free for features), so that the second layer reads the
        clock beside the first layer's features whatever the first layer's
        neuron type. 0 (the constructor's default): no relays, the clock's
        weights learn like any other's; the ``cpu`` preset: 1.
        ``"default"``: :data:`RELAY_WEIGHTS` for the first layer's type, the
        weight at which a relay fires once for every time-cell spike, one
        step after it, with the constructor's thresholds and decays (1 for a
        resonator; 0.5 for a CUBA neuron, which at 1 integrates its 4 ms
        current into about 2.5 spikes), so that both networks' second layers
        read the same clock (the strictest form of the ablation).
    first_layer_lr_scale : float or "fan_in"
        Factor on the learning rate of the first layer's weights (Adam's
        parameter groups, :meth:`optimizer_groups`); 1 (default): one rate
        for the whole network. ``"fan_in"`` (the ``cpu`` preset):
        ``min(1, REFERENCE_FAN_IN / (n_inputs + time_cells))``, 1 up to the
        fan-in the preset's rate was chosen at (56: the demo's 32 afferents and
        24 time cells) and less beyond it. Adam moves every weight by about the
        rate, so a coordinated step changes a neuron's drive in proportion to
        its fan-in: without the factor a first layer fed by 8 or 16 spindles
        per sensor falls silent or stops fitting (docs/snn-validation.md,
        "Wider populations").
    dropout : float
        Probability with which lava-dl's ``slayer.neuron.Dropout`` silences a
        hidden neuron for a whole trial during training (both hidden layers);
        0 (default): none. Evaluation, export and the Lava graph never drop.
    weight_decay : float
        Adam's L2 penalty on every weight (``weight_decay`` of each of
        :meth:`optimizer_groups`); 0 (default): none. Axonal delays are
        never penalised.
    decision_horizon : int, "calibrate" or None
        Steps of a trial the decision counts output spikes over
        (:mod:`lava_proprio.models.decision`): None (default, the paper's
        rule): the whole trial; ``H``: the first ``H`` steps (a trial's
        answer is the class leading at step ``H``, and the Lava Decision of
        an exported model stops counting there too); ``"calibrate"``: chosen
        at the end of :meth:`fit` on the training trials
        (:func:`~lava_proprio.models.decision.calibrate_horizon`: every
        250 steps and the whole trial, the most accurate, the longest on
        ties) and saved with the weights (:attr:`horizon`). It changes no
        weight: only what the outputs are read over.
    time_jitter : int
        Training-time augmentation against trial-to-trial timing: in training
        mode, :meth:`forward` moves each trial's input spikes (not the time
        cells) by its own number of steps, drawn uniformly from
        ``[-time_jitter, time_jitter]`` anew for every batch, the steps moved
        in filled by reflection (:func:`~lava_proprio.models.augment.shift_trials`).
        0 (default): none. Evaluation, export and the Lava graph never shift.
        The reflection is at the ends of the array: in a trial shorter than
        the array (``lengths``), a shift to earlier brings up to
        ``time_jitter`` steps of its padding inside its valid steps.
    axon_delay : float or pair of floats
        Learnable axonal delays (lava-dl's ``slayer.axon.Delay``, in steps)
        on the output spikes of the first and second hidden layer: one value
        for both or one per layer. 0 (default): none on that layer; ``D > 0``:
        one delay per neuron, started uniformly in ``[0, D)`` and learned
        within ``[0, 62]`` (netx's and Loihi's longest delay). A delay counts
        whole steps (its floor), on top of the one step per layer every
        network has. Exported models carry them (docs/deploy.md).
    tied_spindles : int or "data"
        Start the first layer pooling each sensor's population: its initial
        weights from the ``N = tied_spindles`` spindles of one sensor and one
        afferent type (the encoder's layout: channel ``2 * (c * N + j) + f``)
        are set to their mean, before the initial scale and the balanced
        start; training unties them. Summed over its N spindles a population's
        Poisson noise shrinks against its signal, which random weights keep at
        one spindle's. 1 (default): random weights. ``"data"``
        (:meth:`from_data`): the file's spindles per sensor. The input width
        must be a multiple of ``2 * N``. Measured on 16 spindles per sensor
        (docs/snn-validation.md, "Wider populations"): ahead of the preset on
        a larger dataset's folds, unstable on the demo's small ones.
    lr_warmup : int
        Optimiser steps over which :meth:`fit` raises the learning rate
        linearly to its schedule's (step ``k`` at ``(k + 1) / lr_warmup`` of
        it; at most a tenth of the run's steps;
        :func:`~lava_proprio.models.fitting.train_torch`); 0 (default):
        none. Adam's first steps move every weight by about the full rate
        whatever its gradient; in a spiking network that coordinated move
        can silence a layer, whose surrogate gradients then vanish. The
        ``cpu`` preset warms up over 30 steps (docs/snn-validation.md, "A
        warm-up of the learning rate").
    """

    input_kind = "spikes"
    first_layer = "cuba"
    #: Constructor parameters the network is built without (:class:`CubaSNN`'s resonator settings).
    unused_params: tuple = ()

    @classmethod
    def from_data(cls, data, seed: int = 0, snn=None, **other_models_settings):
        """A network for ``data``'s channels and classes; ``snn``: constructor parameters, shared
        or for this network alone (``"cuba.balance"``, :func:`network_parameters`)."""
        check_from_data_settings(cls, other_models_settings, own=("snn",))
        snn = network_parameters(snn, cls.key)
        if snn.get("tied_spindles") == "data":
            snn["tied_spindles"] = int(data.spike_layout["afferents_per_sensor"])
        if snn.get("time_cells") and snn.get("time_cell_span") is None and data.spikes is not None:
            snn["time_cell_span"] = int(np.asarray(data.spikes).shape[-1])  # the trials' length
        return cls(cls.n_inputs_of(data), data.n_classes, **snn)

    @classmethod
    def saved_kwargs(cls, kwargs: dict) -> dict:
        """Constructor kwargs of a saved model; files from before the neuron and
        loss parameters were saved were built with the paper's values."""
        return {**{k: v for k, v in PAPER_NETWORK.items() if k not in ("hidden", "balance", "hold_balance",
                                                                         "input_gain")}, **kwargs}

    def __init__(
        self,
        n_inputs: int,
        n_classes: int,
        hidden: Sequence[int] = (128, 128),
        rf_threshold: float = 1.0,
        rf_period: float = DEFAULT_RF_PERIOD,
        rf_decay: float = DEFAULT_RF_DECAY,
        rf_tau_grad: float = 1.0,
        rf_scale_grad: float = 1.0,
        rf_dynamics_lr_scale: float = 0.0,
        cuba_threshold: float | Sequence[float] = 1.25,
        cuba_current_decay: float = 0.25,
        cuba_voltage_decay: float | Sequence[float] = DEFAULT_CUBA_VOLTAGE_DECAY,
        cuba_tau_grad: float = 0.03,
        cuba_scale_grad: float = 3.0,
        true_rate: float = 0.5,
        false_rate: float = 0.1,
        rate_window: int | None = None,
        rate_onset: int | float = 0,
        weight_scale: float = 1.0,
        weight_norm: bool = False,
        balance: dict | str = "default",
        hold_balance: bool | str = "default",
        input_gain: float | str = "default",
        time_cells: int = 0,
        time_cell_span: int | None = None,
        time_cell_interval: int = 10,
        time_cell_relay: float | str = 0.0,
        first_layer_lr_scale: float | str = 1.0,
        dropout: float = 0.0,
        weight_decay: float = 0.0,
        axon_delay: float | Sequence[float] = 0.0,
        decision_horizon: int | str | None = None,
        time_jitter: int = 0,
        tied_spindles: int | str = 1,
        lr_warmup: int = 0,
    ):
        super().__init__()
        import lava.lib.dl.slayer as slayer

        # the parameters as given (config() and saving read these) ...
        for name, value in locals().items():
            if name in self._param_names():
                setattr(self, name, value)
        _check_kinds({name: getattr(self, name) for name in self._param_names()})
        # ... and what they resolve to
        sizes = tuple(int(h) for h in hidden)
        if len(sizes) != 2 or min(sizes) < 1:
            raise ValueError(f"hidden must be two positive layer sizes, got {hidden}")
        if int(n_inputs) < 1 or int(n_classes) < 2:
            raise ValueError(f"need n_inputs >= 1 and n_classes >= 2, got {n_inputs} and {n_classes}")
        self.n_inputs, self.n_classes, self.hidden = int(n_inputs), int(n_classes), sizes
        self.n_clock = whole_number(time_cells, "time_cells", minimum=0)
        if self.n_clock:
            TimeCells(self.n_clock, int(time_cell_span or self.n_clock), int(time_cell_interval))  # validate
            # the span the clock tiles (0: not known before the first fit); a buffer, so saved with the weights
            self.register_buffer("time_cell_span_", torch.tensor(int(time_cell_span or 0)))
        if isinstance(time_cell_relay, str) and time_cell_relay == "default":
            time_cell_relay = RELAY_WEIGHTS[self.first_layer]
        relay_weight = _nonnegative(time_cell_relay, "time_cell_relay", "a weight >= 0 or 'default'")
        self.relay_weight = relay_weight if self.n_clock else 0.0
        self.n_relays = min(self.n_clock, sizes[0] // 2) if self.relay_weight else 0
        if self.n_relays and weight_norm:
            raise ValueError("time_cell_relay needs weight_norm=False (a relay's weight is set, not learned)")
        if isinstance(balance, str) and balance == "default":
            balance = {0: 3.0} if self.first_layer == "cuba" else {1: 3.0}
        self.balance_gains = {int(k): float(v) for k, v in (balance or {}).items()}
        if any(k < 0 or k > 2 or not v > 0 for k, v in self.balance_gains.items()):
            raise ValueError(f"balance must map layer indices 0..2 to positive gains, got {balance}")
        self.holds_balance = (self.first_layer == "rf_iz") if hold_balance == "default" else bool(hold_balance)
        if isinstance(input_gain, str) and input_gain == "default":
            input_gain = 3.0 if self.first_layer == "rf_iz" else 1.0
        self.first_layer_gain = positive_number(input_gain, "input_gain")
        if not 0.0 <= float(dropout) < 1.0:
            raise ValueError(f"dropout must lie in [0, 1), got {dropout}")
        if not float(weight_decay) >= 0:
            raise ValueError(f"weight_decay must be >= 0, got {weight_decay}")
        if isinstance(first_layer_lr_scale, str) and first_layer_lr_scale == "fan_in":
            first_layer_lr_scale = min(1.0, REFERENCE_FAN_IN / (self.n_inputs + self.n_clock))
        self.first_layer_lr = _nonnegative(first_layer_lr_scale, "first_layer_lr_scale", "a factor >= 0 or 'fan_in'")
        if not (0 <= float(false_rate) < float(true_rate) <= 1):
            raise ValueError(f"need 0 <= false_rate < true_rate <= 1, got {false_rate} and {true_rate}")
        if rate_window is not None and (int(rate_window) != rate_window or int(rate_window) < 1):
            raise ValueError(f"rate_window must be a whole number of steps >= 1 or None, got {rate_window}")
        try:
            onset = check_onset(rate_onset)
        except ValueError as exc:
            raise ValueError(f"rate_onset: {exc}") from None
        if onset and rate_window is None:
            raise ValueError(f"rate_onset={rate_onset!r} needs rate_window (a target in every window, not one "
                             f"per trial); for one rate per trial set rate_onset=0 as well")
        self.max_jitter = whole_number(time_jitter, "time_jitter", minimum=0)
        self.n_tied = whole_number(tied_spindles, "tied_spindles", minimum=1)
        self.lr_warmup = whole_number(lr_warmup, "lr_warmup", minimum=0)  # read by fit (train_torch)
        if self.n_inputs % (2 * self.n_tied):
            raise ValueError(f"tied_spindles={self.n_tied} needs an input width that is a multiple of "
                             f"{2 * self.n_tied} (sensors x spindles x Ia, II), got {self.n_inputs}")
        fixed = None  # "calibrate": none until fit
        if not (isinstance(decision_horizon, str) and decision_horizon == "calibrate"):
            try:
                fixed = check_horizon(decision_horizon)  # None or a whole number of steps
            except ValueError:
                raise ValueError(f"decision_horizon must be a whole number of steps >= 1, 'calibrate' or None, "
                                 f"got {decision_horizon!r}") from None
        # the horizon in use (0: the whole trial); a buffer, so a calibrated one is saved with the weights
        self.register_buffer("decision_horizon_", torch.tensor(int(fixed or 0)))
        voltage = _per_layer(cuba_voltage_decay, 3, "cuba_voltage_decay")
        thresholds = _per_layer(cuba_threshold, 3, "cuba_threshold")
        if not all(t > 0 for t in thresholds):  # also rejects NaN
            raise ValueError(f"cuba_threshold must be positive, got {cuba_threshold!r}")
        for value, name in [(v, "cuba_voltage_decay") for v in voltage] + [
                (float(cuba_current_decay), "cuba_current_decay"), (float(rf_decay), "rf_decay")]:
            _check_decay(value, name)
        periods = _rf_periods(rf_period)
        self.rf_dynamics_lr = _nonnegative(rf_dynamics_lr_scale, "rf_dynamics_lr_scale", "a factor >= 0")
        delays = _per_layer(axon_delay, 2, "axon_delay")
        if any(not 0 <= d <= MAX_AXON_DELAY for d in delays):
            raise ValueError(f"axon_delay must lie in [0, {MAX_AXON_DELAY}] steps, got {axon_delay!r}")

        common = {"weight_scale": float(weight_scale), "weight_norm": bool(weight_norm)}

        def hidden_dropout():  # lava-dl's Dropout for one hidden layer's neurons (an instance each)
            return {"dropout": slayer.neuron.Dropout(p=float(dropout))} if float(dropout) > 0 else {}

        def cuba(i):  # layers 0 and 1 are hidden, 2 is the output
            return {"threshold": thresholds[i], "current_decay": float(cuba_current_decay),
                    "voltage_decay": voltage[i], "tau_grad": float(cuba_tau_grad),
                    "scale_grad": float(cuba_scale_grad), **(hidden_dropout() if i < 2 else {})}

        widths = (self.n_inputs + self.n_clock, *sizes, self.n_classes)
        if self.first_layer == "rf_iz":
            rf = {"threshold": float(rf_threshold), "tau_grad": float(rf_tau_grad),
                  "scale_grad": float(rf_scale_grad), "requires_grad": self.rf_dynamics_lr > 0,
                  **hidden_dropout()}
            if len(periods) == 1:
                rf.update(period=periods[0], decay=float(rf_decay))
            else:  # a bank: lava-dl's log-spaced periods, one per neuron (set on the first forward)
                rf.update(period=periods, decay=(float(rf_decay), float(rf_decay)), shared_param=False,
                          log_init=True)
            blocks = [slayer.block.rf_iz.Dense(rf, widths[0], widths[1], **common)]
        else:
            blocks = [slayer.block.cuba.Dense(cuba(0), widths[0], widths[1], **common)]
        for i in (1, 2):
            blocks.append(slayer.block.cuba.Dense(cuba(i), widths[i], widths[i + 1], **common))
        for block, spread in zip(blocks[:2], delays):
            if spread > 0:  # lava-dl's learnable per-neuron delay of the block's output spikes
                block.delay = slayer.axon.Delay(max_delay=MAX_AXON_DELAY)
        self.blocks = torch.nn.ModuleList(blocks)
        if self.n_tied > 1:
            self._tie_spindles()
        if self.first_layer_gain != 1.0:
            with torch.no_grad():
                for p in self.blocks[0].synapse.parameters():  # RF-IZ: real and imaginary parts
                    p *= self.first_layer_gain
        self._set_relays()
        self._clock_cache = {}
        # The input mean rates each balanced layer was balanced against (zero
        # until balance_weights runs): buffers, so checkpoints and saved
        # models carry them and a resumed run holds the same balance.
        for i in sorted(self.balance_gains):
            self.register_buffer(f"balance_rate_{i}", torch.zeros(widths[i]))
        # lava-dl blocks learn their neuron shape on the first forward pass and
        # export_hdf5 needs it: one silent step makes a fresh or loaded model
        # exportable straight away.
        with torch.no_grad():
            self(torch.zeros(1, self.n_inputs, 1))
            for block, spread in zip(self.blocks[:2], delays):  # the first step made each delay (n,)
                if block.delay is not None:
                    block.delay.delay.copy_(torch.rand(block.delay.delay.shape) * spread)

    # -- the network ---------------------------------------------------------
    def forward(self, spikes: torch.Tensor) -> torch.Tensor:
        """Output spikes (N, n_classes, T) for input spikes (N, n_inputs, T).

        With time cells, their spikes (step 0 = the trial's start) are appended
        to the input channels first.
        """
        if self.training and self.max_jitter:
            spikes = shift_trials(spikes, self.max_jitter)
        x = self.with_clock(spikes)
        for block in self.blocks:
            x = block(x)
        return x

    @property
    def clock(self) -> TimeCells | None:
        """The network's :class:`~lava_proprio.time_cells.TimeCells`; None without time cells or
        before the span is known (``time_cell_span=None`` and no ``fit`` yet)."""
        span = int(self.time_cell_span_) if self.n_clock else 0
        return TimeCells(self.n_clock, span, int(self.time_cell_interval)) if span else None

    def with_clock(self, spikes: torch.Tensor) -> torch.Tensor:
        """The first layer's input: the spikes, then the time cells' (if any)."""
        if not self.n_clock:
            return spikes
        clock = self.clock_spikes(spikes.shape[-1], spikes.device, spikes.dtype)
        return torch.cat([spikes, clock.expand(spikes.shape[0], -1, -1)], 1)

    def clock_spikes(self, n_steps: int, device=None, dtype=torch.float32) -> torch.Tensor:
        """The time cells' spikes (1, time_cells, n_steps) as a tensor (cached per length)."""
        clock = self.clock or TimeCells(self.n_clock, max(int(n_steps), self.n_clock),
                                        int(self.time_cell_interval))  # span unknown yet: this input's
        key = (clock, int(n_steps), str(device), dtype)
        if key not in self._clock_cache:
            self._clock_cache = {key: torch.as_tensor(clock.spikes(int(n_steps))[None], dtype=dtype,
                                                      device=device)}
        return self._clock_cache[key]

    def _tie_spindles(self) -> None:
        """Set the first layer's weights from each sensor's spindles of one afferent type to their mean."""
        n, k = self.n_tied, self.n_inputs
        with torch.no_grad():
            for p in self._balanced_weights(self.blocks[0]):  # RF-IZ: real and imaginary parts
                w = p.data.view(p.shape[0], -1)
                # (rows, sensors, spindles, afferent types): the mean over the spindles
                pooled = w[:, :k].reshape(w.shape[0], k // (2 * n), n, 2)
                w[:, :k] = pooled.mean(2, keepdim=True).expand_as(pooled).reshape(w.shape[0], k)

    def _set_relays(self) -> None:
        """Wire first-layer neuron j < time_cells to time cell j alone (see ``time_cell_relay``)."""
        if not self.n_relays:
            return
        k = self.n_relays
        cols = self.n_inputs + torch.arange(k)
        with torch.no_grad():
            for p in self._balanced_weights(self.blocks[0]):
                p[:k] = 0
                p[torch.arange(k), cols] = self.relay_weight

    @classmethod
    def _param_names(cls) -> list[str]:
        return [n for n in inspect.signature(cls.__init__).parameters if n != "self"]

    def config(self) -> dict:
        """The constructor's parameters as given (scikit-learn's ``get_params``), JSON-like."""
        return json_like({name: getattr(self, name) for name in self._param_names()})

    def optimizer_groups(self) -> list[dict]:
        """Adam's parameter groups: the first layer's weights at ``first_layer_lr_scale``
        (resolved: ``first_layer_lr``) times the rate and the other weights at the rate, both
        with the model's ``weight_decay``; the axonal delays (if any) at the rate and the
        resonators' learned dynamics (if any) at ``rf_dynamics_lr_scale`` times it, both without."""
        delays = [b.delay.delay for b in self.blocks if b.delay is not None]
        neuron = self.blocks[0].neuron
        dynamics = [neuron.sin_decay, neuron.cos_decay] if self.first_layer == "rf_iz" and self.rf_dynamics_lr else []
        skip = {id(p) for p in delays + dynamics}
        first = [p for p in self.blocks[0].parameters() if id(p) not in skip]
        skip |= {id(p) for p in first}
        rest = [p for p in self.parameters() if id(p) not in skip]
        decay = {"weight_decay": float(self.weight_decay)}
        groups = [{"params": first, "lr_scale": self.first_layer_lr, **decay},
                  {"params": rest, **decay}]
        # a delay or a decay is a time, not a weight: L2 would pull it towards 0
        if dynamics:
            groups.append({"params": dynamics, "lr_scale": self.rf_dynamics_lr, "weight_decay": 0.0})
        return groups + ([{"params": delays, "weight_decay": 0.0}] if delays else [])

    # -- data-dependent start --------------------------------------------------
    def balance_weights(self, x, layers: dict | None = None, lengths=None) -> dict:
        """Make the chosen layers' mean drive zero on the data ``x``, then scale.

        For layer ``l`` with input mean rates ``r`` (per input neuron, over
        the first ``BALANCE_TRIALS`` trials of ``x`` and their valid steps,
        all of them without ``lengths``), every
        neuron's weight row ``w`` becomes ``gain * (w - (w.r / r.r) r)``: an
        excitation/inhibition balance against the resting rates, so the
        neuron's drive follows how the input departs from them. Only the
        float weights change; forward and export still go through the 8-bit
        quantisation. The rates of the layers in ``self.balance`` are kept
        (buffers ``balance_rate_<layer>``) for :meth:`after_optimizer_step`.
        Returns ``{layer: (mean rate before, after)}`` of the balanced
        layers' output on those trials.
        """
        layers = self.balance_gains if layers is None else {int(k): float(v) for k, v in layers.items()}
        if not layers:
            return {}
        n = min(len(x), BALANCE_TRIALS)
        xb = self._to_tensor(np.asarray(x[:n]), self.device)
        mask = valid_mask(None if lengths is None else np.asarray(lengths)[:n], xb.shape[-1], n, self.device)
        report = {}
        was_training = self.training
        self.eval()
        try:
            with torch.no_grad():
                h = self.with_clock(xb)
                for i, block in enumerate(self.blocks):
                    if i in layers:
                        rate = (h * mask).sum(dim=(0, 2)) / mask.sum()
                        before = float(block(h).mean())
                        self._project_out(block, rate)
                        for p in self._balanced_weights(block):
                            p *= layers[i]
                        if i in self.balance_gains:
                            getattr(self, f"balance_rate_{i}").copy_(rate)
                        h = block(h)
                        report[i] = (before, float(h.mean()))
                    else:
                        h = block(h)
                    if i == max(layers):
                        break
        finally:
            self.train(was_training)
        self._set_relays()
        return report

    @staticmethod
    def _balanced_weights(block):
        # weight_g (weight norm) is a per-row scale: only the directions change
        return [p for name, p in block.synapse.named_parameters() if name.endswith(("weight", "weight_v"))]

    @classmethod
    def _project_out(cls, block, rate: torch.Tensor) -> None:
        """Make every weight row of ``block`` orthogonal to ``rate`` (in place)."""
        norm = rate @ rate
        if not norm > 0:
            return
        for p in cls._balanced_weights(block):
            w = p.data.view(p.shape[0], -1)
            w -= (w @ rate)[:, None] * rate[None, :] / norm

    def after_optimizer_step(self) -> None:
        """Called by the training loop after every optimiser step.

        With ``hold_balance``, projects the stored start rates out of the
        balanced layers' weights again (a projected-gradient step: the
        optimiser moves only within the balanced subspace). The relays of the
        time cells are set back to their fixed weights last.
        """
        if self.holds_balance:
            with torch.no_grad():
                for i in self.balance_gains:
                    self._project_out(self.blocks[i], getattr(self, f"balance_rate_{i}"))
        self._set_relays()

    def _restore(self, payload: dict) -> None:
        # models saved before the balance rates were buffers: keep zeros (no hold)
        state = dict(payload["state_dict"])
        for name, buf in self.named_buffers():
            if name.startswith("balance_rate_") or name in ("time_cell_span_", "decision_horizon_"):
                state.setdefault(name, buf)
        self.load_state_dict(state)

    def start_from(self, x, lengths=None) -> dict:
        """The data-dependent start that :meth:`fit` makes on its trials ``x`` before training:
        the time cells' span from their length (if not known yet), then :meth:`balance_weights`
        (whose report it returns)."""
        if self.n_clock and not int(self.time_cell_span_):
            self.time_cell_span_.fill_(int(np.asarray(x).shape[-1]))  # the training trials' length
        return self.balance_weights(x, lengths=lengths)

    def fit(self, x, y, **kwargs):
        """Start from ``x`` (:meth:`start_from`), then train (see base).

        A resumed run (``checkpoint_dir`` with a ``last.pt``) overwrites the
        weights with the checkpoint's, so the start makes no difference there.
        """
        from lava_proprio.models.fitting import enable_accel

        self._check_input(x)
        if kwargs.get("accel", True):
            enable_accel()  # the balancing forward pass is a full-length one too
        self.start_from(x, lengths=kwargs.get("lengths"))
        super().fit(x, y, **kwargs)
        if isinstance(self.decision_horizon, str):  # "calibrate": on the training trials
            self.calibrate_horizon(x, y, lengths=kwargs.get("lengths"), accel=kwargs.get("accel", True))
        return self

    @property
    def horizon(self) -> int | None:
        """The decision horizon in use (steps), None for the whole trial (``decision_horizon``)."""
        return int(self.decision_horizon_) or None

    def calibrate_horizon(self, x, y, lengths=None, batch_size: int = 32, accel: bool = True) -> dict:
        """Set :attr:`horizon` to the one most accurate on the trials ``x``, ``y``
        (:func:`~lava_proprio.models.decision.calibrate_horizon`); returns its dict,
        also kept in ``horizon_calibration_`` (:meth:`fit_record` reports it).
        ``accel``: run the pass on lava_proprio.accel's kernels, as ``fit`` does
        (the same spikes; the hybrid on 120 demo trials: 1.4 s instead of 22 s)."""
        if accel:
            from lava_proprio.models.fitting import enable_accel

            enable_accel()
        res = calibrate_horizon(self.output_spikes(x, batch_size=batch_size), y, lengths=lengths)
        self.decision_horizon_.fill_(int(res["horizon"] or 0))
        self.horizon_calibration_ = res
        return res

    def output_spikes(self, x, batch_size: int = 32) -> np.ndarray:
        """The output spikes (N, n_classes, T) on the trials ``x`` as a bool array (batched, eval mode)."""
        out = np.zeros((len(x), self.n_classes, np.asarray(x[:1]).shape[-1]), bool)
        for sl, o in self.outputs(x, batch_size=batch_size):
            out[sl] = o.cpu().numpy() > 0
        return out

    def fit_record(self) -> dict:
        """The decision horizon in use and, if the fit calibrated it, its calibration."""
        rec = {"decision_horizon": self.horizon}
        if getattr(self, "horizon_calibration_", None) is not None:
            rec["horizon_calibration"] = dict(self.horizon_calibration_)
        return rec

    # -- hooks for the shared torch training loop ----------------------------
    def _check_input(self, x: np.ndarray) -> None:
        if x.ndim != 3 or x.shape[1] != self.n_inputs:
            raise ValueError(
                f"{type(self).__name__} expects spikes shaped (trials, {self.n_inputs}, steps), "
                f"got {x.shape}"
            )
        check_values(x, type(self).__name__, "spikes")

    def _to_tensor(self, x: np.ndarray, device) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=device)

    def make_loss(self, true_rate: float | None = None, false_rate: float | None = None):
        """SLAYER's spike-rate loss (summed) with the model's ``true_rate``/``false_rate``,
        on each trial's valid steps (:class:`~lava_proprio.models.loss.SpikeRateLoss`)."""
        return SpikeRateLoss(true_rate=float(self.true_rate if true_rate is None else true_rate),
                             false_rate=float(self.false_rate if false_rate is None else false_rate),
                             moving_window=self.rate_window,
                             reduction="sum", onset=self.rate_onset)

    def decide(self, output: torch.Tensor, lengths=None) -> torch.Tensor:
        """The class with the most output spikes over each trial's valid steps (up to the horizon).

        :func:`lava_proprio.models.decision.leading`: the lowest index on
        ties, -1 (never right) for a silent output, as the Lava Decision does.
        """
        final = decisions_at(output, [output.shape[-1]], lengths, horizon=self.horizon)[0]
        return torch.as_tensor(final, device=output.device)

    def _scores_over_time(self, output: torch.Tensor, t_ms: np.ndarray, lengths=None) -> np.ndarray:
        """Decisions from output spike counts accumulated up to each t (ms), (times, N).

        A trial shorter than t keeps the decision of its last valid step; a t
        beyond the horizon gets the decision at the horizon.
        """
        return decisions_at(output, t_ms, lengths, horizon=self.horizon)

    def _duration_ms(self, x: np.ndarray) -> int:
        return int(x.shape[-1])


class HybridSNN(SpikingClassifier):
    """The paper's hybrid SNN: RF-Izhikevich -> CUBA -> CUBA (output)."""

    key = "hybrid"
    first_layer = "rf_iz"


class CubaSNN(SpikingClassifier):
    """The ablation: CUBA -> CUBA -> CUBA (output)."""

    key = "cuba"
    first_layer = "cuba"
    #: The resonators' parameters: checked, saved, and otherwise unused (a change to them trains the
    #: same network, so a resumed run keeps its repeats).
    unused_params = ("rf_threshold", "rf_period", "rf_decay", "rf_tau_grad", "rf_scale_grad",
                     "rf_dynamics_lr_scale")
