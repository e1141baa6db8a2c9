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


def _default_hybrid_accuracy(phase_ms, n_train, n_test, seed=0):
    """Test accuracy of the library's default HybridSNN trained with the ``cpu`` preset's schedule."""
    import torch

    from lava_proprio.models import HybridSNN
    from lava_proprio.training.protocol import resolve_preset

    preset = resolve_preset("cpu")  # what `lava-proprio train` and `make demo` train
    x, y = order_spikes(n_train, phase_ms=phase_ms, seed=2 * seed)
    xt, yt = order_spikes(n_test, phase_ms=phase_ms, seed=2 * seed + 1)
    torch.manual_seed(seed)
    model = HybridSNN(x.shape[1], 2, **preset["snn"])
    model.fit(x, y, epochs=preset["epochs"], lr=preset["lr"], batch_size=preset["batch_size"],
              lr_schedule=preset["lr_schedule"], progress=False, seed=seed)
    return model.score(xt, yt)


@pytest.fixture(scope="module")
def quarter_second_accuracy():
    # 250 ms phases (1 s trials): a memory of a quarter second is needed
    return _default_hybrid_accuracy(250, n_train=30, n_test=20)


def test_default_hybrid_remembers_the_order_of_quarter_second_phases(quarter_second_accuracy):
    # 40 test trials, chance 0.5: P(>= 0.9 by luck) < 1e-6. Measured on the 2-core CPU with the
    # cpu preset's time cells: 1.0 (seed 0); without time cells 0.85; the paper's neurons (10 ms
    # resonators, 33 ms voltage decays; 64-64, 15 epochs) stay at chance (0.43)
    assert quarter_second_accuracy >= 0.9


@pytest.mark.slow
def test_default_hybrid_remembers_the_order_of_one_second_phases():
    # measured on the 2-core CPU with the cpu preset's time cells: 1.0 (train 1.0), seed 0
    assert _default_hybrid_accuracy(1000, n_train=30, n_test=20) >= 0.9
