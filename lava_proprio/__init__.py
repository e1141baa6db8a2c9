"""lava-proprio: neuromorphic proprioception on Lava.

The pipeline, one subpackage per stage::

    sensors  -> encoding -> data -> models -> training -> deploy
    (sim produces datasets in the same format as recorded ones)

Subpackages are imported lazily so that ``import lava_proprio`` stays cheap;
import the stage you need, e.g. ``from lava_proprio.encoding import encode``.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
