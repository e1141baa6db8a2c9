"""Helpers the models and their fit share: input and label checks, atomic checkpoint saves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from lava_proprio.atomic import replace_file

__all__ = ["atomic_torch_save", "check_labels", "check_values", "json_like"]


def atomic_torch_save(obj, path: Path) -> None:
    """``torch.save`` through :func:`lava_proprio.atomic.replace_file`."""
    replace_file(path, lambda tmp: torch.save(obj, tmp))


def check_labels(y, n_classes: int | None = None, what: str = "labels") -> np.ndarray:
    y = np.asarray(y)
    if y.ndim != 1:
        raise ValueError(f"{what} must be one-dimensional, got shape {y.shape}")
    if y.size and (y.min() < 0 or (n_classes is not None and y.max() >= n_classes)):
        raise ValueError(f"{what} must lie in [0, {n_classes}), got range [{y.min()}, {y.max()}]")
    return y.astype(np.int64)


def check_values(x, what: str, kind: str = "spikes") -> None:
    """A ValueError naming the first trial, channel and time index of ``x`` (trials, channels,
    time; a numpy array or a torch tensor) that holds a value a model cannot take: for
    ``kind="spikes"`` anything but 0 and 1 (NaN included), for ``kind="readings"`` NaN or
    infinity. ``what`` names the model in the message."""
    if kind == "spikes":
        if x.dtype in (bool, np.bool_, torch.bool):
            return
        bad = (x != 0) & (x != 1)
        wanted, unit = "0/1 spikes (an encoder's output, bool or 0.0/1.0)", "step"
    elif kind == "readings":
        bad = ~(torch.isfinite(x) if isinstance(x, torch.Tensor) else np.isfinite(x))
        wanted, unit = "finite readings", "sample"
    else:
        raise ValueError(f"kind must be 'spikes' or 'readings', got {kind!r}")
    if not bool(bad.any()):
        return
    first = torch.nonzero(bad)[0] if isinstance(bad, torch.Tensor) else np.argwhere(bad)[0]
    trial, channel, t = (int(i) for i in first)
    raise ValueError(f"{what} expects {wanted}; trial {trial}, channel {channel} holds "
                     f"{float(x[trial, channel, t])!r} at {unit} {t}")


def json_like(value):
    """``value`` with tuples as lists, dict keys as strings and numpy scalars as
    Python ones (what JSON and a saved model's kwargs hold)."""
    if isinstance(value, dict):
        return {str(k): json_like(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [json_like(v) for v in value]
    return value.item() if isinstance(value, np.generic) else value
