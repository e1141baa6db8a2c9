"""Early decisions: the margin calibrated on training trials never does worse than waiting."""

import numpy as np
import torch

from lava_proprio.models import CubaSNN
from lava_proprio.models.decision import calibrate_margin, early_decisions
from lava_proprio.training.synthetic import rate_spikes


def _accuracy(out, y, margin, lengths=None):
    return float((early_decisions(out, margin, lengths)["answer"] == y).mean())


def test_a_margin_that_misleads_is_not_chosen():
    # every trial: the wrong class 1 leads by 3 spikes early on, then the right class 0 overtakes
    out = np.zeros((4, 2, 100), bool)
    out[:, 1, [2, 4, 6]] = True
    out[:, 0, 20::5] = True
    y = np.zeros(4, np.int64)
    res = calibrate_margin(out, y)
    assert _accuracy(out, y, 3) == 0.0 and _accuracy(out, y, None) == 1.0
    assert res["margin"] == 4 and res["early_accuracy"] == 1.0 == res["final_accuracy"]
    assert res["early_fraction"] == 1.0 and res["mean_early_step"] == 51.0  # 4 ahead after step 51
    # cut to 30 steps (lengths), class 1 leads to the end: deciding early loses nothing
    short = calibrate_margin(out, y, lengths=[30] * 4)
    assert short["final_accuracy"] == 0.0 and short["margin"] == 1
    # right at the end, but never far enough ahead before it: no early decisions
    late = np.zeros((2, 2, 50), bool)
    late[:, 1, 2] = late[:, 0, [10, 30]] = True
    res = calibrate_margin(late, np.zeros(2, np.int64))
    assert res["margin"] is None and res["early_fraction"] == 0.0 and res["early_accuracy"] == 1.0


def test_calibrated_margin_is_right_at_least_as_often_as_the_final_decision():
    x, y = rate_spikes(16, 3, 6, 300, seed=0)
    torch.manual_seed(0)
    model = CubaSNN(6, 3, hidden=(32, 32))
    model.fit(x, y, epochs=6, lr=0.01, batch_size=8, progress=False, seed=0)
    out = np.concatenate([o.numpy() for _, o in model.outputs(x)]) > 0
    res = calibrate_margin(out, y)
    final = float((model.predict(x) == y).mean())
    assert res["final_accuracy"] == final > 0.5
    m = res["margin"]
    assert m is not None and res["early_fraction"] > 0.5  # a usable early rule on this easy task
    assert res["early_accuracy"] == _accuracy(out, y, m) >= final
    for larger in range(m, m + 30):  # every larger margin is as safe
        assert _accuracy(out, y, larger) >= final, larger
    if m > 1:  # and the one below is not
        assert min(_accuracy(out, y, k) for k in range(1, m)) < final
