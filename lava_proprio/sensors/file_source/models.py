"""The FileSource's CPU ProcessModel (``floating_pt``: readings are floats)."""

from __future__ import annotations

import numpy as np
from lava.magma.core.decorator import implements, requires, tag
from lava.magma.core.model.py.model import PyLoihiProcessModel
from lava.magma.core.model.py.ports import PyOutPort
from lava.magma.core.resources import CPU
from lava.magma.core.sync.protocols.loihi_protocol import LoihiProtocol

from lava_proprio.data.dataset_file import DatasetFile
from lava_proprio.lava_types import int64_var, readings_out_port, trial_out_port
from lava_proprio.sensors.file_source.process import FileSource
from lava_proprio.sensors.replay import Schedule, hold_on_grid

__all__ = ["PyFileSourceModel"]


@implements(proc=FileSource, protocol=LoihiProtocol)
@requires(CPU)
@tag("floating_pt")
class PyFileSourceModel(PyLoihiProcessModel):
    """Plays the schedule; reads each trial from the file when it starts."""

    s_out: PyOutPort = readings_out_port()
    trial_out: PyOutPort = trial_out_port()
    trial: np.ndarray = int64_var()
    label: np.ndarray = int64_var()
    trial_step: np.ndarray = int64_var()

    def __init__(self, proc_params):
        super().__init__(proc_params)
        self._path = proc_params["path"]
        self._schedule: Schedule = proc_params["schedule"]
        self._labels = proc_params["labels"]
        self._fs = proc_params["sample_rate_hz"]
        self._file = None
        self._loaded = -1       # schedule position whose grid is in memory
        self._grid = None       # (C, n_steps) readings held on the 1 ms grid
        self._trial_out = np.full((1,), -1, dtype=np.int32)

    def _load(self, j: int):
        if self._file is None:
            self._file = DatasetFile(self._path)
        raw = self._file.raw_trial(int(self._schedule.trials[j]))
        self._grid = np.ascontiguousarray(
            hold_on_grid(raw.astype(np.float64), self._fs, int(self._schedule.n_steps[j])))
        self._loaded = j

    def run_spk(self):
        j, k = self._schedule.locate(self.time_step - 1)
        if j != self._loaded:
            self._load(j)
        n = self._grid.shape[1]
        if k < n:
            self.trial[0] = self._schedule.trials[j]
            self.label[0] = self._labels[j]
            self.trial_step[0] = k
            self.s_out.send(self._grid[:, k])
        else:  # pause after trial j: hold its last reading
            self.trial[0] = -1
            self.label[0] = -1
            self.trial_step[0] = -1
            self.s_out.send(self._grid[:, n - 1])
        self._trial_out[0] = self.trial[0]
        self.trial_out.send(self._trial_out)
