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


_PROPHESEE_MODULE = "lava.lib.dl.slayer.object_detection.dataset.prophesee_automotive"


class _QuietProphesee:
    """Meta-path finder that loads lava-dl's Prophesee dataset module with stdout captured.

    ``import lava.lib.dl.slayer`` imports that module, which prints a three-line warning to
    *stdout* when the optional Prophesee toolbox is missing: noise in every command's output
    (and in ``run``'s decision lines) about a dataset this library never uses. Only those
    lines are dropped; anything else the module prints is passed on.
    """

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name != _PROPHESEE_MODULE:
            return None
        import importlib.machinery

        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None and hasattr(spec.loader, "exec_module"):
            spec.loader = _QuietLoader(spec.loader)
        return spec


class _QuietLoader:
    def __init__(self, loader):
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module):
        import contextlib
        import io
        import sys

        captured = io.StringIO()
        try:
            with contextlib.redirect_stdout(captured):
                self._loader.exec_module(module)
        finally:
            kept = [line for line in captured.getvalue().splitlines(keepends=True)
                    if not _is_prophesee_warning(line)]
            sys.stdout.write("".join(kept))


def _is_prophesee_warning(line: str) -> bool:
    text = line.strip()
    return (text == "WARNING: Prophesee Dataset Toolbox could not be found!"
            or text == "Only Prophesee DVS demo will not run properly."
            or text.startswith("Please install it from https://github.com/prophesee-ai/"))


def _quiet_lava_dl_import() -> None:
    import sys

    if not any(isinstance(f, _QuietProphesee) for f in sys.meta_path):
        sys.meta_path.insert(0, _QuietProphesee())


_quiet_lava_dl_import()
_prepare_multiprocessing()
