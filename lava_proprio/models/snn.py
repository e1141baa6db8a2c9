"""Spiking classifiers built from lava-dl SLAYER blocks.

``HybridSNN`` is the paper's network: resonate-and-fire Izhikevich neurons in
the first layer, CUBA leaky integrate-and-fire neurons in the second hidden
layer and the output layer. ``CubaSNN`` is the paper's ablation with CUBA
neurons in all three layers.

The blocks are built the way lava-dl's netx-exportable examples build them:
plain ``slayer.block.<neuron>.Dense`` blocks with their default 8-bit weight
quantisation ``pre_hook_fx`` (so training sees the weights that
``export_hdf5`` writes), no weight normalisation, no axonal delays, and the
one-step inter-layer delay (``delay_shift=True``) that Loihi/netx applies.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

from lava_proprio.models.base import TorchClassifierMixin

# Paper Table II (labels un-swapped, see docs/training.md).
RF_IZ_PARAMS = {"threshold": 1.0, "period": 10.0, "decay": 0.02}
CUBA_PARAMS = {"threshold": 1.25, "current_decay": 0.25, "voltage_decay": 0.03}
# Surrogate gradients: lava-dl's tutorials (NMNIST, PilotNet) use
# tau_grad=0.03, scale_grad=3 for CUBA; the RF-Izhikevich neuron's own module
# notes that its heuristic multipliers make tau_grad=scale_grad=1 a good start.
CUBA_GRAD = {"tau_grad": 0.03, "scale_grad": 3.0}
RF_IZ_GRAD = {"tau_grad": 1.0, "scale_grad": 1.0}
# Data-dependent start (docs/training.md, "Why the SNNs sat at chance"): the
# afferents fire at 50-150 Hz and the classes change those rates by only
# 10-20 %, so with lava-dl's default init every neuron's drive is dominated by
# the shared resting rates; the rate loss then fits the mean target rate and
# the class-dependent part of the gradient is ~1/10 of it. Balancing each
# neuron's weights against the training data's mean rates (zero mean drive)
# and raising their scale leaves the class-dependent part of the input.
BALANCE_GAIN = 3.0
BALANCE_TRIALS = 64  # trials whose mean rates are used (enough for a stable mean)
# The resonators' input weights x3: at lava-dl's init a 100 Hz band-pass (DC
# gain ~1.6 against ~50 at resonance) is driven by the afferents' fluctuation
# only, and a linear read-out of its spike counts scores 15 % on the demo data
# against the input's own 31 %; x3 gives 28 %, and the quantised weights stay
# inside the 8-bit range (benchmarks/hybrid_information.py, docs/training.md).
RF_IZ_INPUT_GAIN = 3.0


class SpikingClassifier(TorchClassifierMixin, torch.nn.Module):
    """Three-layer fully connected SNN; input spikes (N, n_inputs, T).

    Parameters
    ----------
    n_inputs : int
        Input channels: the dataset's spike channels, any width (Ia and II of
        each of N spindles per sensor; see lava_proprio.encoding.Population).
    n_classes : int
        Output neurons, one per class.
    hidden : sequence of two ints
        Sizes of the two hidden layers (the paper: 400, 400).
    weight_scale : float
        lava-dl's weight initialisation scale for every block.
    weight_norm : bool
        lava-dl's weight normalisation (as in its NMNIST tutorial); export
        writes the effective (quantised) weights either way.
    balance : dict or None
        Data-dependent start applied by :meth:`fit` (see
        :meth:`balance_weights`): ``{layer index: gain}``; None or ``{}``
        keeps lava-dl's plain random init. Default: :func:`default_balance`.
    hold_balance : bool or "default"
        Keep the balanced layers balanced during training: after every
        optimiser step their weight rows are made orthogonal to the input
        mean rates measured at the start again (:meth:`after_optimizer_step`).
        Default: on for the hybrid, whose balanced hidden layer is otherwise
        silenced by the first epochs' coherent weight drift; off for CUBA,
        which learns better when its balanced input layer is free
        (docs/training.md, "Holding the balance").
    input_gain : float or "default"
        Factor applied to the first layer's initial weights; default
        ``RF_IZ_INPUT_GAIN`` for the hybrid, 1 (lava-dl's init) for CUBA.
    """

    input_kind = "spikes"
    first_layer = "cuba"

    @classmethod
    def from_data(cls, data, seed: int = 0, hidden=(400, 400), weight_norm: bool = False,
                  hold_balance="default", input_gain="default", **_other_models_settings):
        return cls(cls.n_inputs_of(data), data.n_classes, hidden=list(hidden), weight_norm=bool(weight_norm),
                   hold_balance=hold_balance, input_gain=input_gain)

    def __init__(
        self,
        n_inputs: int,
        n_classes: int,
        hidden: Sequence[int] = (400, 400),
        weight_scale: float = 1.0,
        weight_norm: bool = False,
        balance: dict | None = "default",
        hold_balance: bool | str = "default",
        input_gain: float | str = "default",
    ):
        super().__init__()
        import lava.lib.dl.slayer as slayer

        hidden = tuple(int(h) for h in hidden)
        if len(hidden) != 2 or min(hidden) < 1:
            raise ValueError(f"hidden must be two positive layer sizes, got {hidden}")
        if int(n_inputs) < 1 or int(n_classes) < 2:
            raise ValueError(
                f"need n_inputs >= 1 and n_classes >= 2, got {n_inputs} and {n_classes}"
            )
        self.n_inputs = int(n_inputs)
        self.n_classes = int(n_classes)
        self.hidden = hidden
        self.weight_scale = float(weight_scale)
        self.weight_norm = bool(weight_norm)
        if isinstance(balance, str) and balance == "default":
            balance = self.default_balance()
        self.balance = {int(k): float(v) for k, v in (balance or {}).items()}
        if any(k < 0 or k > 2 or not v > 0 for k, v in self.balance.items()):
            raise ValueError(f"balance must map layer indices 0..2 to positive gains, got {balance}")
        if isinstance(hold_balance, str) and hold_balance == "default":
            hold_balance = self.first_layer == "rf_iz"
        self.hold_balance = bool(hold_balance)
        if isinstance(input_gain, str) and input_gain == "default":
            input_gain = RF_IZ_INPUT_GAIN if self.first_layer == "rf_iz" else 1.0
        self.input_gain = float(input_gain)
        if not self.input_gain > 0:
            raise ValueError(f"input_gain must be positive, got {input_gain}")
        common = {"weight_scale": self.weight_scale, "weight_norm": self.weight_norm}
        cuba = {**CUBA_PARAMS, **CUBA_GRAD}
        if self.first_layer == "rf_iz":
            first = slayer.block.rf_iz.Dense({**RF_IZ_PARAMS, **RF_IZ_GRAD}, self.n_inputs, hidden[0], **common)
        else:
            first = slayer.block.cuba.Dense(cuba, self.n_inputs, hidden[0], **common)
        self.blocks = torch.nn.ModuleList(
            [
                first,
                slayer.block.cuba.Dense(cuba, hidden[0], hidden[1], **common),
                slayer.block.cuba.Dense(cuba, hidden[1], self.n_classes, **common),
            ]
        )
        if self.input_gain != 1.0:
            with torch.no_grad():
                for p in self.blocks[0].synapse.parameters():  # RF-IZ: real and imaginary parts
                    p *= self.input_gain
        # The input mean rates each balanced layer was balanced against (zero
        # until balance_weights runs): buffers, so checkpoints and saved
        # models carry them and a resumed run holds the same balance.
        sizes = (self.n_inputs, hidden[0], hidden[1])
        for i in sorted(self.balance):
            self.register_buffer(f"balance_rate_{i}", torch.zeros(sizes[i]))
        # lava-dl blocks learn their neuron shape on the first forward pass and
        # export_hdf5 needs it: one silent step makes a fresh or loaded model
        # exportable straight away.
        with torch.no_grad():
            self(torch.zeros(1, self.n_inputs, 1))

    # -- the network ---------------------------------------------------------
    def forward(self, spikes: torch.Tensor) -> torch.Tensor:
        """Output spikes (N, n_classes, T) for input spikes (N, n_inputs, T)."""
        x = spikes
        for block in self.blocks:
            x = block(x)
        return x

    def config(self) -> dict:
        return {
            "n_inputs": self.n_inputs,
            "n_classes": self.n_classes,
            "hidden": list(self.hidden),
            "weight_scale": self.weight_scale,
            "weight_norm": self.weight_norm,
            "balance": {str(k): v for k, v in self.balance.items()},
            "hold_balance": self.hold_balance,
            "input_gain": self.input_gain,
        }

    # -- data-dependent start --------------------------------------------------
    @classmethod
    def default_balance(cls) -> dict:
        """``{layer: gain}`` balanced by default: the first CUBA layer that
        sees the afferents' rate code (layer 0 of CubaSNN; layer 1 of the
        hybrid, whose resonators answer input fluctuations, not mean rates)."""
        return {0: BALANCE_GAIN} if cls.first_layer == "cuba" else {1: BALANCE_GAIN}

    def balance_weights(self, x, layers: dict | None = None) -> dict:
        """Make the chosen layers' mean drive zero on the data ``x``, then scale.

        For layer ``l`` with input mean rates ``r`` (per input neuron, over
        the first ``BALANCE_TRIALS`` trials of ``x`` and all steps), every
        neuron's weight row ``w`` becomes ``gain * (w - (w.r / r.r) r)``: an
        excitation/inhibition balance against the resting rates, so the
        neuron's drive follows how the input departs from them. Only the
        float weights change; forward and export still go through the 8-bit
        quantisation. The rates of the layers in ``self.balance`` are kept
        (buffers ``balance_rate_<layer>``) for :meth:`after_optimizer_step`.
        Returns ``{layer: (mean rate before, after)}`` of the balanced
        layers' output on those trials.
        """
        layers = self.balance if layers is None else {int(k): float(v) for k, v in layers.items()}
        if not layers:
            return {}
        xb = self._to_tensor(np.asarray(x[: min(len(x), BALANCE_TRIALS)]), self.device)
        report = {}
        was_training = self.training
        self.eval()
        try:
            with torch.no_grad():
                h = xb
                for i, block in enumerate(self.blocks):
                    if i in layers:
                        rate = h.mean(dim=(0, 2))
                        before = float(block(h).mean())
                        self._project_out(block, rate)
                        for p in self._balanced_weights(block):
                            p *= layers[i]
                        if i in self.balance:
                            getattr(self, f"balance_rate_{i}").copy_(rate)
                        h = block(h)
                        report[i] = (before, float(h.mean()))
                    else:
                        h = block(h)
                    if i == max(layers):
                        break
        finally:
            self.train(was_training)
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
        optimiser moves only within the balanced subspace).
        """
        if not self.hold_balance:
            return
        with torch.no_grad():
            for i in self.balance:
                self._project_out(self.blocks[i], getattr(self, f"balance_rate_{i}"))

    def _restore(self, payload: dict) -> None:
        # models saved before the balance rates were buffers: keep zeros (no hold)
        state = dict(payload["state_dict"])
        for name, buf in self.named_buffers():
            if name.startswith("balance_rate_"):
                state.setdefault(name, buf)
        self.load_state_dict(state)

    def fit(self, x, y, **kwargs):
        """Balance the layers in ``self.balance`` on ``x``, then train (see base).

        A resumed run (``checkpoint_dir`` with a ``last.pt``) overwrites the
        weights with the checkpoint's, so the start makes no difference there.
        """
        from lava_proprio.models.fitting import enable_accel

        self._check_input(x)
        if kwargs.get("accel", True):
            enable_accel()  # the balancing forward pass is a full-length one too
        self.balance_weights(x)
        return super().fit(x, y, **kwargs)

    # -- hooks for the shared torch training loop ----------------------------
    def _check_input(self, x: np.ndarray) -> None:
        if x.ndim != 3 or x.shape[1] != self.n_inputs:
            raise ValueError(
                f"{type(self).__name__} expects spikes shaped (trials, {self.n_inputs}, steps), "
                f"got {x.shape}"
            )

    def _to_tensor(self, x: np.ndarray, device) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=device)

    def make_loss(self, true_rate: float = 0.5, false_rate: float = 0.1):
        """SLAYER's spike-rate loss (the paper's 0.5 / 0.1, summed)."""
        import lava.lib.dl.slayer as slayer

        return slayer.loss.SpikeRate(true_rate=true_rate, false_rate=false_rate, reduction="sum")

    @staticmethod
    def decide(output: torch.Tensor) -> torch.Tensor:
        """The output neuron with the most spikes (``slayer.classifier.Rate``)."""
        import lava.lib.dl.slayer as slayer

        return slayer.classifier.Rate.predict(output)

    def _scores_over_time(self, output: torch.Tensor, t_ms: np.ndarray, lengths=None) -> np.ndarray:
        """Decisions from output spike counts accumulated up to each t (ms)."""
        counts = torch.cumsum(output, dim=-1)
        idx = torch.as_tensor(np.minimum(t_ms, output.shape[-1]) - 1, device=output.device)
        # argmax of counts == argmax of the rate slayer.classifier.Rate uses
        return counts[..., idx].argmax(dim=1).cpu().numpy().T  # (times, N)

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
