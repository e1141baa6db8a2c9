"""The fused network: all layers of an exported SNN in one Lava Process (process.py), and
:class:`DecidingNetwork` with the Decision inside it; CPU ProcessModels in models.py."""

from lava_proprio.deploy.fused_network import models  # noqa: F401  registers the ProcessModels
from lava_proprio.deploy.fused_network.process import DecidingNetwork, FusedNetwork

__all__ = ["DecidingNetwork", "FusedNetwork"]
