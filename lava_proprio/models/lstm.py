"""The LSTM baseline on the raw sensor signals.

Same three-layer structure as the SNNs: two stacked LSTM layers of sizes
``hidden`` (the paper's 400, 400) and a fully connected output layer applied
at every time step, so the network classifies at every sample. It reads the
raw readings on their own sample grid (the sensors' 350 Hz), not upsampled to
the encoder's 1 ms grid: the same information, 2.9x fewer recurrent steps.
Inputs are standardised per channel with the training split's mean and
standard deviation (stored as buffers, so they travel with the weights).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

from lava_proprio.errors import positive_number, whole_number
from lava_proprio.models.base import TorchClassifierMixin, check_from_data_settings
from lava_proprio.models.loss import StepCrossEntropy
from lava_proprio.models.utils import check_values
from lava_proprio.timebase import duration_ms, samples_by


class LSTMClassifier(TorchClassifierMixin, torch.nn.Module):
    """Two LSTM layers and a per-step linear read-out; input raw (N, C, S).

    Parameters
    ----------
    n_inputs : int
        Sensor channels C.
    n_classes : int
        Number of classes.
    hidden : two ints
        LSTM layer sizes (the paper: 400, 400).
    sample_rate_hz : float
        Sample rate of the raw input (maps sample indices to ms).
    """

    key = "lstm"
    input_kind = "raw"
    grad_clip = 1.0  # the training loop clips the gradient norm to this (long sequences)
    lr_setting = "lstm_lr"
    batch_setting = "lstm_batch_size"

    @classmethod
    def from_data(cls, data, seed: int = 0, lstm_hidden=(400, 400), **other_models_settings):
        check_from_data_settings(cls, other_models_settings, own=("lstm_hidden",))
        return cls(cls.n_inputs_of(data), data.n_classes, hidden=list(lstm_hidden),
                   sample_rate_hz=float(data.sample_rate_hz))

    def __init__(
        self,
        n_inputs: int,
        n_classes: int,
        hidden: Sequence[int] = (400, 400),
        sample_rate_hz: float = 350.0,
    ):
        super().__init__()
        if isinstance(hidden, (str, bytes)) or len(hidden) != 2:
            raise ValueError(f"hidden must be two positive layer sizes, got {hidden!r}")
        hidden = tuple(whole_number(h, "hidden's layer size") for h in hidden)
        if int(n_inputs) < 1 or int(n_classes) < 2:
            raise ValueError(f"need n_inputs >= 1 and n_classes >= 2, got {n_inputs}, {n_classes}")
        self.n_inputs = int(n_inputs)
        self.n_classes = int(n_classes)
        self.hidden = hidden
        self.sample_rate_hz = positive_number(sample_rate_hz, "sample_rate_hz")
        self.lstm1 = torch.nn.LSTM(self.n_inputs, hidden[0], batch_first=True)
        self.lstm2 = torch.nn.LSTM(hidden[0], hidden[1], batch_first=True)
        self.readout = torch.nn.Linear(hidden[1], self.n_classes)
        self.register_buffer("input_mean", torch.zeros(self.n_inputs))
        self.register_buffer("input_std", torch.ones(self.n_inputs))

    def config(self) -> dict:
        return {
            "n_inputs": self.n_inputs,
            "n_classes": self.n_classes,
            "hidden": list(self.hidden),
            "sample_rate_hz": self.sample_rate_hz,
        }

    def forward(self, raw: torch.Tensor) -> torch.Tensor:
        """Logits (N, n_classes, S) at every sample of raw (N, C, S)."""
        z = (raw - self.input_mean[:, None]) / self.input_std[:, None]
        h, _ = self.lstm1(z.transpose(1, 2))
        h, _ = self.lstm2(h)
        return self.readout(h).transpose(1, 2)

    def fit(self, x, y, **kwargs):
        """Set the input standardisation from ``x`` (its valid samples), then train (see base)."""
        self._check_input(x)
        xs = np.asarray(x, dtype=np.float64)
        lengths = kwargs.get("lengths")
        valid = np.ones(xs.shape[::2], bool) if lengths is None else \
            np.arange(xs.shape[-1])[None, :] < np.asarray(lengths).reshape(-1, 1)
        per_channel = xs.transpose(1, 0, 2)[:, valid]  # (C, valid samples of all trials)
        mean = per_channel.mean(axis=1)
        std = per_channel.std(axis=1)
        std[std < 1e-12] = 1.0
        self.input_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.input_std.copy_(torch.as_tensor(std, dtype=torch.float32))
        return super().fit(x, y, **kwargs)

    # -- hooks for the shared loop -------------------------------------------
    def _check_input(self, x) -> None:
        if x.ndim != 3 or x.shape[1] != self.n_inputs:
            raise ValueError(
                f"LSTMClassifier expects raw readings shaped (trials, {self.n_inputs}, samples), "
                f"got {x.shape}"
            )
        check_values(x, "LSTMClassifier", "readings")

    def _to_tensor(self, x, device) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=device)

    def make_loss(self):
        """Cross-entropy against the trial's label at every valid time step.

        Averaged over steps and summed over trials (like the SNNs' summed
        spike-rate loss, so per-trial losses add up across batches).
        """
        return StepCrossEntropy()

    @staticmethod
    def decide(output: torch.Tensor, lengths=None) -> torch.Tensor:
        """The read-out's class at each trial's last valid sample."""
        if lengths is None:
            return output[..., -1].argmax(dim=1)
        last = torch.as_tensor(lengths, device=output.device).reshape(-1).clamp(1, output.shape[-1]) - 1
        return output[torch.arange(output.shape[0], device=output.device), :, last].argmax(dim=1)

    def _duration_ms(self, x) -> int:
        return duration_ms(x.shape[-1], self.sample_rate_hz)

    def _scores_over_time(self, output, t_ms, lengths=None) -> np.ndarray:
        s = output.shape[-1]
        idx = np.minimum(samples_by(t_ms, self.sample_rate_hz), s)
        # the trial's end means every sample, also when s * 1000 / fs is not whole ms
        idx = np.where(np.asarray(t_ms) >= self._duration_ms(output), s, idx)[:, None]  # (times, 1)
        if lengths is not None:  # padded trials: decide at the last real sample
            idx = np.minimum(idx, np.maximum(np.asarray(lengths)[None, :], 1))
        idx = np.broadcast_to(idx, (len(t_ms), output.shape[0])) - 1
        logits = output.cpu().numpy()  # (N, K, S)
        n = np.arange(output.shape[0])[None, :]
        return logits[n, :, idx].argmax(axis=-1)  # (times, N)
