"""The stretch-sensor reading model and the exploration timeline (no physics)."""

from __future__ import annotations

import numpy as np

from lava_proprio.sim import Protocol, StretchSensorModel, Timeline


def test_readings_are_quantised_and_spread_like_the_model_says():
    model = StretchSensorModel()
    rest = np.full(4, 0.10)
    lengths = np.full((4, 700), 0.11)  # 10 mm of stretch on every channel
    trials = np.stack([model.apply(lengths, rest, 350.0, np.random.default_rng(k)) for k in range(400)])
    q = trials / model.quantum_mm
    np.testing.assert_allclose(q, np.round(q), atol=1e-3)
    first = trials[:, :, 0]  # before drift accumulates: gain * 10 mm + prestretch + offset
    expected = 10.0 + np.asarray(model.prestretch_mm)
    np.testing.assert_allclose(first.mean(0), expected, atol=0.2)
    spread = np.sqrt(model.offset_spread_mm ** 2 + (10.0 * model.gain_spread) ** 2 + model.noise_mm ** 2)
    np.testing.assert_allclose(first.std(0), spread, rtol=0.15)
    # within a trial, sample-to-sample changes are noise-sized, far below the offset spread
    assert np.diff(trials, axis=2).std() < 5 * model.noise_mm


def test_timeline_ends_the_recording_100_ms_after_the_weighing():
    p = Protocol()
    b = p.boundaries()
    assert b["light_grasp"][0] == 0.0
    assert abs(b["tail"][1] - b["weigh"][1] - 0.1) < 1e-9
    assert abs(b["tail"][1] - p.record_s) < 1e-9 and p.n_samples == 2100
    tl = Timeline(p)
    # light grasp, release, strong grasp; lift and back; palm up and back
    t = np.array([b["light_hold"][0], b["release"][1], b["strong_hold"][0], b["weigh"][0], b["open"][1]])
    np.testing.assert_allclose(tl.motor(t), [p.light_level, 0.0, p.strong_level, p.strong_level, 0.0], atol=1e-9)
    np.testing.assert_allclose(tl.height(t)[[0, 3, 4]], [0.0, p.lift_height, 0.0], atol=1e-9)
    np.testing.assert_allclose(tl.roll(t)[[2, 3, 4]], [0.0, p.roll, 0.0], atol=1e-9)
    # the weighing goes up and down twice
    tw = np.linspace(*b["weigh"], 2001)
    z = tl.height(tw) - p.lift_height
    peaks = np.flatnonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:])) + 1
    assert len(peaks) == p.weigh_cycles and np.allclose(z[peaks], p.weigh_amplitude)


def test_jitter_changes_phases_a_little_and_deterministically():
    p = Protocol()
    a = p.jittered(np.random.default_rng(1)).boundaries()
    b = p.jittered(np.random.default_rng(1)).boundaries()
    c = p.jittered(np.random.default_rng(2)).boundaries()
    assert a == b and a != c
    assert abs(a["weigh"][1] - p.boundaries()["weigh"][1]) < 0.4
