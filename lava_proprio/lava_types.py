"""The Lava declarations the package's Processes and ProcessModels share.

A ProcessModel declares each port and Var of its Process as a class
attribute holding a ``LavaPyType`` (lava-nc's convention). The ones that
recur across our models are made here, once: the trial number that travels
source -> network -> Decision (int32), the readings the sources send
(floats), and the int64 Vars that hold counters, histories and status.

:class:`CheckedProcess` is the base of every Process in the package: it
lets a constructor refuse its arguments before or after
``AbstractProcess.__init__`` has run.

A base module: it imports nothing of the package.
"""

from __future__ import annotations

import numpy as np
from lava.magma.core.model.py.ports import PyInPort, PyOutPort
from lava.magma.core.model.py.type import LavaPyType
from lava.magma.core.process.process import AbstractProcess

__all__ = ["CheckedProcess", "int64_var", "trial_in_port", "trial_out_port", "readings_out_port"]


class CheckedProcess(AbstractProcess):
    """An ``AbstractProcess`` whose constructor may refuse its arguments first.

    ``AbstractProcess.__del__`` stops the process's runtime, which
    ``AbstractProcess.__init__`` creates. A constructor that raises on bad
    arguments before calling it would otherwise leave an object whose garbage
    collection prints an ``AttributeError`` after the user's own clear error.
    """

    def __del__(self):
        if "_runtime" in self.__dict__:
            super().__del__()


def int64_var() -> LavaPyType:
    """An int64 Var (counters, histories, status words)."""
    return LavaPyType(np.ndarray, np.int64, precision=64)


def trial_in_port() -> LavaPyType:
    """The trial-number input (int32, -1 between trials)."""
    return LavaPyType(PyInPort.VEC_DENSE, np.int32, precision=32)


def trial_out_port() -> LavaPyType:
    """The trial-number output of a source (int32, -1 between trials)."""
    return LavaPyType(PyOutPort.VEC_DENSE, np.int32, precision=32)


def readings_out_port() -> LavaPyType:
    """A source's sensor readings, one float per channel and step."""
    return LavaPyType(PyOutPort.VEC_DENSE, float)
