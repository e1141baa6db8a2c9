"""Helpers the models and their fit share: label checks and atomic checkpoint saves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from lava_proprio.atomic import replace_file

__all__ = ["atomic_torch_save", "check_labels", "json_like"]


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


def json_like(value):
    """``value`` with tuples as lists, dict keys as strings and numpy scalars as
    Python ones (what JSON and a saved model's kwargs hold)."""
    if isinstance(value, dict):
        return {str(k): json_like(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [json_like(v) for v in value]
    return value.item() if isinstance(value, np.generic) else value
