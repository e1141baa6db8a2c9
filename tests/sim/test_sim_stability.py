"""Regression: the trial whose put-down once made MuJoCo diverge, and loud failures of unstable trials.

In the full seed-0 dataset the tomato soup can of trial 21 shifts in the grasp; the
old put-down drove the kinematic wrist down to the pick-up height anyway, squeezed
the can between hand and stand, and the opening fingers flung it (6 m/s); rolling on the floor it gained energy until a
step diverged ("Nan, Inf or huge value in QACC at DOF 3", the can's free joint) and
MuJoCo silently reset the state. The guarded put-down stops at the can's contact with
its support; the floor is a drop mat with rolling friction.
"""

from __future__ import annotations

import numpy as np
import pytest

import lava_proprio.sim.trial as trial_module
from lava_proprio.sim import (MAX_OBJECT_SPEED, SimulationUnstable, TrialRunner, build_scene, load_object_table,
                              simulate_dataset, simulation_rng)

NAME, TRIAL = "tomato_soup_can", 21


@pytest.fixture(scope="module")
def runner():
    return TrialRunner(build_scene(load_object_table()[NAME]))


def test_guarded_put_down_keeps_the_shifted_can_stable(runner):
    res = runner.run(simulation_rng(0, NAME, TRIAL), full=True)
    assert res.instabilities == [] and res.warnings == 0 and res.finite
    assert res.max_object_speed < MAX_OBJECT_SPEED
    # the wrist stopped where the can met the stand, above the pick-up height, and held there
    put_s, put_e = res.boundaries["put_down"]
    assert put_s <= res.put_down_contact_t < put_e
    after = res.t >= res.put_down_contact_t
    assert res.wrist_pos[after, 2].min() > res.wrist_pos[0, 2] + 0.01
    assert np.ptp(res.wrist_pos[after, 2]) < 1e-9
    # the whole exploration ran, and the released can came to rest (on the stand or the floor)
    assert res.t[-1] >= res.boundaries["open"][1]
    tail = res.t >= res.t[-1] - 0.1
    speed = np.linalg.norm(np.diff(res.object_pos[tail], axis=0), axis=1) / np.diff(res.t[tail])
    assert speed.max() < 0.5


def test_old_put_down_of_that_trial_is_caught_as_unstable(runner):
    # without the guard the same trial jams the can and flings it when the hand opens;
    # the numbers stay finite and MuJoCo stays silent (on the drop mat the can no longer
    # rolls on until a step diverges): only the speed check tells
    res = runner.run(simulation_rng(0, NAME, TRIAL), full=True, guarded_put_down=False)
    assert res.finite and res.warnings == 0
    assert res.max_object_speed > MAX_OBJECT_SPEED
    assert res.boundaries["open"][0] < res.max_object_speed_t <= res.t[-1]
    assert any("object speed" in why for why in res.instabilities)
    # readings come from the recording window only: the same with either put-down
    good = runner.run(simulation_rng(0, NAME, TRIAL), full=True)
    np.testing.assert_array_equal(res.readings, good.readings)


def test_unstable_trials_fail_the_dataset_loudly(tmp_path, monkeypatch):
    # a speed limit below the lift's speed makes every trial 'unstable': the run names
    # each object and trial and writes nothing
    monkeypatch.setattr(trial_module, "MAX_OBJECT_SPEED", 0.01)
    out = tmp_path / "unstable.h5"
    with pytest.raises(SimulationUnstable, match=r"orange trial 0: object speed .* m/s") as err:
        simulate_dataset(out, trials_per_object=2, seed=0, workers=1, objects=["orange"], progress=False)
    assert [(n, k) for n, k, _ in err.value.trials] == [("orange", 0), ("orange", 1)]
    assert "orange trial 1" in str(err.value) and not out.exists()
