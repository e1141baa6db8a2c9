"""lava-proprio: neuromorphic proprioception on Lava.

The pipeline, one subpackage per stage::

    sensors  -> encoding -> data -> models -> training -> deploy
    (sim produces datasets in the same format as recorded ones)

Imports run one way, lowest layer first (docs/architecture.md, checked by
tests/test_architecture.py): base (timebase, atomic, run_config) < encoding,
accel < data < sensors, sim < models < training < deploy < cli < demo.

Subpackages are imported lazily so that ``import lava_proprio`` stays cheap
(it only prepares Lava's multiprocessing, see below); import the stage you
need, e.g. ``from lava_proprio.encoding import encode``.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]


def _prepare_multiprocessing() -> None:
    # Lava sets multiprocessing's 'fork' start method when its message
    # infrastructure is first imported, and that fails once anything else (a
    # tqdm bar, torch, a process pool) has used the default context. Importing
    # it with the package lets a user simulate or encode with progress bars and
    # then run a Lava graph in the same process.
    import lava.magma.runtime.message_infrastructure.multiprocessing  # noqa: F401


_prepare_multiprocessing()
