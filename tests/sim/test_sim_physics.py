"""Physical sense of the MuJoCo soft-hand simulation (lava_proprio.sim).

Trials are simulated once per module (module-scoped fixtures) and shared by the tests.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lava_proprio.sim import TrialRunner, build_scene, load_object_table, simulation_rng

TABLE = load_object_table()


def _idx(res, phase, frac=1.0):
    s, e = res.boundaries[phase]
    return min(int(np.searchsorted(res.t, s + frac * (e - s))), len(res.t) - 1)


def _run(obj, name, seed=0, trial=0):
    scene = build_scene(obj)
    runner = TrialRunner(scene)
    res = runner.run(simulation_rng(seed, name, trial), full=True)
    return scene, runner, res


def _stretch_mm(runner, res):
    return 1000.0 * (res.stretch - runner.rest[:, None])


@pytest.fixture(scope="module")
def trials():
    out = {name: _run(obj, name) for name, obj in TABLE.items()}
    out["none"] = _run(None, "none")
    return out


def test_every_scene_steps_without_warnings_over_the_whole_exploration(trials):
    for name, (scene, runner, res) in trials.items():
        assert res.finite, name
        assert res.warnings == 0, (name, [w.number for w in runner.data.warning])
        # the whole exploration ran, put-down and opening included
        assert res.t[-1] >= res.boundaries["open"][1] - 2 * scene.model.opt.timestep, name
        assert res.readings.shape == (4, 2100) and np.isfinite(res.readings).all(), name


@pytest.mark.parametrize("name", list(TABLE))
def test_object_stays_in_the_hand_through_lift_rotation_and_weighing(trials, name):
    scene, runner, res = trials[name]
    k_hold, k0, k1 = _idx(res, "strong_hold"), _idx(res, "lift", 0.0), _idx(res, "tail")
    dist = np.linalg.norm(res.object_pos - res.wrist_pos, axis=1)
    # the object keeps its distance from the wrist within a few cm (it may shift in the
    # hand when the palm turns up; a dropped object ends tens of cm away) ...
    assert np.abs(dist[k0:k1] - dist[k_hold]).max() < 0.06
    # ... so its height follows the wrist's through lift and weighing
    dz_obj = res.object_pos[k1, 2] - res.object_pos[k_hold, 2]
    dz_wrist = res.wrist_pos[k1, 2] - res.wrist_pos[k_hold, 2]
    assert dz_obj > 0.05 and abs((res.object_pos[k0:k1, 2] - res.wrist_pos[k0:k1, 2]).ptp()) < 0.2
    assert abs(dz_obj - dz_wrist) < 0.2


def test_empty_hand_closes_fully(trials):
    scene, runner, res = trials["none"]
    closure = res.joints[:, _idx(res, "strong_hold")] / scene.joint_ranges
    assert closure.mean() > 0.9 and closure.min() > 0.8


def test_larger_objects_leave_the_fingers_more_open_at_the_strong_grasp(trials):
    def flexion(name):
        scene, runner, res = trials[name]
        return res.joints[3:, _idx(res, "strong_hold")].sum()  # the four fingers, rad
    # same shape, different size: baseball 75 mm vs tennis ball 65 mm; chips can 75 mm vs
    # soup can 66 mm; chips can vs banana 36 mm (all lying across the palm)
    assert flexion("baseball") < flexion("tennis_ball")
    assert flexion("chips_can") < flexion("tomato_soup_can")
    assert flexion("chips_can") < flexion("banana")
    # every object stops the fingers short of the empty hand's closure
    for name in TABLE:
        assert flexion(name) < flexion("none") - 0.3, name


def test_sensors_follow_finger_flexion(trials):
    scene, runner, res = trials["none"]
    st = _stretch_mm(runner, res)
    k_open, k_closed = 0, _idx(res, "strong_hold")
    # a dorsal stretch sensor lengthens as its finger flexes: several millimetres
    assert (st[:, k_closed] - st[:, k_open] > 5.0).all()


def _weighing_sensitivity(obj, seeds=3):
    """Sensor response to the weighing motion: mm of stretch per m/s^2 of wrist acceleration.

    The up-and-down movement loads the fingers with the object's inertia; a least-squares
    fit of each channel to the wrist's vertical acceleration (plus offset and trend) over
    the weighing gives that channel's sensitivity, averaged over channels and trials.
    """
    out = []
    scene = build_scene(obj)
    runner = TrialRunner(scene)
    for seed in range(seeds):
        res = runner.run(simulation_rng(seed, obj.name, 0))
        st = _stretch_mm(runner, res)
        w0, w1 = _idx(res, "weigh", 0.1), _idx(res, "weigh")
        dt = res.t[1] - res.t[0]
        acc = np.gradient(np.gradient(res.wrist_pos[:, 2], dt), dt)
        x = np.stack([acc[w0:w1], np.ones(w1 - w0), res.t[w0:w1]], axis=1)
        coef = np.linalg.lstsq(x, st[:, w0:w1].T, rcond=None)[0]
        out.append(np.abs(coef[0]).mean())
    return float(np.mean(out))


@pytest.fixture(scope="module")
def weighing():
    heavy = TABLE["baseball"]
    light = dataclasses.replace(heavy, name="light_baseball", mass=TABLE["orange"].mass)
    return {o.name: _weighing_sensitivity(o) for o in (heavy, light)}


def test_heavier_object_modulates_the_sensors_more_during_weighing(weighing):
    # The same ball at 148 g and at 47 g (the orange's mass): only the mass differs, so the
    # comparison isolates the weight cue. The cue is weak in this model (a few per cent;
    # docs/simulator.md, limits); other objects differ more by how they sit in the grasp.
    assert weighing["baseball"] > weighing["light_baseball"]


def test_soft_object_closes_more_between_light_and_strong_grasp_than_a_rigid_one(trials):
    soft = TABLE["foam_brick"]
    rigid = dataclasses.replace(soft, name="rigid_brick", contact="rigid", solref=TABLE["sugar_box"].solref,
                                solimp=TABLE["sugar_box"].solimp)
    def closure_gain(obj, name, result=None):
        scene, runner, res = result or _run(obj, name)
        st = _stretch_mm(runner, res)[1:]  # index, middle, ring
        return (st[:, _idx(res, "strong_hold")] - st[:, _idx(res, "light_hold")]).mean()
    assert closure_gain(soft, "foam_brick", trials["foam_brick"]) > closure_gain(rigid, "rigid_brick") + 1.0


def test_same_seed_same_trial_other_seed_other_trial():
    obj = TABLE["tennis_ball"]
    runner = TrialRunner(build_scene(obj))
    a = runner.run(simulation_rng(3, obj.name, 5))
    b = runner.run(simulation_rng(3, obj.name, 5))
    c = runner.run(simulation_rng(4, obj.name, 5))
    np.testing.assert_array_equal(a.readings, b.readings)
    assert not np.array_equal(a.readings, c.readings)
    assert np.abs(a.readings - c.readings).max() > 0.05  # mm: more than noise-level rounding
