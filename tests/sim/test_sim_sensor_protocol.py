"""The stretch-sensor reading model and the exploration timeline (no physics)."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_a_wider_timing_spread_moves_the_phases_within_its_clip():
    p = Protocol()
    nominal = p.durations
    scales = []
    for seed in range(20):
        d = p.jittered(np.random.default_rng(seed), spread=0.5, delay_s=0.5, max_scale=0.3).durations
        assert 0.0 <= d["delay"] <= 0.5
        scales += [d[k] / nominal[k] for k in nominal]
    scales = np.array(scales)
    # clipped to 1 +- 0.3 (a spread this wide reaches both ends), not to the default 1 +- 0.1
    assert scales.min() == pytest.approx(0.7) and scales.max() == pytest.approx(1.3)
    # the default clip is the one every dataset before max_scale was simulated with
    d = p.jittered(np.random.default_rng(0), spread=0.5).durations
    assert all(0.9 - 1e-12 <= d[k] / nominal[k] <= 1.1 + 1e-12 for k in nominal)


@pytest.mark.parametrize("values, match", [
    ({"timng": 0.1}, r"unknown variation field\(s\) 'timng' \(did you mean 'timing'\?\); the fields are placement_m, .*timing_max"),
    ({"timing": -0.1}, r"variation timing must be a finite number >= 0, got -0.1"),
    ({"delay_s": "0.5"}, r"variation delay_s must be a finite number >= 0, got '0.5'"),
    ({"mass": True}, r"variation mass must be a finite number >= 0, got True"),
    ({"timing": float("nan")}, r"variation timing must be a finite number >= 0, got nan"),
    ({"timing_max": 1.0}, r"variation timing_max must be below 1 .*got 1.0"),
])
def test_a_bad_variation_is_refused_by_name(values, match):
    from lava_proprio.sim import make_variation

    with pytest.raises(ValueError, match=match):
        make_variation(values)


def test_make_variation_replaces_only_the_fields_given():
    from dataclasses import asdict

    from lava_proprio.sim import Variation, make_variation

    v = make_variation({"timing": 0.1, "delay_s": 0.5})
    assert v.timing == 0.1 and v.delay_s == 0.5
    assert {k: x for k, x in asdict(v).items() if k not in ("timing", "delay_s")} == \
        {k: x for k, x in asdict(Variation()).items() if k not in ("timing", "delay_s")}
    assert make_variation(None) == Variation() and make_variation(v) == v
