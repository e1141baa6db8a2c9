"""FileSource: a Lava Process that replays the trials of a dataset file (model in models.py)."""

from __future__ import annotations

import numpy as np
from lava.magma.core.process.ports.ports import OutPort
from lava.magma.core.process.variable import Var

from lava_proprio.data.dataset_file import DatasetFile
from lava_proprio.errors import whole_number
from lava_proprio.lava_types import CheckedProcess
from lava_proprio.sensors.replay import Schedule, grid_steps

__all__ = ["FileSource"]


class FileSource(CheckedProcess):
    """Replays the raw readings of chosen trials of a dataset file on the 1 ms grid.

    Each trial plays at its recorded rate: reading ``k`` becomes visible at step
    ``ceil(k * 1000 / fs)`` and is held until the next one (see
    :func:`lava_proprio.sensors.replay.hold_indices`), for
    ``floor(length * 1000 / fs)`` steps. A pause of ``pause_ms`` steps follows each
    trial; during a pause ``trial_out`` is -1 and ``s_out`` holds the last reading
    of the trial just played.

    Parameters
    ----------
    path : str or Path
        Dataset file (docs/dataset-format.md).
    trials : sequence of int, optional
        File indices of the trials to play, in order; default all.
    pause_ms : int
        Steps between trials (default 100).
    loop : bool
        Start again from the first trial after the last (and its pause);
        otherwise idle with ``trial_out = -1`` after the last trial.

    Ports
    -----
    s_out : OutPort (C,)
        The readings visible at this step (float).
    trial_out : OutPort (1,)
        File index of the trial being played, -1 during pauses (int32).

    Vars
    ----
    trial : (1,) int
        As ``trial_out``.
    label : (1,) int
        The playing trial's class index (-1 during pauses).
    trial_step : (1,) int
        Steps since the playing trial started (-1 during pauses).

    Attributes
    ----------
    schedule : Schedule
        Start and length of every trial; ``schedule.total_steps`` plays them all.
    label_names, channel_names : list of str
    labels : ndarray
        Class index of each scheduled trial.
    """

    def __init__(self, path, trials=None, pause_ms: int = 100, loop: bool = False, name=None, log_config=None):
        super().__init__(path=str(path), name=name, log_config=log_config)
        with DatasetFile(path) as f:
            n_channels = f.n_channels
            fs = f.sample_rate_hz
            chosen = np.arange(f.n_trials) if trials is None else np.asarray(trials, dtype=np.int64).reshape(-1)
            if chosen.size == 0:
                raise ValueError(f"{path}: FileSource needs at least one trial")
            bad = chosen[(chosen < 0) | (chosen >= f.n_trials)]
            if bad.size:
                raise ValueError(f"{path}: trial {int(bad[0])} out of range (file has {f.n_trials} trials)")
            steps = grid_steps(f.lengths[chosen], fs)
            if np.any(steps < 1):
                j = int(np.flatnonzero(steps < 1)[0])
                raise ValueError(f"{path}: trial {int(chosen[j])} is shorter than one 1 ms step")
            for i in np.unique(chosen):  # fail here, not inside the running graph
                f.raw_trial(int(i))
            labels = f.labels[chosen].copy()
            self.label_names = list(f.label_names)
            self.channel_names = list(f.channel_names)
            self.calibration = f.calibration.copy()
        pause_ms = whole_number(pause_ms, "FileSource: pause_ms", minimum=0)
        self.schedule = Schedule.build(chosen, steps, pause_ms, loop)
        self.labels = labels
        self.sample_rate_hz = fs
        self.proc_params["schedule"] = self.schedule
        self.proc_params["labels"] = labels
        self.proc_params["sample_rate_hz"] = fs
        self.s_out = OutPort(shape=(n_channels,))
        self.trial_out = OutPort(shape=(1,))
        self.trial = Var(shape=(1,), init=np.array([-1]))
        self.label = Var(shape=(1,), init=np.array([-1]))
        self.trial_step = Var(shape=(1,), init=np.array([-1]))

    @property
    def n_channels(self) -> int:
        return self.s_out.shape[0]
