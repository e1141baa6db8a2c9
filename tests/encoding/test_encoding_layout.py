"""The afferent layout of encode's output: channel 2c is sensor c's Ia, 2c + 1 its II.

Checked against the rates themselves (spindle_rates, the same model without the spikes): over
many trials of the same stretch, each channel's spike count per 50 ms window follows its own
afferent's rate, and not the other's. A swapped layout would feed the networks II as Ia.
"""

import numpy as np

from lava_proprio.encoding import encode, spindle_rates
from lava_proprio.encoding.conditioning import calibrate, resample


def test_even_channels_are_ia_and_odd_channels_ii():
    fs, n_trials = 350.0, 60
    t = np.arange(700) / fs  # 2 s
    # sensor 0: a stretch with a fast ramp (Ia bursts, II follows length); sensor 1: held
    reading = np.stack([np.clip((t - 0.5) / 0.3, 0, 1), np.full(t.size, 0.3)])
    raw = np.repeat(reading[None], n_trials, axis=0)
    cal = [[0.0, 1.0], [0.0, 1.0]]
    spikes = encode(raw, fs, calibration=cal, seed=3)
    grid, _ = resample(raw[:1], fs)
    length, _ = calibrate(grid[0], np.array(cal)[:, :1], np.array(cal)[:, 1:], (0.95, 1.08))
    ia, ii = spindle_rates(length)
    window = 50
    steps = spikes.shape[-1] // window * window

    def per_window(x):  # mean spikes per step in each 50 ms window
        return x[..., :steps].reshape(*x.shape[:-1], -1, window).mean(axis=-1)

    counts = per_window(spikes.mean(axis=0).astype(float))  # (4 channels, windows)
    want_ia, want_ii = per_window(ia * 1e-3), per_window(ii * 1e-3)
    for c in range(2):
        for got, right, wrong in ((counts[2 * c], want_ia[c], want_ii[c]),
                                  (counts[2 * c + 1], want_ii[c], want_ia[c])):
            err_right = np.abs(got - right).mean()
            assert err_right < 0.01  # 10 pps, well above the sampling noise of 60 trials
            assert np.abs(got - wrong).mean() > 2 * err_right
