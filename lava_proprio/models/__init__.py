"""Classifiers: the paper's hybrid SNN, its CUBA ablation and the baselines.

All share one interface: ``fit(x, y, ...)``, ``predict(x)``,
``accuracy_over_time(x, y, step_ms=100)``, ``save(path)`` and
:func:`load_model`. Each class describes itself (``key``, ``input_kind``,
``trains_by_epochs``, ``from_data``, ``fit_record``; see
:class:`~lava_proprio.models.base.ClassifierInterface`); the protocol, verify
and the report ask it.
"""

from lava_proprio.models.base import load_model, model_class_named
from lava_proprio.models.knn import KNNRaw, KNNSpike
from lava_proprio.models.lstm import LSTMClassifier
from lava_proprio.models.snn import CubaSNN, HybridSNN

#: The protocol's models by key, in the order of the paper's Table III.
MODEL_CLASSES = {cls.key: cls for cls in (HybridSNN, CubaSNN, LSTMClassifier, KNNRaw, KNNSpike)}
MODEL_KEYS = tuple(MODEL_CLASSES)

__all__ = ["HybridSNN", "CubaSNN", "LSTMClassifier", "KNNRaw", "KNNSpike", "load_model",
           "model_class_named", "MODEL_CLASSES", "MODEL_KEYS"]
