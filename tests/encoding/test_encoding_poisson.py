"""Poisson spikes: statistics, seeding, reproducing one trial alone."""

import numpy as np

from lava_proprio.encoding import SpindleStream, encode, trial_rng


def _constant_trials(n_trials=4, steps=20000):
    """Constant readings: each channel sits at a different calibrated level."""
    levels = np.array([0.0, 3.0, 7.0, 10.0])
    samples = steps  # fs = 1000 Hz
    raw = np.broadcast_to(levels[None, :, None], (n_trials, 4, samples)).copy()
    return raw, np.array([[0.0, 10.0]] * 4)


def test_counts_match_rate_times_time_within_binomial_error():
    raw, cal = _constant_trials()
    spikes = encode(raw, 1000.0, calibration=cal, seed=11)
    stream = SpindleStream(cal)
    stream.reset(raw[0, :, 0], 0)
    ia, ii = stream.rates(raw[0, :, :1])
    p = np.empty(8)
    p[0::2], p[1::2] = ia[:, 0] * 1e-3, ii[:, 0] * 1e-3
    n = raw.shape[2]
    counts = spikes.sum(axis=2)                       # (trials, 8)
    sd = np.sqrt(n * p * (1 - p))
    z = (counts - n * p) / sd
    assert np.all(np.abs(z) < 4.5), z
    # pooled over trials the mean is right to well under 1 %
    pooled = counts.sum(axis=0) / (n * raw.shape[0])
    assert np.all(np.abs(pooled - p) < 4.5 * np.sqrt(p * (1 - p) / (n * raw.shape[0])))
    # and the z-scores look like a standard normal sample (not a constant offset)
    assert abs(z.mean()) < 1.5 and 0.3 < z.std() < 1.7


def test_spikes_are_independent_in_time():
    raw, cal = _constant_trials(n_trials=1, steps=40000)
    s = encode(raw, 1000.0, calibration=cal, seed=2)[0].astype(float)
    for ch in range(8):
        x = s[ch] - s[ch].mean()
        lag1 = (x[1:] * x[:-1]).mean() / x.var()
        assert abs(lag1) < 4.5 / np.sqrt(x.size)


def test_seeds_and_trials_have_their_own_streams():
    raw, cal = _constant_trials(n_trials=3, steps=3000)
    a = encode(raw, 1000.0, calibration=cal, seed=5)
    b = encode(raw, 1000.0, calibration=cal, seed=5)
    c = encode(raw, 1000.0, calibration=cal, seed=6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # identical inputs, different trials: different spikes
    assert not np.array_equal(a[0], a[1])
    # trial k alone, with trial_offset=k, is trial k of the batch
    for k in range(3):
        np.testing.assert_array_equal(
            encode(raw[k:k + 1], 1000.0, calibration=cal, seed=5, trial_offset=k)[0], a[k])


def test_trial_rng_is_seedsequence_of_seed_and_trial():
    x = trial_rng(3, 7).random(5)
    y = np.random.default_rng(np.random.SeedSequence([3, 7])).random(5)
    np.testing.assert_array_equal(x, y)
    # drawing step by step consumes the generator like one block draw
    g1, g2 = trial_rng(1, 2), trial_rng(1, 2)
    np.testing.assert_array_equal(np.stack([g1.random(8) for _ in range(50)]), g2.random((50, 8)))
