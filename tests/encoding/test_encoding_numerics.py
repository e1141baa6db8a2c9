"""Numerics and conditioning: sub-steps, steady-state start, causality, any fs, padding."""

import numpy as np
import pytest

from lava_proprio.encoding import SpindleParams, SpindleStream, encode, spindle_rates
from lava_proprio.encoding.conditioning import calibration_from_data, resample
from lava_proprio.encoding.demo import grasp_profile

from encoding_profiles import grasp_lengths

T = np.arange(3000) * 1e-3
RAMP_HOLD = np.where(T < 0.5, 0.95, np.where(T < 1.0, 0.95 + 0.13 * (T - 0.5) / 0.5, 1.08))


def test_halving_the_substep_changes_ramp_hold_rates_by_under_1_percent():
    default = SpindleParams()
    halved = SpindleParams(substeps=2 * default.substeps)
    length = np.broadcast_to(RAMP_HOLD, (3, T.size))
    gd = np.array([0.0, 70.0, 140.0])
    for (r1, r2) in zip(spindle_rates(length, gamma_dynamic=gd, params=default),
                        spindle_rates(length, gamma_dynamic=gd, params=halved)):
        # at every step, relative to the rate (or 10 pps where it is lower)
        assert np.max(np.abs(r1 - r2) / np.maximum(r2, 10.0)) < 0.01


def test_halving_the_substep_on_a_noisy_grasp_profile():
    # Sensor noise reverses the velocity often; the model's lengthening/shortening
    # switch (C_L / C_S) makes the local error first order there, so the bound
    # here is on the RMS change (and a looser one on the worst step).
    default = SpindleParams()
    halved = SpindleParams(substeps=2 * default.substeps)
    length = grasp_lengths()
    for (r1, r2) in zip(spindle_rates(length, params=default), spindle_rates(length, params=halved)):
        d = np.abs(r1 - r2)
        assert np.all(np.sqrt((d ** 2).mean(axis=1)) < 0.01 * r2.mean(axis=1))
        assert d.max() < 0.03 * r2.max()


def test_more_substeps_converge():
    # Successive halvings shrink the change (first-order convergence).
    length = grasp_lengths()[:1]
    rates = [spindle_rates(length, params=SpindleParams(substeps=n))[0] for n in (1, 2, 4, 8)]
    changes = [np.abs(a - b).mean() for a, b in zip(rates, rates[1:])]
    assert changes[0] > changes[1] > changes[2]


@pytest.mark.parametrize("level", [0.95, 1.0, 1.08])
def test_starts_in_steady_state(level):
    # A constant input gives constant rates from the first step: no start transient.
    ia, ii = spindle_rates(np.full(2000, level))
    for r in (ia, ii):
        assert np.ptp(r) < 1e-6 * max(r.mean(), 1.0)
    # and it is what the spindle creeps towards after a move to that length
    # (the |u|^0.3 damping makes the relaxation a slow power law)
    settle = np.concatenate([np.full(1000, 1.02), np.linspace(1.02, level, 200), np.full(8000, level)])
    for r_settle, r in zip(spindle_rates(settle), (ia, ii)):
        gap = np.abs(r_settle - r[0])
        assert gap[-1] < 0.05 * r[0] + 0.05
        assert gap[-1] < gap[3000] < gap[1300]


def test_encode_has_no_start_transient():
    raw = np.full((1, 2, 700), 5.0)
    raw[0, 1] = 8.0
    spikes, stats = encode(raw, 350.0, calibration=[[0.0, 10.0], [0.0, 10.0]], return_stats=True)
    stream = SpindleStream(stats.calibration)
    stream.reset(raw[0, :, 0], 0)
    ia, ii = stream.rates(np.repeat(raw[0, :, :1], 2000, axis=1))
    assert np.all(np.ptp(ia, axis=1) < 1e-6 * ia.mean(axis=1))
    assert np.all(np.ptp(ii, axis=1) < 1e-6 * ii.mean(axis=1))
    # the first 200 ms fire like the rest (no burst from a start at zero tension)
    early, late = spikes[0, :, :200].sum(axis=1), spikes[0, :, 200:].sum(axis=1) / 9
    assert np.all(np.abs(early - late) < 5 * np.sqrt(late) + 2)


def test_causal_changing_a_future_sample_changes_nothing_before_it():
    fs = 350.0
    raw = grasp_profile(duration_s=2.0, fs=fs, seed=3)[None]
    cal = calibration_from_data(raw) + [[-100.0, 100.0]]
    k = 400                                   # sample 400 arrives at 400 / 350 s
    first_step = int(np.ceil(k * 1000.0 / fs))
    changed = raw.copy()
    changed[0, 2, k] += 50.0
    a = encode(raw, fs, calibration=cal, seed=1)
    b = encode(changed, fs, calibration=cal, seed=1)
    np.testing.assert_array_equal(a[..., :first_step], b[..., :first_step])
    # the rates see it at once (same generator, so the spikes can only differ later)
    grid_a, _ = resample(raw, fs)
    grid_b, _ = resample(changed, fs)
    assert np.array_equal(grid_a[..., :first_step], grid_b[..., :first_step])
    assert not np.array_equal(grid_a[..., first_step], grid_b[..., first_step])
    sa, sb = SpindleStream(cal), SpindleStream(cal)
    sa.reset(grid_a[0, :, 0], 0)
    sb.reset(grid_b[0, :, 0], 0)
    ra, rb = sa.rates(grid_a[0])[0], sb.rates(grid_b[0])[0]
    np.testing.assert_array_equal(ra[:, :first_step], rb[:, :first_step])
    assert ra[2, first_step] != rb[2, first_step]


@pytest.mark.parametrize("fs", [100.0, 350.0, 1000.0, 1234.5])
def test_any_sample_rate(fs):
    # The same 2 s motion sampled at fs: steps = floor(samples * 1000 / fs),
    # a reading appears at the first step at or after its time stamp, and the
    # rates match those of the motion sampled at 1 kHz.
    duration = 2.0
    n = int(duration * fs)
    motion = lambda t: 0.5 - 0.5 * np.cos(np.pi * np.clip((t - 0.5) / 0.8, 0, 1))  # noqa: E731
    raw = motion(np.arange(n) / fs)[None, None, :]
    spikes = encode(raw, fs, calibration=[[0.0, 1.0]])
    assert spikes.shape == (1, 2, int(np.floor(n * 1000 / fs + 1e-9)))
    grid, _ = resample(raw, fs)
    held = np.floor(np.arange(grid.shape[2]) * fs / 1000.0).astype(int)
    np.testing.assert_array_equal(grid[0, 0], raw[0, 0, held])
    assert np.all(held / fs <= np.arange(grid.shape[2]) / 1000.0 + 1e-12)
    length = 0.95 + 0.13 * grid[0, 0]
    reference = 0.95 + 0.13 * motion(np.arange(grid.shape[2]) / 1000.0)
    (ia, ii), (ia_ref, ii_ref) = spindle_rates(length), spindle_rates(reference)
    # a hold of up to 1/fs delays the motion by about half a sample period
    tol = 0.06 if fs < 300 else 0.03
    assert np.abs(ia - ia_ref).mean() < tol * ia_ref.mean()
    assert np.abs(ii - ii_ref).mean() < tol * ii_ref.mean()


def test_padded_trials_are_silent_after_their_end():
    fs = 350.0
    raw = np.stack([grasp_profile(duration_s=2.0, fs=fs, seed=s) for s in range(3)])
    lengths = np.array([700, 350, 512])
    padded = raw.copy()
    for k, n in enumerate(lengths):
        padded[k, :, n:] = np.nan                # padding is never read
    spikes, stats = encode(padded, fs, lengths=lengths, seed=4, return_stats=True)
    steps = np.floor(lengths * 1000 / fs + 1e-9).astype(int)
    np.testing.assert_array_equal(stats.steps, steps)
    for k in range(3):
        assert not spikes[k, :, steps[k]:].any()
        assert spikes[k, :, :steps[k]].any()
        alone = encode(raw[k:k + 1, :, :lengths[k]], fs, calibration=stats.calibration, seed=4,
                       trial_offset=k)
        np.testing.assert_array_equal(alone[0], spikes[k, :, :steps[k]])


def test_stream_step_run_and_encode_agree_bit_for_bit():
    fs = 350.0
    raw = np.stack([grasp_profile(duration_s=1.0, fs=fs, seed=s) for s in range(3)])
    spikes, stats = encode(raw, fs, seed=9, gamma_dynamic=[0, 70, 100, 140], return_stats=True)
    grid, _ = resample(raw, fs)
    stream = SpindleStream(stats.calibration, gamma_dynamic=[0, 70, 100, 140], seed=9)
    stream.reset(grid[2, :, 0], 2)
    stepped = np.stack([stream.step(grid[2, :, t]) for t in range(grid.shape[2])], axis=1)
    np.testing.assert_array_equal(stepped, spikes[2])
    stream.reset(grid[2, :, 0], 2)
    np.testing.assert_array_equal(stream.run(grid[2]), spikes[2])
