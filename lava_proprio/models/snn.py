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


class SpikingClassifier(TorchClassifierMixin, torch.nn.Module):
    """Three-layer fully connected SNN; input spikes (N, n_inputs, T).

    Parameters
    ----------
    n_inputs : int
        Input channels (2 per sensor: Ia and II afferents).
    n_classes : int
        Output neurons, one per class.
    hidden : sequence of two ints
        Sizes of the two hidden layers (the paper: 400, 400).
    weight_scale : float
        lava-dl's weight initialisation scale for every block.
    weight_norm : bool
        lava-dl's weight normalisation (as in its NMNIST tutorial); export
        writes the effective (quantised) weights either way.
    """

    input_kind = "spikes"
    first_layer = "cuba"

    def __init__(
        self,
        n_inputs: int,
        n_classes: int,
        hidden: Sequence[int] = (400, 400),
        weight_scale: float = 1.0,
        weight_norm: bool = False,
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
        }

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

    first_layer = "rf_iz"


class CubaSNN(SpikingClassifier):
    """The ablation: CUBA -> CUBA -> CUBA (output)."""

    first_layer = "cuba"
