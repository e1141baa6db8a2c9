"""Bad input raises ValueError naming what is wrong; clipping is counted."""

import warnings

import numpy as np
import pytest

from lava_proprio.encoding import ClippingWarning, SpindleStream, encode, spindle_rates
from lava_proprio.encoding.conditioning import calibration_from_data

RNG = np.random.default_rng(0)
RAW = 100 + 50 * RNG.random((3, 4, 200))
CAL = np.array([[100.0, 150.0]] * 4)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_reading_names_trial_and_channel(bad):
    raw = RAW.copy()
    raw[2, 1, 17] = bad
    with pytest.raises(ValueError, match=r"trial 2, channel 1, sample 17"):
        encode(raw, 350.0)
    with pytest.raises(ValueError, match=r"trial 7, channel 1"):   # numbered in the whole batch
        encode(raw[2:3], 350.0, calibration=CAL, trial_offset=7)


@pytest.mark.parametrize("shape", [(200,), (4, 200), (1, 3, 4, 200)])
def test_wrong_rank(shape):
    with pytest.raises(ValueError, match=r"rank 3 \(trials, channels, samples\)"):
        encode(np.ones(shape), 350.0)


@pytest.mark.parametrize("fs", [0, -350.0, np.nan, np.inf, "fast", None])
def test_bad_sample_rate(fs):
    with pytest.raises(ValueError, match="fs"):
        encode(RAW, fs)


def test_calibration_min_not_below_max_names_channel():
    cal = CAL.copy()
    cal[3] = [150.0, 150.0]
    with pytest.raises(ValueError, match="channel 3: min 150.0 must be < max 150.0"):
        encode(RAW, 350.0, calibration=cal)
    cal[3] = [160.0, 150.0]
    with pytest.raises(ValueError, match="channel 3"):
        SpindleStream(cal)
    cal[3] = [np.nan, 150.0]
    with pytest.raises(ValueError, match="channel 3 must be finite"):
        encode(RAW, 350.0, calibration=cal)


def test_mismatched_channel_counts():
    with pytest.raises(ValueError, match="calibration has 3 channels but the input has 4"):
        encode(RAW, 350.0, calibration=CAL[:3])
    with pytest.raises(ValueError, match=r"\(channels, 2\)"):
        encode(RAW, 350.0, calibration=CAL[:, :1])
    with pytest.raises(ValueError, match=r"gamma_dynamic must be a number or one value per channel \(4\)"):
        encode(RAW, 350.0, gamma_dynamic=[70.0, 70.0])
    with pytest.raises(ValueError, match="gamma_static of channel 2"):
        encode(RAW, 350.0, gamma_static=[70.0, 70.0, -1.0, 70.0])
    # text is refused by name (numpy's own message, "could not convert string to float", names none)
    with pytest.raises(ValueError, match=r"^gamma_dynamic must be a number or one value per channel \(4\) in pps, "
                                         r"got 'abc'$"):
        encode(RAW, 350.0, gamma_dynamic="abc")
    stream = SpindleStream(CAL)
    stream.reset(RAW[0, :, 0], 0)
    with pytest.raises(ValueError, match=r"one value per channel \(4\)"):
        stream.step(RAW[0, :3, 1])
    with pytest.raises(ValueError, match="channel 2 is not finite"):
        stream.step([120.0, 120.0, np.nan, 120.0])


def test_bad_lengths_and_seed():
    with pytest.raises(ValueError, match=r"lengths\[trial 1\] = 0"):
        encode(RAW, 350.0, lengths=[200, 0, 10])
    with pytest.raises(ValueError, match=r"lengths\[trial 2\] = 201"):
        encode(RAW, 350.0, lengths=[200, 5, 201])
    with pytest.raises(ValueError, match="one entry per trial"):
        encode(RAW, 350.0, lengths=[200, 5])
    with pytest.raises(ValueError, match="seed"):
        encode(RAW, 350.0, seed=-1)


def test_constant_channel_needs_a_calibration():
    raw = RAW.copy()
    raw[:, 2] = 120.0
    with pytest.raises(ValueError, match="channel 2 is constant"):
        encode(raw, 350.0)
    assert encode(raw, 350.0, calibration=CAL).shape == (3, 8, 571)


def test_spindle_rates_rejects_bad_lengths():
    with pytest.raises(ValueError, match=r"index \(1, 5\)"):
        length = np.ones((2, 10))
        length[1, 5] = np.nan
        spindle_rates(length)
    with pytest.raises(ValueError, match="dt"):
        spindle_rates(np.ones(10), dt=0)
    with pytest.raises(ValueError, match="broadcast"):
        spindle_rates(np.ones((2, 10)), gamma_dynamic=[1.0, 2.0, 3.0])


def test_clipping_is_counted_and_reported():
    raw = RAW.copy()
    raw[0, 1, :10] = 90.0        # below min
    raw[2, 3, 50:53] = 170.0     # above max
    with pytest.warns(ClippingWarning, match=r"13 readings .*trial 0 channel 1: 10, trial 2 channel 3: 3"):
        spikes, stats = encode(raw, 350.0, calibration=CAL, return_stats=True)
    expected = np.zeros((3, 4), dtype=int)
    expected[0, 1], expected[2, 3] = 10, 3
    np.testing.assert_array_equal(stats.clipped, expected)
    assert stats.clipped_total == 13
    assert stats.clipped_fraction == pytest.approx(13 / (3 * 4 * 200))
    # clipped readings encode exactly like readings at the ends of the range
    at_ends = np.clip(raw, 100.0, 150.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(spikes, encode(at_ends, 350.0, calibration=CAL))
    # the stream counts clipped steps too
    stream = SpindleStream(CAL)
    stream.reset(raw[0, :, 0], 0)
    stream.run(np.repeat(raw[0, :, :10], 3, axis=1))
    np.testing.assert_array_equal(stream.clipped, [0, 30, 0, 0])


def test_calibration_from_data_is_min_max_of_valid_samples():
    raw = RAW.copy()
    raw[1, :, 150:] = 1e6                     # padding, beyond lengths[1]
    cal = calibration_from_data(raw, lengths=[200, 150, 200])
    valid = np.concatenate([RAW[0], RAW[1, :, :150], RAW[2]], axis=1)
    np.testing.assert_array_equal(cal, np.stack([valid.min(axis=1), valid.max(axis=1)], axis=1))
    _, stats = encode(raw, 350.0, lengths=[200, 150, 200], return_stats=True)
    np.testing.assert_array_equal(stats.calibration, cal)
    assert stats.clipped_total == 0
