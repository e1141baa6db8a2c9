"""One decision rule: the torch models' predictions over time and the Lava Decision process agree.

No class (-1) until the first output spike, the lowest class index on ties,
then the class with the most output spikes; early decisions at a margin.
"""

import numpy as np
import torch

from lava_proprio.models import HybridSNN
from lava_proprio.models.decision import NO_CLASS, decisions_at, early_decisions, leading

STEPS, EVERY = 120, 10


def test_leading_rule_on_arrays():
    k, m = leading(np.array([[0, 0, 0], [3, 5, 5], [9, 2, 4], [0, 1, 0]]))
    assert k.tolist() == [NO_CLASS, 1, 0, 1]
    assert m.tolist() == [0, 0, 5, 1]


def _model_and_outputs():
    torch.manual_seed(0)
    model = HybridSNN(8, 3, hidden=(24, 16), weight_scale=3.0)
    rng = np.random.default_rng(0)
    x = rng.random((4, 8, STEPS)) < 0.25
    x[1, :, :60] = False  # silent for 60 ms: no output spike, so no class, for a while
    x[2] = False          # silent throughout
    out = np.concatenate([o.cpu().numpy() for _, o in model.outputs(x)]) > 0
    # crafted outputs: ties from the first spike on, and a class that overtakes
    crafted = np.zeros((2, 3, STEPS), bool)
    crafted[0, 1, 15::20] = crafted[0, 2, 15::20] = True  # 1 and 2 tie from step 16 on: class 1
    crafted[1, 2, 3] = True
    crafted[1, 0, 40::7] = True
    return model, x, out, np.concatenate([out, crafted])


def _lava_decisions(outputs, margin):
    """Run outputs through the Lava Decision process; its decision every EVERY steps and its history."""
    from lava.magma.core.run_conditions import RunSteps
    from lava.proc.io.source import RingBuffer as Source

    from lava_proprio.deploy.decision import Decision
    from lava_proprio.run_config import SimConfig
    from lava_proprio.sensors.graph import stop_graph

    n = len(outputs)
    spikes = np.concatenate([np.concatenate(list(outputs), axis=1), np.zeros((3, 1))], axis=1)
    trial = np.append(np.repeat(np.arange(n), STEPS), -1)  # one idle step closes the last trial
    s_src = Source(data=spikes.astype(np.int32))
    t_src = Source(data=trial[None].astype(np.int32))
    dec = Decision(3, margin=margin, trial_input=True, max_trials=16)
    s_src.s_out.connect(dec.s_in)
    t_src.s_out.connect(dec.trial_in)
    cfg = SimConfig(select_tag="fixed_pt")
    seen = np.zeros((STEPS // EVERY, n), np.int64)
    try:
        for i in range(n):
            for j in range(STEPS // EVERY):
                dec.run(condition=RunSteps(num_steps=EVERY), run_cfg=cfg)
                status = dec.status.get().astype(np.int64)
                assert status[0] == i and status[1] == (j + 1) * EVERY
                seen[j, i] = status[2]
        dec.run(condition=RunSteps(num_steps=1), run_cfg=cfg)
        hist = dec.history.get().astype(np.int64)[: int(dec.n_done.get()[0])]
    finally:
        stop_graph(dec)
    return seen, hist


def test_torch_predictions_and_the_lava_decision_agree():
    model, x, out, outputs = _model_and_outputs()
    t_ms, torch_preds = model.predictions_over_time(x, step_ms=EVERY)
    assert t_ms.tolist() == list(range(EVERY, STEPS + 1, EVERY))
    # the torch model decides by the rule on its own output spikes
    np.testing.assert_array_equal(torch_preds, decisions_at(out, t_ms))
    assert (torch_preds[:, 2] == NO_CLASS).all()           # a silent output names no class
    assert (torch_preds[:5, 1] == NO_CLASS).all()          # ... nor does one before its first spike
    assert (torch_preds[:, [0, 3]] >= 0).any()
    margin = 3
    lava, hist = _lava_decisions(outputs, margin)
    np.testing.assert_array_equal(lava[:, : len(x)], torch_preds)
    np.testing.assert_array_equal(lava, decisions_at(outputs, t_ms))
    assert lava[0, 4] == NO_CLASS and (lava[1:, 4] == 1).all()  # a tie goes to the lower class
    # trial, label, decision, early_class, early_step, ...
    np.testing.assert_array_equal(hist[: len(x), 2], model.predict(x))
    early = early_decisions(outputs, margin)
    np.testing.assert_array_equal(hist[:, 2], early["decision"])
    np.testing.assert_array_equal(hist[:, 3], early["early_class"])
    np.testing.assert_array_equal(hist[:, 4], early["early_step"])
    assert (early["early_step"] > 0).sum() >= 2
