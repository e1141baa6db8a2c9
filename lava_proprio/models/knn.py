"""k-nearest-neighbour baselines (scikit-learn ``KNeighborsClassifier``).

``KNNRaw`` compares raw sequences along time (per-channel standardised
readings, flattened); ``KNNSpike`` compares spike counts in sliding windows
(``window_ms`` long, every ``stride_ms``; default 100 ms windows every
100 ms). Both use the Euclidean metric; ``k`` is chosen by stratified
cross-validation (``GridSearchCV``) on the training split only.

Accuracy over time uses only the features available by t: the raw samples
recorded by t, or the count windows that have closed by t. For each t the
training set is cut the same way and a k-NN with the cross-validated k is
fitted on it, so every prefix is compared with prefixes. Before any feature
exists the decision is the training split's most common class (chance).

Saved as arrays (training features, labels, k, normalisation) plus the
constructor config; nothing is pickled.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

from lava_proprio.errors import positive_number, whole_number
from lava_proprio.models.base import ClassifierInterface, check_from_data_settings
from lava_proprio.models.utils import check_labels, check_values
from lava_proprio.models.timeline import time_points
from lava_proprio.timebase import duration_ms, samples_by

K_GRID = (1, 3, 5, 7, 9, 11, 15, 21)


def choose_k(features: np.ndarray, y: np.ndarray, k_grid, cv_folds: int, seed: int):
    """Best k by stratified ``cv_folds``-fold grid search; returns (k, scores dict)."""
    from sklearn.model_selection import GridSearchCV, StratifiedKFold
    from sklearn.neighbors import KNeighborsClassifier

    counts = np.bincount(y)
    folds = int(min(cv_folds, counts[counts > 0].min()))
    if folds < 2:
        return 1, {}
    largest_fit = len(y) - int(np.ceil(len(y) / folds))
    grid = [int(k) for k in k_grid if int(k) <= largest_fit] or [1]
    search = GridSearchCV(
        KNeighborsClassifier(),
        {"n_neighbors": grid},
        cv=StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed),
    )
    search.fit(features, y)
    scores = {int(k): float(s) for k, s in zip(grid, search.cv_results_["mean_test_score"])}
    return int(search.best_params_["n_neighbors"]), scores


class _KNNBase(ClassifierInterface):
    def __init__(self, n_inputs: int, n_classes: int, k_grid: Sequence[int] = K_GRID,
                 cv_folds: int = 5, seed: int = 0):
        if int(n_inputs) < 1 or int(n_classes) < 2:
            raise ValueError(f"need n_inputs >= 1 and n_classes >= 2, got {n_inputs}, {n_classes}")
        if isinstance(k_grid, (str, bytes)) or not k_grid:
            raise ValueError(f"k_grid must hold positive ints, got {k_grid!r}")
        self.n_inputs = int(n_inputs)
        self.n_classes = int(n_classes)
        self.k_grid = tuple(whole_number(k, "k_grid's k") for k in k_grid)
        self.cv_folds = whole_number(cv_folds, "cv_folds")
        self.seed = whole_number(seed, "seed", minimum=0)
        self.k_ = None
        self.cv_scores_ = {}
        self.metadata = {}

    def fit_record(self) -> dict:
        return {"k": int(self.k_), "cv_scores": {str(a): b for a, b in self.cv_scores_.items()}}

    def _base_config(self) -> dict:
        return {"n_inputs": self.n_inputs, "n_classes": self.n_classes,
                "k_grid": list(self.k_grid), "cv_folds": self.cv_folds, "seed": self.seed}

    def _check_input(self, x) -> None:
        if x.ndim != 3 or x.shape[1] != self.n_inputs:
            raise ValueError(
                f"{type(self).__name__} expects arrays shaped (trials, {self.n_inputs}, time), got {x.shape}"
            )
        check_values(x, type(self).__name__, "spikes" if self.input_kind == "spikes" else "readings")

    def _check_fitted(self):
        if self.k_ is None:
            raise ValueError(f"{type(self).__name__} is not fitted yet")

    # subclasses: _prepare(x) -> per-trial feature array (N, C, L); _length_by(t) -> L' (features
    # available by t ms); _features_in(n) -> L' (features of a trial with n valid samples/steps)
    def fit(self, x, y, **_ignored):
        """Store the training features and choose k by cross-validation."""
        x = np.asarray(x)
        self._check_input(x)
        y = check_labels(y, self.n_classes)
        self.k_ = None
        if len(x) != len(y) or len(y) == 0:
            raise ValueError(f"need as many trials as labels: {len(x)} vs {len(y)}")
        self._set_normalisation(x)
        self.train_features_ = self._prepare(x)
        self.train_labels_ = y
        feats = self.train_features_.reshape(len(y), -1)
        self.k_, self.cv_scores_ = choose_k(feats, y, self.k_grid, self.cv_folds, self.seed)
        self.history_ = []
        return self

    def _set_normalisation(self, x) -> None:
        pass

    def _classify(self, train_feats, test_feats):
        from sklearn.neighbors import KNeighborsClassifier

        n_train = len(self.train_labels_)
        if train_feats.shape[1] == 0:  # nothing known yet: the majority class
            return np.full(len(test_feats), np.bincount(self.train_labels_).argmax(), dtype=np.int64)
        knn = KNeighborsClassifier(n_neighbors=min(self.k_, n_train))
        knn.fit(train_feats, self.train_labels_)
        return knn.predict(test_feats).astype(np.int64)

    def predictions_over_time(self, x, step_ms: int = 100, lengths=None, **_ignored):
        """Decisions at every ``step_ms`` from the features available by then.

        With ``lengths`` (valid samples or steps per trial, in ``x``'s own
        units) a trial uses only its valid features: one shorter than t keeps
        the decision of its end.
        """
        self._check_fitted()
        x = np.asarray(x)
        self._check_input(x)
        t_ms = time_points(self._duration_ms(x), step_ms)
        feats = self._prepare(x)
        n_tr, n = len(self.train_labels_), len(x)
        full = feats.shape[-1]
        if lengths is None:
            ends = np.full(n, full, dtype=np.int64)
        else:
            lengths = np.asarray(lengths, dtype=np.int64).reshape(-1)
            if lengths.shape != (n,):
                raise ValueError(f"need one length per trial ({n}), got {lengths.shape[0]}")
            ends = np.minimum([self._features_in(v) for v in lengths], full)
        preds = np.zeros((len(t_ms), n), dtype=np.int64)
        duration = self._duration_ms(x)
        for i, t in enumerate(t_ms):
            # at the trial's end: every feature (s * 1000 / fs need not be whole ms)
            length = np.minimum(self._length_by(t) if t < duration else full, ends)
            for used in np.unique(length):  # trials cut to the same features, classified together
                sel = length == used
                preds[i, sel] = self._classify(
                    self.train_features_[..., :used].reshape(n_tr, -1),
                    feats[sel][..., :used].reshape(int(sel.sum()), -1),
                )
        return t_ms, preds

    def predict(self, x, lengths=None, **_ignored) -> np.ndarray:
        t_ms, preds = self.predictions_over_time(x, step_ms=self._duration_ms(np.asarray(x)), lengths=lengths)
        return preds[-1]

    # -- persistence ---------------------------------------------------------
    def _payload(self) -> dict:
        self._check_fitted()
        arrays = {"train_features": torch.as_tensor(np.ascontiguousarray(self.train_features_)),
                  "train_labels": torch.as_tensor(self.train_labels_)}
        arrays.update(self._extra_arrays())
        return {"arrays": arrays, "k": int(self.k_),
                "cv_scores": {str(k): v for k, v in self.cv_scores_.items()}}

    def _extra_arrays(self) -> dict:
        return {}

    def _restore(self, payload: dict) -> None:
        arrays = payload["arrays"]
        self.train_features_ = arrays["train_features"].numpy()
        self.train_labels_ = arrays["train_labels"].numpy().astype(np.int64)
        self.k_ = int(payload["k"])
        self.cv_scores_ = {int(k): float(v) for k, v in payload["cv_scores"].items()}
        self._restore_extra(arrays)

    def _restore_extra(self, arrays) -> None:
        pass


class KNNRaw(_KNNBase):
    """k-NN on the raw readings along time (input raw (N, C, S))."""

    key = "knn-raw"
    input_kind = "raw"

    @classmethod
    def from_data(cls, data, seed: int = 0, **other_models_settings):
        check_from_data_settings(cls, other_models_settings)
        return cls(cls.n_inputs_of(data), data.n_classes, sample_rate_hz=float(data.sample_rate_hz),
                   seed=int(seed))

    def __init__(self, n_inputs, n_classes, sample_rate_hz: float = 350.0, **kwargs):
        super().__init__(n_inputs, n_classes, **kwargs)
        self.sample_rate_hz = positive_number(sample_rate_hz, "sample_rate_hz")
        self.mean_ = np.zeros(self.n_inputs, np.float32)
        self.std_ = np.ones(self.n_inputs, np.float32)

    def config(self) -> dict:
        return {**self._base_config(), "sample_rate_hz": self.sample_rate_hz}

    def _set_normalisation(self, x) -> None:
        xs = np.asarray(x, dtype=np.float64)
        self.mean_ = xs.mean(axis=(0, 2)).astype(np.float32)
        std = xs.std(axis=(0, 2))
        std[std < 1e-12] = 1.0
        self.std_ = std.astype(np.float32)

    def _prepare(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=np.float32)
        if self.k_ is not None and x.shape[-1] != self.train_features_.shape[-1]:
            raise ValueError(
                f"KNNRaw was fitted on {self.train_features_.shape[-1]} samples per trial, got {x.shape[-1]}"
            )
        return (x - self.mean_[:, None]) / self.std_[:, None]

    def _duration_ms(self, x) -> int:
        return duration_ms(x.shape[-1], self.sample_rate_hz)

    def _length_by(self, t_ms) -> int:
        return int(samples_by(t_ms, self.sample_rate_hz))

    def _features_in(self, n_samples: int) -> int:
        return int(n_samples)  # one feature column per sample

    def _extra_arrays(self) -> dict:
        return {"mean": torch.as_tensor(self.mean_), "std": torch.as_tensor(self.std_)}

    def _restore_extra(self, arrays) -> None:
        self.mean_ = arrays["mean"].numpy()
        self.std_ = arrays["std"].numpy()


class KNNSpike(_KNNBase):
    """k-NN on spike counts in sliding windows (input spikes (N, 2C, T), 1 ms steps)."""

    key = "knn-spike"
    input_kind = "spikes"

    @classmethod
    def from_data(cls, data, seed: int = 0, window_ms: int = 100, stride_ms: int | None = None,
                  **other_models_settings):
        check_from_data_settings(cls, other_models_settings, own=("window_ms", "stride_ms"))
        return cls(cls.n_inputs_of(data), data.n_classes, window_ms=int(window_ms),
                   stride_ms=int(stride_ms or window_ms), seed=int(seed))

    def __init__(self, n_inputs, n_classes, window_ms: int = 100, stride_ms: int | None = None, **kwargs):
        super().__init__(n_inputs, n_classes, **kwargs)
        self.window_ms = whole_number(window_ms, "window_ms")
        self.stride_ms = whole_number(stride_ms, "stride_ms") if stride_ms is not None else self.window_ms

    def config(self) -> dict:
        return {**self._base_config(), "window_ms": self.window_ms, "stride_ms": self.stride_ms}

    def window_counts(self, spikes) -> np.ndarray:
        """Counts (N, 2C, W) in windows [s, s+window) for s = 0, stride, ..."""
        spikes = np.asarray(spikes)
        t = spikes.shape[-1]
        if t < self.window_ms:
            raise ValueError(f"trials of {t} ms are shorter than the {self.window_ms} ms count window")
        if self.k_ is not None and t != self._fitted_steps():
            raise ValueError(f"KNNSpike was fitted on {self._fitted_steps()} ms trials, got {t} ms")
        c = np.zeros(spikes.shape[:-1] + (t + 1,), dtype=np.int32)
        np.cumsum(spikes, axis=-1, dtype=np.int32, out=c[..., 1:])
        starts = np.arange(0, t - self.window_ms + 1, self.stride_ms)
        return (c[..., starts + self.window_ms] - c[..., starts]).astype(np.float32)

    _prepare = window_counts

    def _fitted_steps(self) -> int:
        return int(self.steps_)

    def fit(self, x, y, **kwargs):
        self.k_ = None
        self.steps_ = int(np.asarray(x).shape[-1])
        return super().fit(x, y, **kwargs)

    def _duration_ms(self, x) -> int:
        return int(x.shape[-1])

    def _length_by(self, t_ms) -> int:
        # windows closed by t: start + window <= t
        if t_ms < self.window_ms:
            return 0
        return int((t_ms - self.window_ms) // self.stride_ms + 1)

    def _features_in(self, n_steps: int) -> int:
        return self._length_by(n_steps)  # the windows closed by the trial's end (1 ms steps)

    def _extra_arrays(self) -> dict:
        return {"steps": torch.tensor(self.steps_)}

    def _restore_extra(self, arrays) -> None:
        self.steps_ = int(arrays["steps"])
