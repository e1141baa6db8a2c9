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
    (layer, gain), = model.balance.items()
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
    assert fresh.balance == {}


def test_balance_is_part_of_the_saved_config(tmp_path):
    model = HybridSNN(8, 3, hidden=(8, 8), balance={0: 2.0, 1: 3.0})
    assert model.config()["balance"] == {"0": 2.0, "1": 3.0}
    model.save(tmp_path / "m.pt")
    assert load_model(tmp_path / "m.pt").balance == {0: 2.0, 1: 3.0}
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
