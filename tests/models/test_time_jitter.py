"""Time jitter: the SNNs' training-time shift of each trial's input against the clock.

``shift_trials`` must move every trial by its own shift (reflected at the
ends, channels together); a model with ``time_jitter`` must shift only in
training mode, within the bound, and leave evaluation untouched.
"""

import numpy as np
import pytest
import torch

from lava_proprio.models import CubaSNN, HybridSNN, load_model
from lava_proprio.models.augment import reflect_index, shift_trials
from lava_proprio.training.synthetic import rate_spikes


def test_each_trial_moves_by_its_own_shift_with_reflected_ends():
    x = torch.arange(10.0).reshape(1, 1, 10).repeat(3, 2, 1)
    x[:, 1] += 100  # a second channel moves with the first
    out = shift_trials(x, 0, shifts=torch.tensor([2, -3, 0]))
    np.testing.assert_array_equal(out[0, 0], [2, 1, 0, 1, 2, 3, 4, 5, 6, 7])
    np.testing.assert_array_equal(out[1, 0], [3, 4, 5, 6, 7, 8, 9, 8, 7, 6])
    np.testing.assert_array_equal(out[2], x[2])
    np.testing.assert_array_equal(out[:, 1], out[:, 0] + 100)
    # a shift longer than the trial is clipped to it; the index never leaves the trial
    assert shift_trials(x, 0, shifts=torch.tensor([25, -25, 9])).shape == x.shape
    idx = reflect_index(torch.arange(-9, 19), 10)
    assert idx.min() == 0 and idx.max() == 9
    np.testing.assert_array_equal(reflect_index(torch.arange(-2, 1), 1), [0, 0, 0])


def test_random_shifts_stay_within_the_bound_and_differ_between_trials():
    steps, bound = 400, 30
    x = torch.zeros(64, 1, steps)
    x[:, 0, 200] = 1  # one spike per trial, at step 200
    out = shift_trials(x, bound, generator=torch.Generator().manual_seed(0))
    moved = out[:, 0].argmax(dim=1) - 200
    assert (out.sum(dim=(1, 2)) == 1).all()  # the spike moved, none came in from outside
    assert moved.abs().max() <= bound and len(set(moved.tolist())) > 10
    assert moved.min() < -bound // 2 and moved.max() > bound // 2


def _spikes():
    spikes, _ = rate_spikes(2, n_classes=2, n_channels=8, steps=300)  # 4 trials
    return spikes


@pytest.mark.parametrize("cls", [HybridSNN, CubaSNN])
def test_only_training_mode_shifts(cls, tmp_path):
    x = torch.as_tensor(_spikes(), dtype=torch.float32)
    torch.manual_seed(3)
    plain = cls(8, 3, hidden=(16, 16), time_cells=6, time_cell_span=300)
    torch.manual_seed(3)
    jittered = cls(8, 3, hidden=(16, 16), time_cells=6, time_cell_span=300, time_jitter=40)
    with torch.no_grad():
        plain.eval(), jittered.eval()
        assert torch.equal(plain(x), jittered(x))  # evaluation never shifts
        plain.train(), jittered.train()
        torch.manual_seed(11)
        got = jittered(x)
        torch.manual_seed(11)
        shifts = torch.randint(-40, 41, (len(x),))
        # the same draw, applied by hand to the input alone (the clock stays put)
        assert torch.equal(got, plain(shift_trials(x, 40, shifts=shifts)))
        assert not torch.equal(got, plain(x))
    assert jittered.config()["time_jitter"] == 40
    path = jittered.save(tmp_path / "m.pt")
    assert load_model(path).max_jitter == 40


@pytest.mark.parametrize("bad", [-1, 2.5, "lots", True])
def test_bad_jitters_are_refused(bad):
    with pytest.raises(ValueError, match="time_jitter"):
        CubaSNN(4, 2, hidden=(8, 8), time_jitter=bad)
