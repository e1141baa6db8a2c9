"""Lava Processes (process.py) and their CPU ProcessModels (models.py).

Kept apart from the rest of :mod:`lava_proprio.deploy` because Lava's
compiler imports every module next to a Process when it looks for models.
"""

from lava_proprio.deploy.procs import models  # noqa: F401  registers the ProcessModels
from lava_proprio.deploy.procs.process import Decision, DecidingNetwork, FusedNetwork

__all__ = ["Decision", "DecidingNetwork", "FusedNetwork"]
