"""The SpindleEncoder Lava process: real graphs, spikes equal ``encode`` bit for bit."""

import numpy as np
import pytest

# Lava fixes multiprocessing's start method when its runtime is first imported;
# do it at collection, before any other test touches multiprocessing.
import lava.magma.runtime.message_infrastructure.multiprocessing  # noqa: F401,E402
from lava.magma.core.run_conditions import RunSteps
from lava_proprio.run_config import SimConfig
from lava.proc.io.sink import RingBuffer as Sink
from lava.proc.io.source import RingBuffer as Source

from lava_proprio.encoding import SpindleEncoder, SpindleStream, encode
from lava_proprio.encoding.conditioning import resample
from lava_proprio.encoding.demo import grasp_profile

FS = 350.0


def _trials(n=3, seconds=0.6, integer=False):
    raw = np.stack([grasp_profile(duration_s=seconds, fs=FS, seed=s) for s in range(n)])
    if integer:
        raw = np.round(raw)  # ADC counts: what a fixed_pt (int32) source can carry
    return raw


def _run(procs, sink, steps, tag):
    try:
        sink.run(condition=RunSteps(num_steps=steps), run_cfg=SimConfig(select_tag=tag))
        data = sink.data.get()
        extra = [p.get() for p in procs]
    finally:
        sink.stop()
    return data, extra


def test_lava_graph_with_trial_switches_equals_encode_floating_pt():
    raw = _trials()
    gd = np.array([0.0, 70.0, 100.0, 140.0])
    spikes, stats = encode(raw, FS, seed=7, gamma_dynamic=gd, return_stats=True)
    grid, _ = resample(raw, FS)
    steps = grid.shape[2]
    # -1 (idle) for 5 steps, trial 0, 4 idle steps, trial 2, trial 1 straight after
    played = [(-1, 5), (0, steps), (-1, 4), (2, steps), (1, steps)]
    readings, index, expected = [], [], []
    for k, n in played:
        readings.append(grid[k] if k >= 0 else np.full((4, n), 777.0))
        index.append(np.full(n, float(k)))
        expected.append(spikes[k] if k >= 0 else np.zeros((8, n), bool))
    readings = np.concatenate(readings, axis=1)
    index = np.concatenate(index)[None]
    expected = np.concatenate(expected, axis=1)
    total = readings.shape[1]

    source = Source(data=readings)
    trial_source = Source(data=index)
    encoder = SpindleEncoder(calibration=stats.calibration, gamma_dynamic=gd, seed=7)
    sink = Sink(shape=(8,), buffer=total)
    source.s_out.connect(encoder.a_in)
    trial_source.s_out.connect(encoder.trial_in)
    encoder.s_out.connect(sink.a_in)
    data, (trial,) = _run([encoder.trial], sink, total, "floating_pt")
    out = data.astype(bool)
    assert out.shape == expected.shape
    np.testing.assert_array_equal(out, expected)
    assert expected.sum() > 100
    assert trial[0] == 1


def test_lava_graph_without_trial_input_equals_encode_fixed_pt():
    raw = _trials(integer=True)
    cal = np.array([[250.0, 700.0], [280.0, 720.0], [300.0, 760.0], [340.0, 800.0]])
    k = 2
    expected = encode(raw[k:k + 1], FS, calibration=cal, seed=3, gamma_static=40.0, trial_offset=k)[0]
    grid, _ = resample(raw[k:k + 1], FS)
    steps = grid.shape[2]
    first = steps // 2
    # the reference for a gamma_static change after `first` steps: the stream, changed alike
    stream = SpindleStream(cal, gamma_static=40.0, seed=3)
    stream.reset(grid[0, :, 0], k)
    changed = []
    for t in range(steps):
        if t == first:
            stream.gamma_static[:] = [40.0, 90.0, 40.0, 140.0]
        changed.append(stream.step(grid[0, :, t]))
    changed = np.stack(changed, axis=1)

    source = Source(data=grid[0].astype(np.int32))
    encoder = SpindleEncoder(calibration=cal, seed=3, gamma_static=40.0, trial=k)
    sink = Sink(shape=(8,), buffer=steps)
    source.s_out.connect(encoder.a_in)
    encoder.s_out.connect(sink.a_in)
    cfg = SimConfig(select_tag="fixed_pt")
    try:
        sink.run(condition=RunSteps(num_steps=first), run_cfg=cfg)
        before = sink.data.get()[:, :first].astype(bool)
        encoder.gamma_static.set(np.array([40.0, 90.0, 40.0, 140.0]))
        sink.run(condition=RunSteps(num_steps=steps - first), run_cfg=cfg)
        data = sink.data.get().astype(bool)
        trial = encoder.trial.get()
    finally:
        sink.stop()
    # without trial_in: one trial, index `trial`, from the first step = encode(trial_offset=k)
    np.testing.assert_array_equal(before, expected[:, :first])
    # and a gamma Var set between runs takes effect at the next step
    np.testing.assert_array_equal(data, changed)
    assert not np.array_equal(data[:, first:], expected[:, first:])
    assert trial[0] == k


def test_process_validates_its_arguments():
    with pytest.raises(ValueError, match="channel 1"):
        SpindleEncoder(calibration=[[0.0, 1.0], [2.0, 1.0]])
    with pytest.raises(ValueError, match="gamma_dynamic"):
        SpindleEncoder(calibration=[[0.0, 1.0]], gamma_dynamic=[1.0, 2.0])
    enc = SpindleEncoder(calibration=[[0.0, 1.0]] * 3)
    assert enc.a_in.shape == (3,) and enc.s_out.shape == (6,) and enc.trial_in.shape == (1,)
