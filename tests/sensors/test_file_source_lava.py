"""FileSource in a real Lava graph (SimConfig, fixed_pt)."""

import numpy as np
import pytest
from lava.magma.core.run_conditions import RunSteps
from lava_proprio.run_config import SimConfig
from probe_sensors import Probe

from lava_proprio.data import write_dataset
from lava_proprio.sensors import FileSource
from lava_proprio.sensors.replay import Schedule, hold_on_grid

CFG = SimConfig(select_tag="fixed_pt")


@pytest.fixture()
def dataset(tmp_path):
    rng = np.random.default_rng(0)
    trials = [rng.uniform(10, 40, size=(3, n)).astype(np.float32) for n in (35, 52, 21)]  # 350 Hz
    path = tmp_path / "replay.h5"
    write_dataset(path, trials, [1, 0, 2], 350.0, ["apple", "ball", "cup"])
    return path, trials


def test_replays_trials_on_the_1ms_grid_with_pauses(dataset):
    path, trials = dataset
    src = FileSource(path, trials=[2, 0], pause_ms=7)
    # 21 samples at 350 Hz = 60 ms, 35 samples = 100 ms.
    assert src.schedule.n_steps.tolist() == [60, 100]
    assert src.schedule.starts.tolist() == [0, 67]
    total = src.schedule.total_steps + 5
    values, trial_ids = Probe(3, total), Probe(1, total)
    src.s_out.connect(values.a_in)
    src.trial_out.connect(trial_ids.a_in)
    try:
        src.run(condition=RunSteps(num_steps=10), run_cfg=CFG)
        assert src.trial.get()[0] == 2 and src.label.get()[0] == 2 and src.trial_step.get()[0] == 9
        src.run(condition=RunSteps(num_steps=total - 10), run_cfg=CFG)
        v, tid = values.data.get(), trial_ids.data.get()[0]
        assert src.trial.get()[0] == -1 and src.label.get()[0] == -1   # idle after the last trial
    finally:
        src.stop()
    # Reading k is visible from step ceil(k * 1000 / 350) on: step n shows reading (n * 350) // 1000.
    n = np.arange(60)
    np.testing.assert_array_equal(v[:, :60], trials[2][:, (n * 350) // 1000])
    n = np.arange(100)
    np.testing.assert_array_equal(v[:, 67:167], trials[0][:, (n * 350) // 1000])
    np.testing.assert_array_equal(v[:, 67:167], hold_on_grid(trials[0], 350.0))
    # Pauses hold the last reading of the trial just played; trial_out is -1 there.
    np.testing.assert_array_equal(v[:, 60:67], np.repeat(trials[2][:, -1:], 7, axis=1))
    np.testing.assert_array_equal(v[:, 167:], np.repeat(trials[0][:, -1:], 5, axis=1))
    np.testing.assert_array_equal(tid, [2] * 60 + [-1] * 7 + [0] * 100 + [-1] * 5)


def test_schedule_loop_and_locate():
    s = Schedule.build([4, 1], [3, 2], pause_ms=1, loop=True)
    seen = []
    for step in range(14):
        j, k = s.locate(step)
        seen.append(int(s.trials[j]) if k < s.n_steps[j] else -1)
    assert s.total_steps == 6 and s.period == 7
    assert seen == [4, 4, 4, -1, 1, 1, -1] * 2


def test_bad_requests_fail_before_the_graph_runs(dataset, tmp_path):
    path, _ = dataset
    with pytest.raises(ValueError, match="trial 3 out of range"):
        FileSource(path, trials=[0, 3])
    with pytest.raises(ValueError, match="pause_ms"):
        FileSource(path, pause_ms=-1)
    bad = tmp_path / "short.h5"
    write_dataset(bad, np.ones((1, 1, 1), np.float32), [0], 2000.0, ["a"])  # 0.5 ms
    with pytest.raises(ValueError, match="shorter than one 1 ms step"):
        FileSource(bad)
