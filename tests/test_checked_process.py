"""Every Process of the package refuses bad arguments with its own error alone.

``AbstractProcess.__del__`` stops a runtime that ``AbstractProcess.__init__``
creates; a constructor that raises before calling it used to leave an object
whose garbage collection printed an AttributeError after the user's error.
:class:`lava_proprio.lava_types.CheckedProcess` is the one guard against it.
"""

import gc
import sys

import numpy as np
import pytest
from lava.magma.core.process.process import AbstractProcess

from lava_proprio.deploy.decision.process import Decision
from lava_proprio.deploy.fused_network.process import DecidingNetwork, FusedNetwork
from lava_proprio.encoding.spindle_encoder.process import SpindleEncoder
from lava_proprio.lava_types import CheckedProcess
from lava_proprio.sensors.file_source.process import FileSource
from lava_proprio.sensors.sensor_source.process import SensorSource


def _refused(make, error=ValueError):
    """Exceptions Python could not raise (those of ``__del__``) once ``make``'s refusal is collected."""
    seen = []
    # set here, not in a fixture: pytest installs its own hook around each test's call
    hook, sys.unraisablehook = sys.unraisablehook, lambda info: seen.append(info.exc_value)
    try:
        with pytest.raises(error) as caught:
            make()
        del caught  # the traceback holds the half-built object
        gc.collect()
    finally:
        sys.unraisablehook = hook
    return seen


REFUSALS = {
    "SpindleEncoder": lambda: SpindleEncoder(calibration=np.zeros((4, 3))),
    "Decision": lambda: Decision(n_classes=3, trial_input=False),
    "Decision realtime": lambda: Decision(n_classes=3, realtime_hz=-1.0),
    "SensorSource": lambda: SensorSource("socket://localhost:1", n_channels=0),
    "SensorSource encoding": lambda: SensorSource("socket://localhost:1", encoding="morse"),
    "FileSource": lambda: FileSource("/nonexistent/lava-proprio.h5"),
}


@pytest.mark.parametrize("name", sorted(REFUSALS))
def test_a_refused_process_leaves_no_error_at_collection(name):
    error = (FileNotFoundError, OSError, ValueError) if name == "FileSource" else ValueError
    assert _refused(REFUSALS[name], error) == []


@pytest.mark.parametrize("cls", [SpindleEncoder, Decision, SensorSource, FileSource, FusedNetwork,
                                 DecidingNetwork])
def test_every_process_is_checked(cls):
    assert issubclass(cls, CheckedProcess)


def test_the_guard_is_what_keeps_collection_quiet():
    # the same early refusal on a bare AbstractProcess does print at collection
    class Bare(AbstractProcess):
        def __init__(self):
            raise ValueError("refused")

    class Checked(CheckedProcess):
        def __init__(self):
            raise ValueError("refused")

    assert _refused(Checked) == []
    seen = _refused(Bare)
    assert len(seen) == 1 and isinstance(seen[0], AttributeError)
