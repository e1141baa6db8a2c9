"""The decision horizon: a decision that counts the output spikes of a trial's first H steps only.

The batch rule (``decisions_at``, ``early_decisions``, ``calibrate_margin``),
the Lava Decision's numpy state and the torch models must count the same
steps; ``calibrate_horizon`` must pick the horizon the training trials favour
and keep the whole trial on ties.
"""

import numpy as np
import pytest
import torch

from lava_proprio.deploy.decision import DecisionState, decide_batch
from lava_proprio.models import CubaSNN, HybridSNN, load_model
from lava_proprio.models.decision import (calibrate_horizon, calibrate_margin, check_horizon, decisions_at,
                                          early_decisions)
from lava_proprio.training.synthetic import rate_spikes


def _late_flip(n=6, steps=1000):
    """Class 0 leads from the start; from step 700 class 1 fires densely and overtakes by the end."""
    out = np.zeros((n, 2, steps), bool)
    out[:, 0, 0:600:10] = True     # 60 spikes before step 600
    out[:, 1, 700::4] = True       # 75 spikes after step 700
    return out


def test_a_horizon_counts_only_the_first_steps():
    out = _late_flip()
    whole = decisions_at(out, [1000])[0]
    assert (whole == 1).all()
    assert (decisions_at(out, [1000], horizon=500)[0] == 0).all()
    # a step past the horizon gets the decision at the horizon; before it, the plain one
    t = [100, 500, 900, 1000]
    np.testing.assert_array_equal(decisions_at(out, t, horizon=500), decisions_at(out, [100, 500, 500, 500]))
    # the same through torch tensors, and a horizon past the trial changes nothing
    np.testing.assert_array_equal(decisions_at(torch.as_tensor(out, dtype=torch.float32), t, horizon=500),
                                  decisions_at(out, t, horizon=500))
    np.testing.assert_array_equal(decisions_at(out, t, horizon=5000), decisions_at(out, t))
    # a shorter trial decides on its own valid steps when those end before the horizon
    lengths = [650, 300, 1000, 1000, 1000, 1000]
    got = decisions_at(out, [1000], lengths=lengths, horizon=800)[0]
    np.testing.assert_array_equal(got, decisions_at(out[..., :800], [1000], lengths=lengths)[0])


@pytest.mark.parametrize("bad", [0, -3, 2.5, "soon", True])
def test_bad_horizons_are_refused(bad):
    with pytest.raises(ValueError, match="horizon"):
        check_horizon(bad)
    with pytest.raises(ValueError, match="decision_horizon"):
        CubaSNN(4, 2, hidden=(8, 8), decision_horizon=bad)


def test_no_early_flag_after_the_horizon():
    out = np.zeros((3, 2, 1000), bool)
    out[:, 0, 0:50:10] = True   # 5 spikes early on
    out[:, 1, 700::4] = True    # class 1 gets 10 spikes ahead only after step 700
    early = early_decisions(out, 10, horizon=600)
    assert (early["early_step"] == -1).all() and (early["decision"] == 0).all()
    plain = early_decisions(out, 10)
    assert (plain["early_step"] > 700).all() and (plain["early_class"] == 1).all()
    out = _late_flip()
    # the margin calibration sees the same truncated trials
    assert calibrate_margin(out, np.zeros(6, np.int64), horizon=600) == calibrate_margin(
        out[..., :600], np.zeros(6, np.int64))


def test_the_decision_state_stops_counting_at_the_horizon():
    rng = np.random.default_rng(0)
    out = rng.random((5, 3, 400)) < 0.05
    for horizon in (1, 137, 400, 1000):
        res = decide_batch(out, margin=4, horizon=horizon)
        np.testing.assert_array_equal(res["counts"], out[..., :horizon].sum(axis=-1))
        np.testing.assert_array_equal(res["decision"], decisions_at(out, [400], horizon=horizon)[0])
        want = early_decisions(out, 4, horizon=horizon)
        np.testing.assert_array_equal(res["early_step"], want["early_step"])
        np.testing.assert_array_equal(res["early_class"], want["early_class"])
    # a live stream cut into windows: the horizon counts from each window's start
    st = DecisionState(2, margin=None, window=10, horizon=3)
    for _ in range(2):
        for _ in range(10):
            st.update([1, 0])
    st.flush()
    hist, counts = st.finished()
    np.testing.assert_array_equal(counts, [[3, 0], [3, 0]])
    np.testing.assert_array_equal(hist[:, 5], [10, 10])  # every step still counts as a step of the trial
    with pytest.raises(ValueError, match="horizon"):
        DecisionState(2, horizon=0)


def test_calibrate_horizon_picks_what_the_trials_favour_and_keeps_the_whole_trial_on_ties():
    out = _late_flip(steps=1000)
    y = np.zeros(6, np.int64)
    res = calibrate_horizon(out, y, resolution=250)
    # 250, 500 and 750 are all right (class 1 has 13 spikes by 750, class 0 has 60); 1000 is wrong
    assert res == {"horizon": 750, "accuracy": 1.0, "whole_trial_accuracy": 0.0, "resolution": 250, "trials": 6}
    # labelled the other way, only the whole trial is right
    assert calibrate_horizon(out, np.ones(6, np.int64))["horizon"] is None
    # everything right everywhere: the whole trial (the longest of the best)
    steady = np.zeros((4, 2, 900), bool)
    steady[:, 0, ::7] = True
    res = calibrate_horizon(steady, np.zeros(4, np.int64), resolution=200)
    assert res["horizon"] is None and res["accuracy"] == res["whole_trial_accuracy"] == 1.0
    # one trial of two cut to 600 steps: both right at 250 and 500, trial 0 wrong from 750 on
    res = calibrate_horizon(out[:2], y[:2], lengths=[1000, 600], resolution=250)
    assert res["horizon"] == 750 and res["whole_trial_accuracy"] == 0.5
    with pytest.raises(ValueError, match="resolution"):
        calibrate_horizon(out, y, resolution=0)
    with pytest.raises(ValueError, match="labels"):
        calibrate_horizon(out, y[:3])


@pytest.mark.parametrize("cls", [CubaSNN, HybridSNN])
def test_a_calibrated_horizon_is_chosen_on_the_training_trials_and_saved(cls, tmp_path):
    x, y = rate_spikes(12, 3, 6, 500, seed=1)
    torch.manual_seed(0)
    model = cls(6, 3, hidden=(24, 24), decision_horizon="calibrate")
    model.fit(x, y, epochs=3, lr=0.01, batch_size=4, progress=False, seed=0)
    out = np.concatenate([o.numpy() for _, o in model.outputs(x)]) > 0
    want = calibrate_horizon(out, y)
    assert model.horizon == want["horizon"]
    assert model.fit_record() == {"decision_horizon": want["horizon"], "horizon_calibration": want}
    # predictions (and the accuracy over time) read the outputs up to the horizon
    np.testing.assert_array_equal(model.predict(x), decisions_at(out, [500], horizon=model.horizon)[0])
    assert model.score(x, y) == pytest.approx(want["accuracy"])
    # a fixed horizon on the same weights: the buffer, saved and reloaded with them
    model.decision_horizon_.fill_(120)
    model.save(tmp_path / "m.pt")
    back = load_model(tmp_path / "m.pt")
    assert back.horizon == 120 and back.decision_horizon == "calibrate"
    np.testing.assert_array_equal(back.predict(x), decisions_at(out, [500], horizon=120)[0])
    t_ms, preds = back.predictions_over_time(x, step_ms=100)
    np.testing.assert_array_equal(preds, decisions_at(out, t_ms, horizon=120))
    # a model built with a fixed horizon has it from the start; the default has none
    assert cls(6, 3, hidden=(8, 8), decision_horizon=300).horizon == 300
    assert cls(6, 3, hidden=(8, 8)).horizon is None
