"""The SNNs on encoded grasp-like signals: small rate changes on Poisson afferents.

The simulator's classes differ by 10-20 % of 50-150 Hz afferent rates; with
lava-dl's plain init such inputs left the SNNs at chance. These tests use the
real spindle encoder on synthetic grasps (``grasp_spikes``) and check the
data-dependent balanced start that fixed it (docs/training.md).
"""

import numpy as np
import pytest
import torch

from lava_proprio.models import CubaSNN, HybridSNN, load_model
from lava_proprio.training.synthetic import grasp_spikes


@pytest.fixture(scope="module")
def grasps():
    x, y = grasp_spikes(20, 3, 4, 600, seed=0)
    xt, yt = grasp_spikes(20, 3, 4, 600, seed=1)
    return x, y, xt, yt


def test_grasp_classes_differ_only_by_modest_rate_changes(grasps):
    x, y, _, _ = grasps
    rate_hz = x.mean(axis=-1) * 1000.0  # (trials, channels)
    lo, hi = rate_hz[y == 0].mean(axis=0), rate_hz[y == 2].mean(axis=0)
    assert (lo > 20).all()  # a resting baseline on every afferent ...
    assert ((hi - lo) / lo).mean() < 0.6  # ... that the classes only modulate


@pytest.mark.parametrize("cls", [CubaSNN, HybridSNN])
def test_balanced_start_zeroes_the_mean_drive(cls, grasps):
    x = grasps[0]
    torch.manual_seed(0)
    model = cls(8, 3, hidden=(16, 16))
    (layer, gain), = model.balance_gains.items()
    assert gain > 1
    with torch.no_grad():
        h = torch.as_tensor(x[:64], dtype=torch.float32)
        for block in model.blocks[:layer]:
            h = block(h)
        rate = h.mean(dim=(0, 2))
        before = [p.detach().clone().view(p.shape[0], -1) for p in model.blocks[layer].synapse.parameters()]
    model.balance_weights(x)
    after = [p.detach().view(p.shape[0], -1) for p in model.blocks[layer].synapse.parameters()]
    for w0, w in zip(before, after):
        # every neuron's drive at the mean input rates is zero ...
        assert torch.allclose(w @ rate, torch.zeros(w.shape[0]), atol=1e-4 * float(w.abs().sum(1).max()))
        # ... and what is left of each row is the old row's rate-free part, scaled
        free = w0 - (w0 @ rate)[:, None] * rate[None, :] / (rate @ rate)
        assert torch.allclose(w, gain * free, atol=1e-5)
    # the other layers keep lava-dl's init
    fresh = cls(8, 3, hidden=(16, 16), balance={})
    assert fresh.balance_gains == {}


def test_balance_is_part_of_the_saved_config(tmp_path):
    model = HybridSNN(8, 3, hidden=(8, 8), balance={0: 2.0, 1: 3.0})
    assert model.config()["balance"] == {"0": 2.0, "1": 3.0}
    model.save(tmp_path / "m.pt")
    assert load_model(tmp_path / "m.pt").balance_gains == {0: 2.0, 1: 3.0}
    with pytest.raises(ValueError, match="balance"):
        CubaSNN(8, 3, hidden=(8, 8), balance={3: 1.0})
    with pytest.raises(ValueError, match="balance"):
        CubaSNN(8, 3, hidden=(8, 8), balance={0: 0.0})


@pytest.mark.parametrize("cls", [HybridSNN, CubaSNN])
def test_snns_learn_encoded_grasps(cls, grasps):
    x, y, xt, yt = grasps
    torch.manual_seed(0)
    model = cls(8, 3, hidden=(32, 32))
    model.fit(x, y, epochs=30, lr=0.01, batch_size=8, progress=False, seed=0)
    acc = model.score(xt, yt)
    # 60 test trials, chance 1/3: P(>= 48 % by luck) < 1 %; seeds 0-1 and lr 0.01-0.03
    # gave 0.60-0.68 (hybrid) and 0.55-0.57 (CUBA) on the 2-core CPU
    assert acc >= 0.48, f"{cls.__name__} test accuracy {acc:.2f} (chance 0.33)"


def _drift(model, layer):
    """Largest |w . r| / |w| over the layer's rows, r its stored start rates."""
    rate = getattr(model, f"balance_rate_{layer}")
    with torch.no_grad():
        w = model.blocks[layer].synapse.weight.view(model.blocks[layer].synapse.weight.shape[0], -1)
        return float(((w @ rate).abs() / (w.norm(dim=1) * rate.norm())).max())


@pytest.mark.parametrize("cls", [CubaSNN, HybridSNN])
def test_held_balance_survives_training_and_unheld_drifts(cls, grasps):
    x, y, _, _ = grasps
    drift = {}
    for hold in (True, False):
        torch.manual_seed(0)
        model = cls(8, 3, hidden=(16, 16), hold_balance=hold)
        (layer,) = model.balance_gains
        model.fit(x, y, epochs=3, lr=0.01, batch_size=8, progress=False, seed=0)
        drift[hold] = _drift(model, layer)
        # the stored rates are the start's input mean rates of that layer
        rate = getattr(model, f"balance_rate_{layer}")
        assert float(rate.min()) >= 0 and float(rate.sum()) > 0
    # held: every row stays orthogonal to the start rates (float rounding only);
    # not held: Adam's steps move the rows off that subspace
    assert drift[True] < 1e-5
    assert drift[False] > 100 * max(drift[True], 1e-7)


def test_training_loop_calls_the_step_hook_once_per_batch(grasps):
    x, y, _, _ = grasps
    model = CubaSNN(8, 3, hidden=(8, 8), hold_balance=True)
    calls = []
    hook = model.after_optimizer_step
    model.after_optimizer_step = lambda: (calls.append(1), hook())
    model.fit(x[:20], y[:20], epochs=2, lr=0.01, batch_size=8, progress=False)
    assert len(calls) == 2 * 3  # 20 trials in batches of 8: 3 steps per epoch


def test_input_gain_scales_the_first_layer_and_round_trips(tmp_path, grasps):
    torch.manual_seed(0)
    plain = HybridSNN(8, 3, hidden=(8, 8), input_gain=1.0)
    torch.manual_seed(0)
    model = HybridSNN(8, 3, hidden=(8, 8))
    assert model.first_layer_gain == 3.0 and CubaSNN(8, 3, hidden=(8, 8)).first_layer_gain == 1.0
    for p1, p3 in zip(plain.blocks[0].synapse.parameters(), model.blocks[0].synapse.parameters()):
        assert torch.allclose(p3, 3.0 * p1)
    for b1, b3 in zip(plain.blocks[1:], model.blocks[1:]):  # the other layers keep lava-dl's init
        assert torch.equal(b1.synapse.weight, b3.synapse.weight)
    model.balance_weights(grasps[0])
    model.save(tmp_path / "m.pt")
    back = load_model(tmp_path / "m.pt")
    assert (back.first_layer_gain, back.holds_balance) == (3.0, True)
    assert CubaSNN(8, 3, hidden=(8, 8)).holds_balance is False  # CUBA learns better unheld
    assert torch.equal(back.balance_rate_1, model.balance_rate_1) and float(back.balance_rate_1.sum()) > 0
    assert HybridSNN(8, 3, hidden=(8, 8), hold_balance=False).config()["hold_balance"] is False
    assert CubaSNN(8, 3, hidden=(8, 8), hold_balance=True).config()["hold_balance"] is True
    with pytest.raises(ValueError, match="input_gain"):
        HybridSNN(8, 3, hidden=(8, 8), input_gain=0.0)


def test_a_model_saved_without_balance_rates_still_loads(tmp_path):
    model = HybridSNN(8, 3, hidden=(8, 8))
    model.save(tmp_path / "m.pt")
    payload = torch.load(tmp_path / "m.pt", weights_only=True)
    del payload["state_dict"]["balance_rate_1"]  # as saved before the rates were buffers
    torch.save(payload, tmp_path / "old.pt")
    old = load_model(tmp_path / "old.pt")
    assert torch.equal(old.blocks[2].synapse.weight, model.blocks[2].synapse.weight)
    assert float(old.balance_rate_1.abs().sum()) == 0  # nothing to hold: the hook leaves weights alone
    w = old.blocks[1].synapse.weight.detach().clone()
    old.after_optimizer_step()
    assert torch.equal(old.blocks[1].synapse.weight, w)


def test_a_resumed_run_holds_the_checkpoints_balance(tmp_path, grasps):
    x, y, _, _ = grasps
    torch.manual_seed(0)
    first = HybridSNN(8, 3, hidden=(16, 16))
    first.fit(x, y, epochs=1, lr=0.01, batch_size=8, progress=False, checkpoint_dir=tmp_path)
    torch.manual_seed(1)  # other random weights: its own start would differ
    resumed = HybridSNN(8, 3, hidden=(16, 16))
    resumed.fit(x, y, epochs=2, lr=0.01, batch_size=8, progress=False, checkpoint_dir=tmp_path)
    assert torch.equal(resumed.balance_rate_1, first.balance_rate_1)
    assert _drift(resumed, 1) < 1e-5
