"""The published behaviour of the spindle model (ramp-and-hold stretch)."""

import numpy as np
import pytest

from lava_proprio.encoding import spindle_rates

T = np.arange(3000) * 1e-3                       # 3 s on the 1 ms grid
RAMP = (T >= 0.5) & (T < 1.0)                    # 0.95 -> 1.08 L0 over 0.5 s
LENGTH = np.where(T < 0.5, 0.95, np.where(T < 1.0, 0.95 + 0.13 * (T - 0.5) / 0.5, 1.08))
REST = T < 0.5
LATE_HOLD = T >= 2.5
GAMMAS = np.array([0.0, 70.0, 140.0])
# The velocity filter (two 5 ms stages) delays the response by ~10 ms.
RAMP_AND_LAG = (T >= 0.5) & (T < 1.03)


@pytest.fixture(scope="module")
def grid():
    """Rates for every (gamma_dynamic, gamma_static) in {0, 70, 140}^2, (3, 3, T)."""
    length = np.broadcast_to(LENGTH, (3, 3, T.size))
    return spindle_rates(length, gamma_dynamic=GAMMAS[:, None], gamma_static=GAMMAS[None, :])


def test_ia_peaks_during_ramp_then_settles_to_lower_plateau(grid):
    ia, _ = grid
    r = ia[1, 1]
    peak_at = T[np.argmax(r)]
    assert 0.5 < peak_at < 1.03
    plateau = r[LATE_HOLD].mean()
    assert plateau < 0.7 * r.max()
    assert plateau > r[REST].mean()            # longer fibre, higher static discharge
    assert r[RAMP].mean() > plateau             # velocity sensitivity


def test_ii_follows_length_and_holds(grid):
    _, ii = grid
    r = ii[1, 1]
    assert r[LATE_HOLD].mean() > 1.8 * r[REST].mean()
    # during the ramp II grows with length (monotone apart from the first ms)
    ramp = r[(T >= 0.55) & (T < 1.0)]
    assert np.all(np.diff(ramp) > -0.05)
    # and it holds: two late windows of the hold agree within 2 %
    a, b = r[(T >= 2.0) & (T < 2.5)].mean(), r[LATE_HOLD].mean()
    assert abs(a - b) < 0.02 * b


def test_gamma_dynamic_raises_ia_dynamic_response(grid):
    ia, _ = grid
    # dynamic index: peak at the end of the ramp minus the late plateau
    dynamic = [ia[k, 1][RAMP_AND_LAG].max() - ia[k, 1][LATE_HOLD].mean() for k in range(3)]
    assert dynamic[0] < dynamic[1] < dynamic[2]
    assert dynamic[2] > 1.5 * dynamic[0]


def test_gamma_static_raises_ii(grid):
    _, ii = grid
    hold = [ii[1, k][LATE_HOLD].mean() for k in range(3)]
    rest = [ii[1, k][REST].mean() for k in range(3)]
    assert hold[0] < hold[1] < hold[2]
    assert rest[0] < rest[1] < rest[2]
    # II depends on the static drive only
    np.testing.assert_array_equal(ii[0, 1], ii[2, 1])


def test_gamma_static_raises_ia_static_part(grid):
    ia, _ = grid
    plateau = [ia[1, k][LATE_HOLD].mean() for k in range(3)]
    assert plateau[0] < plateau[1] < plateau[2]


def test_rates_in_physiological_range(grid):
    ia, ii = grid
    assert ia.min() >= 0 and ii.min() >= 0
    assert ia.max() < 400 and ii.max() < 200
    # default drive (70/70): tens to a few hundred pps throughout
    assert 20 < ia[1, 1].min() and ia[1, 1].max() < 300
    assert 20 < ii[1, 1].min() and ii[1, 1].max() < 150


def test_shortening_unloads_the_primary():
    # Release after a hold at 1.08: Ia falls below its resting value while shortening.
    length = np.concatenate([np.full(1000, 1.08), np.linspace(1.08, 0.95, 500), np.full(1000, 0.95)])
    ia, _ = spindle_rates(length)
    assert ia[1000:1500].min() < 0.8 * ia[-200:].mean()
