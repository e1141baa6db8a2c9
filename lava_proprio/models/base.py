"""The interface every classifier shares: fit, predict, accuracy over time,
save and load.

Saved models are ``torch.save`` files holding only tensors, numbers, strings
and lists (class name, constructor kwargs, state dict, metadata), so that
:func:`load_model` reads them with ``torch.load(..., weights_only=True)``:
no pickled code is ever executed on load.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from lava_proprio.errors import InputError

from lava_proprio.models.timeline import time_points
from lava_proprio.models.utils import atomic_torch_save, check_labels

FORMAT = "lava-proprio-model"
FORMAT_VERSION = 1

#: What every model's :meth:`~ClassifierInterface.from_data` takes besides ``data`` and ``seed``:
#: the protocol hands each model all of them and each uses its own (the SNNs ``snn``, the LSTM
#: ``lstm_hidden``, kNN on spike counts ``window_ms`` and ``stride_ms``).
FROM_DATA_SETTINGS = ("snn", "lstm_hidden", "window_ms", "stride_ms")


def check_from_data_settings(cls, settings: dict, own: tuple = ()) -> None:
    """A TypeError naming every setting ``from_data`` does not take (:data:`FROM_DATA_SETTINGS`),
    before a model is built: a constructor parameter given there (``hidden=...``) would
    otherwise be dropped without a word. ``own``: the settings the class itself uses, which
    the hints point to."""
    from lava_proprio.errors import did_you_mean

    bad = [str(name) for name in settings if name not in FROM_DATA_SETTINGS]
    if not bad:
        return

    def hint(name):  # an SNN (``own`` holds "snn") lists its constructor's names itself
        if "snn" in own and name in cls._param_names():
            return f" (a constructor parameter: snn={{{name!r}: ...}})"
        return did_you_mean(name, own)

    raise TypeError(
        f"{cls.__name__}.from_data() got unknown setting(s) {', '.join(repr(n) + hint(n) for n in bad)}; "
        f"it takes data, seed and {', '.join(FROM_DATA_SETTINGS)}, each model using its own (an SNN's "
        f"constructor parameters go in snn={{...}}; training settings such as epochs and lr go to fit())")


class ClassifierInterface:
    """Shared helpers; subclasses provide ``predictions_over_time``.

    Each model class describes itself to the protocol, ``verify`` and the
    report: its ``key`` (``lava-proprio train --model KEY``), the array of a
    dataset it reads (``input_kind``), whether ``fit`` trains by epochs
    (``trains_by_epochs``), how it is sized for a dataset (:meth:`from_data`)
    and what its fit chose (:meth:`fit_record`).
    """

    #: The model's key in the protocol and the CLI; empty for a class that is not one of them.
    key = ""
    #: Which array of a dataset the model reads: ``"spikes"`` (N, 2C, T) or ``"raw"`` (N, C, S).
    input_kind = "spikes"
    #: ``fit`` trains by epochs (torch: epochs, lr, checkpoints, resume) rather than in one pass.
    trains_by_epochs = False

    @classmethod
    def n_inputs_of(cls, data) -> int:
        """Input channels the model gets from a dataset (``lava_proprio.data.ProprioData``)."""
        return int(data.spikes.shape[1]) if cls.input_kind == "spikes" else int(data.n_channels)

    @classmethod
    def from_data(cls, data, seed: int = 0, **settings):
        """A model sized for ``data``; ``settings`` are the protocol's (:data:`FROM_DATA_SETTINGS`:
        each class takes its own and ignores the others'; any other name is refused)."""
        raise NotImplementedError

    @classmethod
    def saved_kwargs(cls, kwargs: dict) -> dict:
        """The constructor kwargs for a saved file's ``kwargs`` (a class whose
        parameters grew fills in what older files were built with)."""
        return dict(kwargs)

    def fit_record(self) -> dict:
        """What the fit chose that an evaluation records (e.g. the kNN's k); JSON-like."""
        return {}

    def get_params(self, deep: bool = False) -> dict:
        """The constructor parameters, as scikit-learn names them (:meth:`config`, what a saved
        file records): ``type(model)(**model.get_params())`` builds the same network, untrained.
        ``deep`` is accepted for scikit-learn's signature; there are no nested estimators."""
        return dict(self.config())

    def predictions_over_time(self, x, step_ms: int = 100, lengths=None, **kwargs):
        raise NotImplementedError

    def accuracy_over_time(self, x, y, step_ms: int = 100, lengths=None, **kwargs):
        """Accuracy of the decision available at every ``step_ms`` (ms).

        Returns
        -------
        t_ms : ndarray of int, accuracy : ndarray of float (same length)
        """
        y = check_labels(y)
        t_ms, preds = self.predictions_over_time(x, step_ms=step_ms, lengths=lengths, **kwargs)
        return t_ms, (preds == y[None, :]).mean(axis=1)

    def score(self, x, y, lengths=None, **kwargs) -> float:
        y = check_labels(y)
        return float((self.predict(x, lengths=lengths, **kwargs) == y).mean())

    # -- persistence ---------------------------------------------------------
    def _payload(self) -> dict:
        raise NotImplementedError

    def save(self, path, metadata: dict | None = None) -> Path:
        """Write the model to ``path`` (atomically); ``metadata`` must be JSON-like."""
        payload = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "class": type(self).__name__,
            "kwargs": self.config(),
            "metadata": dict(metadata or {}),
            **self._payload(),
        }
        atomic_torch_save(payload, Path(path))
        return Path(path)

    @classmethod
    def load(cls, path, map_location="cpu"):
        model = load_model(path, map_location=map_location)
        if not isinstance(model, cls):
            raise ValueError(f"{path} holds a {type(model).__name__}, not a {cls.__name__}")
        return model


def read_payload(path, map_location="cpu") -> dict:
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    if h5py.is_hdf5(path):  # torch's own error would say "weights_only"
        raise InputError("is an HDF5 file (a dataset, or a netx model from `lava-proprio export`), not a "
                         "model saved by .save(); load_model reads the model.pt files of a training run "
                         "(RUN_DIR/<model>/repeat_<k>/model.pt) and what save() writes", path=path)
    try:
        payload = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # corrupt or not ours
        raise InputError(f"is not a readable lava-proprio model file ({exc})", path=path) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(f"{path} is not a lava-proprio model file")
    return payload


def model_class_named(name: str):
    """The model class (one with a ``key``) called ``name``, e.g. a saved file's class; or None."""
    todo = [ClassifierInterface]
    while todo:
        cls = todo.pop()
        if cls.key and cls.__name__ == name:
            return cls
        todo.extend(cls.__subclasses__())
    return None


def load_model(path, map_location="cpu"):
    """Load any model saved by ``.save`` (``torch.load(weights_only=True)``)."""
    payload = read_payload(path, map_location)
    name = payload.get("class")
    cls = model_class_named(name)
    if cls is None:
        raise InputError(f"unknown model class {name!r}", path=path, field="class")
    _check_finite_state(payload, path)
    try:
        model = cls(**cls.saved_kwargs(payload["kwargs"]))
        model._restore(payload)
    except (RuntimeError, KeyError, TypeError, ValueError) as exc:
        # torch's load_state_dict lists every mismatch; the first line names the first one
        first = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        detail = first[1] if len(first) > 1 else (first[0] if first else type(exc).__name__)
        raise InputError(f"does not hold a {name} of its own settings ({detail})", path=path) from None
    model.metadata = payload.get("metadata", {})
    return model


def _check_finite_state(payload: dict, path) -> None:
    """Refuse saved weights that are NaN or infinite, naming the tensor."""
    state = payload.get("state_dict")
    if not isinstance(state, dict):
        return
    for key, value in state.items():
        if isinstance(value, torch.Tensor) and value.is_floating_point() and not bool(torch.isfinite(value).all()):
            bad = int((~torch.isfinite(value)).sum())
            raise InputError(f"{bad} of {value.numel()} values are NaN or infinite", path=path, field=key)


class TorchClassifierMixin(ClassifierInterface):
    """fit / predict / accuracy over time for the torch networks.

    Subclasses implement ``forward``, ``config``, ``make_loss``, ``decide``,
    ``_check_input``, ``_to_tensor``, ``_scores_over_time`` and
    ``_duration_ms``.
    """

    trains_by_epochs = True
    #: Clip the gradient norm to this before each optimiser step (None: no clipping).
    grad_clip = None
    #: Optimiser steps of a linear learning-rate warm-up (0: none; the SNNs' ``lr_warmup``).
    lr_warmup = 0
    #: The protocol setting that gives this model's learning rate (``lr`` or ``lstm_lr``).
    lr_setting = "lr"
    #: The protocol setting that gives this model's batch size (``batch_size`` or ``lstm_batch_size``).
    batch_setting = "batch_size"

    def after_optimizer_step(self) -> None:
        """Called by :func:`~lava_proprio.models.fitting.train_torch` after every optimiser step."""

    def optimizer_groups(self) -> list[dict]:
        """Adam's parameter groups; a group's ``lr_scale`` multiplies every epoch's rate
        (:func:`~lava_proprio.models.fitting.train_torch`). Default: one group at the rate."""
        return [{"params": list(self.parameters())}]

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    def outputs(self, x, batch_size: int = 32, lengths=None):
        """Yield ``(slice, output tensor)`` batch by batch, in eval mode."""
        self._check_input(np.asarray(x) if not hasattr(x, "shape") else x)
        was_training = self.training
        self.eval()
        try:
            with torch.no_grad():
                for start in range(0, len(x), batch_size):
                    sl = slice(start, min(start + batch_size, len(x)))
                    yield sl, self(self._to_tensor(x[sl], self.device))
        finally:
            self.train(was_training)

    def predict(self, x, batch_size: int = 32, lengths=None) -> np.ndarray:
        """Class index per trial from the whole trial."""
        t_ms, preds = self.predictions_over_time(
            x, step_ms=self._duration_ms(x), batch_size=batch_size, lengths=lengths
        )
        return preds[-1]

    def predictions_over_time(self, x, step_ms: int = 100, batch_size: int = 32, lengths=None):
        t_ms = time_points(self._duration_ms(x), step_ms)
        preds = np.zeros((len(t_ms), len(x)), dtype=np.int64)
        for sl, out in self.outputs(x, batch_size=batch_size):
            ln = None if lengths is None else np.asarray(lengths)[sl]
            preds[:, sl] = self._scores_over_time(out, t_ms, lengths=ln)
        return t_ms, preds

    def fit(self, x, y, **kwargs):
        """Train in place; see :func:`lava_proprio.models.fitting.train_torch` for kwargs.

        The per-epoch history (list of dicts) is kept in ``self.history_``.
        """
        from lava_proprio.models.fitting import train_torch

        self._check_input(x)
        check_labels(y, self.n_classes)
        self.history_ = train_torch(self, x, y, **kwargs)
        return self

    # -- persistence ---------------------------------------------------------
    def _payload(self) -> dict:
        return {"state_dict": {k: v.detach().cpu() for k, v in self.state_dict().items()}}

    def _restore(self, payload: dict) -> None:
        self.load_state_dict(payload["state_dict"])
