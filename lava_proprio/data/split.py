"""A seeded, stratified train/test split shared by every model of a comparison."""

from __future__ import annotations

import numpy as np

__all__ = ["stratified_split"]


def stratified_split(labels, train_fraction: float = 0.8, seed: int = 0):
    """Split trial indices into train and test, class by class.

    Each class ``c`` with ``n_c`` trials contributes ``round(train_fraction * n_c)``
    trials to train (at least one to each side when ``n_c >= 2``; a class with a
    single trial goes to train), drawn by a ``numpy`` Generator seeded with
    ``seed``, so the same labels and seed always give the same split.

    scikit-learn's ``train_test_split(stratify=...)`` rounds the class shares
    globally and refuses classes with a single trial; splitting per class gives
    the exact per-class counts the paper's protocol (80 % of each object) asks for.

    Parameters
    ----------
    labels : array of int (N,)
        Class of each trial.
    train_fraction : float
        Share of each class that goes to train, in (0, 1).
    seed : int
        Seed of the shuffle.

    Returns
    -------
    train_indices, test_indices : list of int
        Sorted trial indices; together they cover ``range(N)`` exactly once.
    """
    labels = np.asarray(labels)
    if labels.ndim != 1:
        raise ValueError(f"stratified_split: labels must be 1-D, got shape {labels.shape}")
    if not 0.0 < float(train_fraction) < 1.0:
        raise ValueError(f"stratified_split: train_fraction must be in (0, 1), got {train_fraction}")
    rng = np.random.default_rng(seed)
    train, test = [], []
    for c in np.unique(labels):
        idx = np.flatnonzero(labels == c)
        idx = idx[rng.permutation(idx.size)]
        n_train = int(round(float(train_fraction) * idx.size))
        if idx.size >= 2:
            n_train = min(max(n_train, 1), idx.size - 1)
        else:
            n_train = idx.size
        train.extend(idx[:n_train].tolist())
        test.extend(idx[n_train:].tolist())
    return sorted(int(i) for i in train), sorted(int(i) for i in test)
