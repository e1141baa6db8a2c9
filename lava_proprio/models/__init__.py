"""Classifiers: the paper's hybrid SNN, its CUBA ablation and the baselines.

All share one interface: ``fit(x, y, ...)``, ``predict(x)``,
``accuracy_over_time(x, y, step_ms=100)``, ``save(path)`` and
:func:`load_model`. ``input_kind`` says which array of a dataset a model
reads (``"spikes"`` (N, 2C, T) or ``"raw"`` (N, C, S)).
"""

from lava_proprio.models.base import load_model
from lava_proprio.models.knn import KNNRaw, KNNSpike
from lava_proprio.models.lstm import LSTMClassifier
from lava_proprio.models.snn import CubaSNN, HybridSNN

#: The protocol's model keys, in the order of the paper's Table III.
MODEL_CLASSES = {
    "hybrid": HybridSNN,
    "cuba": CubaSNN,
    "lstm": LSTMClassifier,
    "knn-raw": KNNRaw,
    "knn-spike": KNNSpike,
}
MODEL_KEYS = tuple(MODEL_CLASSES)

__all__ = ["HybridSNN", "CubaSNN", "LSTMClassifier", "KNNRaw", "KNNSpike", "load_model",
           "MODEL_CLASSES", "MODEL_KEYS"]
