"""Poisson spikes: statistics, seeding, reproducing one trial alone."""

import numpy as np
import pytest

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


def test_device_rng_is_the_boards_xoshiro128plus():
    # first outputs of firmware/core/lp_rng.c for (seed 0, trial 0), printed by the C code
    from lava_proprio.encoding.device_rng import DeviceRNG

    rng = DeviceRNG(0, 0)
    assert rng.state == [2065550767, 3793791033, 2713282036, 1853398634]
    assert [rng.next_u32() for _ in range(3)] == [0xE9966C19, 0xB8F8985E, 0xC3536FC5]
    u = DeviceRNG(0, 0).random((2, 3))            # filled in C order: the board's draw order
    assert u.shape == (2, 3) and u[0, 0] == (0xE9966C19 >> 8) * 2.0 ** -24
    assert np.all(u * 2 ** 24 == np.floor(u * 2 ** 24))   # 24-bit uniforms, exact in float32
    assert not np.array_equal(DeviceRNG(0, 1).random(8), DeviceRNG(0, 0).random(8))


def test_spindle_stream_with_the_device_generator_draws_from_it():
    from lava_proprio.encoding import SpindleStream
    from lava_proprio.encoding.device_rng import DeviceRNG

    cal = np.array([[0.0, 1.0]] * 2)
    readings = np.linspace(0.2, 0.8, 300)[None].repeat(2, axis=0)
    s = SpindleStream(cal, seed=3, generator="device")
    s.reset(readings[:, 0], trial=7)
    spikes = s.run(readings)
    t = SpindleStream(cal, seed=3)
    t.reset(readings[:, 0], trial=7)
    ia, ii = t.rates(readings)
    prob = np.empty((300, 4))
    prob[:, 0::2], prob[:, 1::2] = ia.T * 1e-3, ii.T * 1e-3
    np.testing.assert_array_equal(spikes, (DeviceRNG(3, 7).random((300, 4)) < prob).T)
    with pytest.raises(ValueError, match="generator must be"):
        SpindleStream(cal, generator="mt19937")


def test_encode_draws_equals_one_encode_per_seed():
    # a population, padded trials of other lengths and an offset: every input encode takes
    from lava_proprio.encoding import encode_draws

    rng = np.random.default_rng(4)
    raw = np.cumsum(rng.normal(0.0, 1.0, (3, 2, 140)), axis=2)
    lengths = np.array([140, 90, 35])
    kwargs = dict(lengths=lengths, afferents_per_sensor=3, gamma_spread=15.0, trial_offset=7)
    draws = encode_draws(raw, 350.0, [2, 9, 2], **kwargs)
    assert len(draws) == 3
    for d, s in zip(draws, [2, 9, 2]):
        np.testing.assert_array_equal(d, encode(raw, 350.0, seed=s, **kwargs))
    assert np.array_equal(draws[0], draws[2]) and not np.array_equal(draws[0], draws[1])
    assert not draws[1][2, :, 100:].any()  # trial 2 ends at 35 samples = 100 steps
    with pytest.raises(ValueError, match="at least one seed"):
        encode_draws(raw, 350.0, [])
    with pytest.raises(ValueError, match="seed must be an int >= 0, got -1"):
        encode_draws(raw, 350.0, [3, -1])
