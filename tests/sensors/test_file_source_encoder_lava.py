"""FileSource -> SpindleEncoder in a real Lava graph gives exactly encode()'s spikes."""

import numpy as np
from lava.magma.core.run_conditions import RunSteps
from lava_proprio.run_config import SimConfig
from probe_sensors import Probe

from lava_proprio.data import encode_dataset, read_dataset, write_dataset
from lava_proprio.encoding import SpindleEncoder
from lava_proprio.sensors import FileSource
from lava_proprio.sensors.emulator import grasp_signal


def test_replayed_trials_encode_bit_for_bit(tmp_path):
    fs = 350.0
    sig = grasp_signal(2, period_s=0.4, seed=5)
    trials = [np.stack([sig(k / fs + off) for k in range(n)], axis=1).astype(np.float32)
              for n, off in ((140, 0.0), (105, 0.1), (126, 0.2))]
    path = tmp_path / "play.h5"
    write_dataset(path, trials, [0, 1, 1], fs, ["a", "b"])
    encode_dataset(path, seed=11, progress=False)
    d = read_dataset(path)

    src = FileSource(path, trials=[2, 0, 1], pause_ms=9)
    enc = SpindleEncoder(calibration=d.calibration, seed=11)
    total = src.schedule.total_steps
    probe = Probe(4, total)
    src.s_out.connect(enc.a_in)
    src.trial_out.connect(enc.trial_in)
    enc.s_out.connect(probe.a_in)
    try:
        src.run(condition=RunSteps(num_steps=total), run_cfg=SimConfig(select_tag="fixed_pt"))
        out = probe.data.get().astype(bool)
    finally:
        src.stop()
    played = np.zeros(total, dtype=bool)
    for trial, start, n in zip(src.schedule.trials, src.schedule.starts, src.schedule.n_steps):
        # Same spikes, step for step, as the file's (encode_dataset -> encode with (seed, trial)).
        np.testing.assert_array_equal(out[:, start:start + n], d.spikes[trial, :, :n])
        played[start:start + n] = True
    assert out[:, played].sum() > 50
    assert not out[:, ~played].any()          # silent in the pauses
