"""A torch Dataset over a dataset file, for training."""

from __future__ import annotations

import math
import os

import numpy as np

from lava_proprio.data.dataset_file import DatasetFile
from lava_proprio.errors import positive_number

__all__ = ["ProprioDataset"]

try:  # torch is a dependency, but keep `import lava_proprio.data` usable without it
    from torch.utils.data import Dataset as _TorchDataset
except ImportError:  # pragma: no cover
    _TorchDataset = object


class ProprioDataset(_TorchDataset):
    """Trials of a dataset file as ``(tensor, label)`` pairs.

    The file is opened lazily, once per process, so the Dataset can be handed to
    a ``DataLoader`` with worker processes (each worker opens its own handle).

    Parameters
    ----------
    path : str or Path
        Dataset file.
    kind : {'spikes', 'raw'}
        ``'spikes'`` yields float32 (2C, T) spike tensors (the file must have been
        encoded); ``'raw'`` yields float32 (C, S) readings. Trials shorter than the
        longest are padded (spikes with zeros, readings with the held last value)
        so that every item has the same shape.
    indices : sequence of int, optional
        The trials to expose, in order (e.g. one side of :func:`stratified_split`);
        default all.
    window_ms : float, optional
        Keep only the first ``window_ms`` ms: ``window_ms`` steps of spikes, or the
        ``ceil(window_ms * fs / 1000)`` readings taken before ``window_ms``.
    """

    def __init__(self, path, kind: str = "spikes", indices=None, window_ms=None):
        if kind not in ("spikes", "raw"):
            raise ValueError(f"ProprioDataset: kind must be 'spikes' or 'raw', got {kind!r}")
        self.path = str(path)
        self.kind = kind
        with DatasetFile(self.path) as f:
            if kind == "spikes" and not f.has_spikes:
                raise ValueError(f"{self.path}: has no spikes; run `lava-proprio encode {self.path}` "
                                 "or use kind='raw'")
            self.sample_rate_hz = f.sample_rate_hz
            self.label_names = list(f.label_names)
            self.channel_names = list(f.channel_names)
            self.n_channels = f.n_channels
            all_labels = f.labels.copy()
            n_trials = f.n_trials
            full = f.n_steps if kind == "spikes" else f.n_samples
        if indices is None:
            indices = np.arange(n_trials)
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        if indices.size and (indices.min() < 0 or indices.max() >= n_trials):
            raise ValueError(f"{self.path}: indices outside 0..{n_trials - 1}")
        self.indices = indices
        self.labels = all_labels[indices]
        if window_ms is None:
            self.length = int(full)
        else:
            positive_number(window_ms, "ProprioDataset: window_ms")
            if kind == "spikes":
                n = int(math.floor(float(window_ms) + 1e-9))
            else:
                n = int(math.ceil(float(window_ms) * self.sample_rate_hz / 1000.0 - 1e-9))
            if n > full:
                raise ValueError(f"{self.path}: window_ms={window_ms} needs {n} "
                                 f"{'steps' if kind == 'spikes' else 'samples'}, the file has {full}")
            self.length = max(n, 1)
        self.window_ms = window_ms
        self._file = None
        self._pid = None

    @property
    def n_classes(self) -> int:
        return len(self.label_names)

    def _handle(self) -> DatasetFile:
        # One handle per process: h5py handles must not cross a fork.
        if self._file is None or self._pid != os.getpid():
            self._file = DatasetFile(self.path)
            self._pid = os.getpid()
        return self._file

    def __len__(self) -> int:
        return int(self.indices.size)

    def __getitem__(self, item):
        import torch

        i = int(self.indices[item])
        f = self._handle()
        if self.kind == "spikes":
            x = f.spike_trial(i, padded=True)[:, : self.length]
        else:
            x = f.raw_trial(i, padded=True)[:, : self.length]
        return torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)), int(f.labels[i])

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_file"] = None
        state["_pid"] = None
        return state
