"""SLAYER training and the paper's protocol.

- :func:`train_torch` (the torch models' own fit, :mod:`lava_proprio.models.fitting`):
  Adam on a model's own loss (SLAYER's spike-rate loss for the SNNs), checkpoints,
  resume, progress bars.
- :func:`run_protocol`: split, repeats, evaluation, results.json/md and plots
  (what ``lava-proprio train`` runs).
- :class:`RunDir`: the run directory's layout (read by export, verify and the demo);
- :func:`write_report`: rebuild results.md and figures of a run
  (``lava-proprio report``).
"""

from lava_proprio.models.fitting import enable_accel, pick_device, train_torch
from lava_proprio.training.protocol import evaluate_model, resolve_models, run_protocol
from lava_proprio.training.report import PAPER_TABLE_III, write_report
from lava_proprio.training.run_dir import RunDir

__all__ = ["train_torch", "run_protocol", "write_report", "evaluate_model", "resolve_models",
           "pick_device", "enable_accel", "PAPER_TABLE_III", "RunDir"]
