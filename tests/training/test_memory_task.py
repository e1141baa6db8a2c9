"""The memory task (``order_spikes``): what is equal across its classes, and who can tell them apart."""

import numpy as np
import pytest

from lava_proprio.training.synthetic import ORDER_WINDOW_MS, order_spikes


@pytest.fixture(scope="module")
def task():
    x, y = order_spikes(60, phase_ms=1000, seed=0)
    xt, yt = order_spikes(60, phase_ms=1000, seed=1)
    return x, y, xt, yt


def test_every_trial_has_the_same_counts_per_channel(task):
    x, y, _, _ = task
    counts = x.sum(axis=-1)
    assert (counts == counts[0]).all()
    assert counts[0].tolist() == [140] * 4 + [260] * 4  # (3 x 20 + 80 Hz) and (3 x 80 + 20 Hz) x 1 s
    # ... while the two classes' trials differ in time: phases 2 and 3 swapped
    phase = x.reshape(x.shape[0], x.shape[1], 4, 1000).sum(-1)
    assert (phase[y == 0][:, 0, 2] == 80).all() and (phase[y == 1][:, 0, 1] == 80).all()


def test_whole_trial_counts_and_single_windows_are_at_chance(task):
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import cross_val_score

    from lava_proprio.models import KNNSpike

    x, y, xt, yt = task
    whole = KNNSpike(x.shape[1], 2, window_ms=x.shape[-1]).fit(x, y)
    assert whole.score(xt, yt) <= 0.65
    # one 200 ms window, its position in the trial unknown: pooled over positions, chance
    n, c, t = x.shape
    w = x.reshape(n, c, t // ORDER_WINDOW_MS, ORDER_WINDOW_MS).sum(-1).transpose(0, 2, 1).reshape(-1, c)
    wy = np.repeat(y, t // ORDER_WINDOW_MS)
    acc = cross_val_score(LogisticRegression(max_iter=1000), w, wy, cv=5).mean()
    assert acc <= 0.55
    # the information is there for a classifier that knows when each window was
    timed = KNNSpike(x.shape[1], 2, window_ms=ORDER_WINDOW_MS).fit(x, y)
    assert timed.score(xt, yt) >= 0.95


def test_order_spikes_checks_its_arguments():
    with pytest.raises(ValueError, match="even number"):
        order_spikes(2, n_channels=3)
    with pytest.raises(ValueError, match="high_hz"):
        order_spikes(2, low_hz=50, high_hz=20)
