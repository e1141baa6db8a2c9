"""Batch API: :func:`encode` (sensor readings -> spikes), :func:`encode_draws` (several Poisson
draws at the cost of one integration) and :func:`spindle_rates`."""

from __future__ import annotations

import math
import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Optional

import numpy as np

from lava_proprio.encoding import kernel
from lava_proprio.encoding.conditioning import (DT, calibrate, calibration_from_data,
                                                check_calibration, check_finite, check_fs,
                                                check_lengths, check_raw, resample)
from lava_proprio.encoding.params import SpindleParams
from lava_proprio.encoding.population import Population
from lava_proprio.encoding.stream import (check_gamma, check_index, interleave_probabilities,
                                          poisson_spikes, trial_rngs)
from lava_proprio.timebase import grid_steps

#: Spindles integrated per kernel call in :func:`encode` (bounds memory: ~3 x 8 B x steps each).
BLOCK_SPINDLES = 512


def _workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _map_blocks(work, starts, progress: bool) -> None:
    """Run ``work(start)`` for every block, on one thread per CPU.

    The kernel releases the GIL, so threads run blocks in parallel; they are
    joined before returning (nothing is left running when Lava forks).
    """
    starts = list(starts)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(starts), desc="encode", unit="block")
    try:
        workers = min(_workers(), len(starts))
        if workers <= 1:
            for start in starts:
                work(start)
                if bar is not None:
                    bar.update()
            return
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for future in [pool.submit(work, start) for start in starts]:
                future.result()
                if bar is not None:
                    bar.update()
    finally:
        if bar is not None:
            bar.close()


class ClippingWarning(UserWarning):
    """Readings outside the calibration range were clipped to the length range."""


@dataclass(frozen=True)
class EncodeStats:
    """What :func:`encode` did to the input, returned with ``return_stats=True``.

    Attributes
    ----------
    calibration : ndarray (C, 2)
        (min, max) reading per channel that was mapped onto the length range
        (given, or taken from the data).
    clipped : ndarray (trials, C) int
        Valid samples per trial and channel outside the calibration range,
        clipped to the ends of the length range.
    samples : ndarray (trials,) int
        Valid samples per trial.
    steps : ndarray (trials,) int
        Valid 1 ms steps per trial (spikes after them are False).
    """

    calibration: np.ndarray
    clipped: np.ndarray
    samples: np.ndarray
    steps: np.ndarray

    @property
    def clipped_total(self) -> int:
        """All clipped samples."""
        return int(self.clipped.sum())

    @property
    def clipped_fraction(self) -> float:
        """Clipped samples over all valid samples (all channels)."""
        total = int(self.samples.sum()) * self.clipped.shape[1]
        return self.clipped_total / total if total else 0.0


def _count_clipped(raw: np.ndarray, lengths: np.ndarray, cal: np.ndarray) -> np.ndarray:
    valid = np.arange(raw.shape[2])[None, None, :] < lengths[:, None, None]
    outside = (raw < cal[None, :, 0:1]) | (raw > cal[None, :, 1:2])
    return (outside & valid).sum(axis=2).astype(np.int64)


def encode(raw, fs, calibration=None, seed=0, gamma_dynamic=70.0, gamma_static=70.0,
           params: Optional[SpindleParams] = None, lengths=None, *, trial_offset: int = 0,
           afferents_per_sensor: int = 1, gamma_spread=0.0, return_stats: bool = False,
           progress: bool = False):
    """Encode sensor readings into muscle-spindle spikes on the 1 ms grid.

    Parameters
    ----------
    raw : array (trials, channels, samples)
        Sensor readings at ``fs`` Hz.
    fs : float
        Sample rate (Hz), any value > 0; samples are held onto the 1 ms grid
        causally (step n holds sample floor(n * fs / 1000)).
    calibration : array (channels, 2), optional
        (min, max) reading per channel, mapped onto ``params.length_range``
        ([0.95, 1.08] L0). Default: min and max of each channel over all
        trials' valid samples. Readings outside are clipped (counted in the
        stats; a :class:`ClippingWarning` says where).
    seed : int
        Base seed. Trial ``k`` of the batch draws its Poisson spikes from
        ``trial_rngs(seed, trial_offset + k, N)``, its own generators (one per
        spindle rank; with N = 1 that is ``trial_rng(seed, trial_offset + k)``).
    gamma_dynamic, gamma_static : float or array (channels,)
        Fusimotor drives (pps), 70 by default as in the seed paper; with a
        population, the centre of each sensor's drive grid.
    params : SpindleParams, optional
        Model parameters (Table 1 defaults).
    lengths : array (trials,), optional
        Valid samples per trial for padded data; spikes after a trial's last
        step (floor(lengths[k] * 1000 / fs)) are False.
    trial_offset : int
        Index of the first trial of ``raw`` in the whole batch. To reproduce
        trial ``k`` of an encoded batch alone, pass ``raw[k:k + 1]``,
        ``trial_offset=k`` and the batch's calibration (``stats.calibration``
        or :func:`calibration_from_data` of the whole batch): the spikes
        are identical.
    afferents_per_sensor : int
        Spindles per sensor, N >= 1 (population coding; see
        :mod:`lava_proprio.encoding.population`). N = 1 with no spread is the
        single-spindle encoder, bit for bit.
    gamma_spread : float or (float, float)
        Half-width (pps) of the grid of fusimotor drives over a sensor's N
        spindles, one number for both drives or (dynamic, static); a spread
        that would make a drive negative is an error.
    return_stats : bool
        Also return an :class:`EncodeStats`.
    progress : bool
        Show a tqdm progress bar over blocks of trials.

    Returns
    -------
    spikes : ndarray of bool (trials, 2 * channels * N, steps)
        ``steps = floor(samples * 1000 / fs)``; channel ``2 * (c * N + j)`` is
        the Ia (primary) afferent of spindle ``j`` of sensor ``c``, the next one
        its II (secondary); with N = 1: ``2c`` Ia, ``2c + 1`` II.
    stats : EncodeStats
        Only with ``return_stats=True``.
    """
    draws, stats = _encode(raw, fs, calibration, [seed], gamma_dynamic, gamma_static, params, lengths,
                           trial_offset, afferents_per_sensor, gamma_spread, progress)
    return (draws[0], stats) if return_stats else draws[0]


def encode_draws(raw, fs, seeds, calibration=None, gamma_dynamic=70.0, gamma_static=70.0,
                 params: Optional[SpindleParams] = None, lengths=None, *, trial_offset: int = 0,
                 afferents_per_sensor: int = 1, gamma_spread=0.0, progress: bool = False) -> list:
    """Several Poisson draws of the same readings: ``[encode(raw, fs, seed=s, ...) for s in seeds]``.

    The seed moves only the Poisson generators; the spindles' rates do not
    depend on it. They are integrated once here and every draw is made from
    them, so ``K`` draws cost one integration and ``K`` Poisson passes instead
    of ``K`` integrations. The result is identical to encoding once per seed.

    Parameters
    ----------
    seeds : sequence of int
        One base seed per draw (see :func:`encode`'s ``seed``).
    others
        As :func:`encode`.

    Returns
    -------
    list of ndarray of bool (trials, 2 * channels * N, steps)
        One spike array per seed, in the order of ``seeds``.
    """
    seeds = list(seeds)
    if not seeds:
        raise ValueError("seeds must hold at least one seed")
    draws, _ = _encode(raw, fs, calibration, seeds, gamma_dynamic, gamma_static, params, lengths,
                       trial_offset, afferents_per_sensor, gamma_spread, progress)
    return draws


def _encode(raw, fs, calibration, seeds, gamma_dynamic, gamma_static, params, lengths, trial_offset,
            afferents_per_sensor, gamma_spread, progress):
    """Spike arrays, one per seed of ``seeds``, and the stats (:func:`encode`, :func:`encode_draws`)."""
    raw = check_raw(raw)
    fs = check_fs(fs)
    n_trials, n_ch, n_samples = raw.shape
    trial_offset = check_index(trial_offset, "trial_offset")
    for seed in seeds:
        check_index(seed, "seed")
    lengths = check_lengths(lengths, n_trials, n_samples)
    check_finite(raw, lengths, trial_offset)
    if calibration is None:
        cal = calibration_from_data(raw, lengths)
    else:
        cal = check_calibration(calibration, n_ch)
    gd = check_gamma(gamma_dynamic, n_ch, "gamma_dynamic")
    gs = check_gamma(gamma_static, n_ch, "gamma_static")
    params = SpindleParams() if params is None else params
    if not isinstance(params, SpindleParams):
        raise ValueError(f"params must be a SpindleParams, got {type(params).__name__}")
    population = Population(afferents_per_sensor, gamma_spread)
    gd_levels, gs_levels = population.drive_levels(gd, gs)  # a negative drive: error before any work
    _, _, pairs = population.design()
    n_sp = population.n

    clipped = _count_clipped(raw, lengths, cal)
    if calibration is not None and clipped.any():
        where = np.argwhere(clipped)
        listed = ", ".join(f"trial {k + trial_offset} channel {c}: {clipped[k, c]}" for k, c in where[:5])
        more = f" and {len(where) - 5} more trial/channel pairs" if len(where) > 5 else ""
        warnings.warn(f"{int(clipped.sum())} readings were outside the calibration range and were "
                      f"clipped to {params.length_range} L0 ({listed}{more})", ClippingWarning,
                      stacklevel=3)  # the caller of encode / encode_draws

    total = int(grid_steps(n_samples, fs))
    steps = grid_steps(lengths, fs)
    draws = [np.zeros((n_trials, population.n_outputs(n_ch), total), dtype=bool) for _ in seeds]
    stats = EncodeStats(calibration=cal, clipped=clipped, samples=lengths, steps=steps)
    if total == 0:
        return draws, stats

    args = kernel.kernel_args(params)
    alpha = kernel.filter_alpha(params, DT)
    per_block = max(1, BLOCK_SPINDLES // (n_ch * n_sp))

    def encode_block(start: int) -> None:
        stop = min(start + per_block, n_trials)
        b = stop - start
        cal_min = np.tile(cal[:, 0:1], (b, 1))
        cal_max = np.tile(cal[:, 1:2], (b, 1))
        # Conditioning once per sensor, shared by its spindles.
        grid, _ = resample(raw[start:stop], fs, lengths[start:stop])  # per block: less memory
        length, _ = calibrate(grid.reshape(b * n_ch, total), cal_min, cal_max, params.length_range)
        g_dyn = np.tile(gd_levels, (b, 1))
        g_stat = np.tile(gs_levels, (b, 1))
        state = kernel.steady_state(length[:, 0], g_dyn, g_stat, params)
        ia = np.empty((b * n_ch, n_sp, total))
        ii = np.empty_like(ia)
        kernel.run(length, g_dyn, g_stat, pairs, state, args, DT, alpha, ia, ii)
        ia = ia.reshape(b, n_ch * n_sp, total)
        ii = ii.reshape(b, n_ch * n_sp, total)
        for j in range(b):
            k = start + j
            n = int(steps[k])
            if n == 0:
                continue
            prob = interleave_probabilities(ia[j, :, :n], ii[j, :, :n])
            for spikes, seed in zip(draws, seeds):
                spikes[k, :, :n] = poisson_spikes(prob, trial_rngs(seed, trial_offset + k, n_sp)).T

    _map_blocks(encode_block, range(0, n_trials, per_block), progress)
    return draws, stats


def spindle_rates(length, dt=1e-3, gamma_dynamic=70.0, gamma_static=70.0,
                  params: Optional[SpindleParams] = None) -> tuple:
    """Afferent firing rates of spindles driven by fascicle length.

    Parameters
    ----------
    length : array (..., T)
        Fascicle length in L0 on a grid of ``dt`` seconds (no calibration or
        clipping is applied). Velocity and acceleration are derived inside,
        by the same causal filter as :func:`encode` (``params.filter_tau``).
    dt : float
        Grid step (s), 1 ms by default.
    gamma_dynamic, gamma_static : float or array broadcastable to ``length.shape[:-1]``
        Fusimotor drives (pps).
    params : SpindleParams, optional
        Model parameters (Table 1 defaults).

    Returns
    -------
    ia, ii : ndarray, same shape as ``length``
        Primary and secondary afferent rates (pps, >= 0). Each spindle starts
        in the steady state of its first length sample.
    """
    arr = np.asarray(length, dtype=np.float64)
    if arr.ndim < 1 or arr.shape[-1] == 0:
        raise ValueError(f"length must be an array (..., T) with T >= 1, got shape {arr.shape}")
    bad = np.argwhere(~np.isfinite(arr) | (arr <= 0))
    if bad.size:
        raise ValueError(f"length must be finite and > 0 (L0); bad value {arr[tuple(bad[0])]} at "
                         f"index {tuple(int(v) for v in bad[0])}")
    dt = float(dt)
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a finite step > 0 (s), got {dt!r}")
    params = SpindleParams() if params is None else params
    if not isinstance(params, SpindleParams):
        raise ValueError(f"params must be a SpindleParams, got {type(params).__name__}")
    lead = arr.shape[:-1]
    flat = np.ascontiguousarray(arr.reshape(-1, arr.shape[-1]))
    n = flat.shape[0]
    gains = []
    for g, name in ((gamma_dynamic, "gamma_dynamic"), (gamma_static, "gamma_static")):
        try:
            g_arr = np.broadcast_to(np.asarray(g, dtype=np.float64), lead).reshape(n)
        except ValueError:
            raise ValueError(f"{name} must broadcast to length.shape[:-1] = {lead}, got shape "
                             f"{np.shape(g)}") from None
        gains.append(check_gamma(g_arr, n, name))
    g_dyn, g_stat = gains
    args = kernel.kernel_args(params)
    state = kernel.steady_state(flat[:, 0], g_dyn, g_stat, params)
    ia = np.empty((n, 1, flat.shape[1]))
    ii = np.empty_like(ia)
    alpha = kernel.filter_alpha(params, dt)
    g_dyn, g_stat = g_dyn[:, None], g_stat[:, None]

    def rates_block(start: int) -> None:
        rows = slice(start, min(start + BLOCK_SPINDLES, n))
        kernel.run(flat[rows], g_dyn[rows], g_stat[rows], kernel.SINGLE, state[rows], args, dt, alpha,
                   ia[rows], ii[rows])

    _map_blocks(rates_block, range(0, n, BLOCK_SPINDLES), False)
    return ia.reshape(arr.shape), ii.reshape(arr.shape)
