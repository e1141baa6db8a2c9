"""The streaming spindle encoder: state plus a step function.

:class:`SpindleStream` is the one implementation of "readings on the 1 ms
grid -> spindle spikes" for ``C`` sensors with ``N`` spindles each. The batch :func:`encode` runs the
same pieces (:func:`~.conditioning.calibrate`, :func:`~.kernel.steady_state`,
the kernel, :func:`poisson_spikes`) over blocks of trials, and the Lava
``SpindleEncoder`` process model calls :meth:`SpindleStream.step` once per
time step, so all three give identical spikes for the same input and seed.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from lava_proprio.encoding import kernel
from lava_proprio.encoding.conditioning import DT, calibrate, check_calibration
from lava_proprio.encoding.params import SpindleParams
from lava_proprio.encoding.population import Population


def trial_rng(seed: int, trial: int) -> np.random.Generator:
    """The Poisson generator of trial ``trial``: PCG64 seeded by ``SeedSequence([seed, trial])``.

    Every trial has its own stream, so one trial can be re-encoded alone and
    give the same spikes as inside its batch.
    """
    seed = check_index(seed, "seed")
    trial = check_index(trial, "trial index")
    return np.random.default_rng(np.random.SeedSequence([seed, trial]))


def trial_rngs(seed: int, trial: int, n: int = 1) -> list:
    """The Poisson generators of trial ``trial``, one per spindle rank ``j < n``.

    Rank 0 is :func:`trial_rng` (so one spindle per sensor draws exactly the
    single-spindle stream); rank ``j >= 1`` is PCG64 seeded by
    ``SeedSequence([seed, trial, j])``. Spindle ``j`` of every sensor draws from
    rank ``j``'s generator, so each of a sensor's spindles has its own stream.
    """
    first = trial_rng(seed, trial)
    return [first] + [np.random.default_rng(np.random.SeedSequence([int(seed), int(trial), j]))
                      for j in range(1, int(n))]


def check_index(value, what: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{what} must be an int >= 0, got {value!r}")
    return int(value)


def check_gamma(gamma, n_channels: int, name: str) -> np.ndarray:
    """A fusimotor drive (scalar or one per channel, pps >= 0) as float64 (channels,)."""
    try:
        arr = np.asarray(gamma, dtype=np.float64)
    except (TypeError, ValueError):  # text, or ragged lists: numpy's message names no parameter
        raise ValueError(f"{name} must be a number or one value per channel ({n_channels}) in pps, "
                         f"got {gamma!r}") from None
    if arr.ndim == 0:
        arr = np.full(n_channels, float(arr))
    if arr.shape != (n_channels,):
        raise ValueError(f"{name} must be a number or one value per channel ({n_channels}), "
                         f"got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr) | (arr < 0))
    if bad.size:
        raise ValueError(f"{name} of channel {int(bad[0])} must be finite and >= 0 pps, got {arr[bad[0]]}")
    return arr


def interleave_probabilities(ia: np.ndarray, ii: np.ndarray, dt: float = DT) -> np.ndarray:
    """Spike probabilities per step, (steps, 2S): column 2s = Ia of spindle s, 2s+1 = II.

    ``ia``/``ii`` are (S, steps) rates in pps, spindles in layout order
    (``s = c * N + j``); P(spike in a step) = rate * dt.
    """
    n_sp, steps = ia.shape
    prob = np.empty((steps, 2 * n_sp))
    np.multiply(ia.T, dt, out=prob[:, 0::2])
    np.multiply(ii.T, dt, out=prob[:, 1::2])
    return prob


def poisson_spikes(prob: np.ndarray, rng) -> np.ndarray:
    """Bernoulli draws per step: (steps, 2CN) bool, one uniform per channel and step.

    ``rng`` is one generator (N = 1) or a list of N (:func:`trial_rngs`):
    generator ``j`` draws ``random((steps, C, 2))`` for spindle ``j`` of every
    sensor, row by row (step by step), so drawing the steps one at a time
    consumes the generators identically. With one generator this is
    ``rng.random(prob.shape) < prob``.
    """
    if isinstance(rng, np.random.Generator):
        rng = [rng]
    if len(rng) == 1:
        return rng[0].random(prob.shape) < prob
    n = len(rng)
    steps = prob.shape[0]
    by_rank = prob.reshape(steps, -1, n, 2)
    out = np.empty(by_rank.shape, dtype=bool)
    for j, g in enumerate(rng):
        np.less(g.random((steps, by_rank.shape[1], 2)), by_rank[:, :, j, :], out=out[:, :, j, :])
    return out.reshape(prob.shape)


class SpindleStream:
    """Causal spindle encoder for ``C`` sensors, one 1 ms step at a time.

    Parameters
    ----------
    calibration : array (C, 2)
        (min, max) reading per channel, mapped onto ``params.length_range``.
        Kept by reference: changing its values in place takes effect at the
        next step (the Lava model relies on this for its Vars).
    gamma_dynamic, gamma_static : float or array (C,)
        Fusimotor drives (pps); kept by reference like ``calibration``.
    params : SpindleParams, optional
        Model parameters (Table 1 defaults).
    seed : int
        Base seed; trial ``k`` draws from ``trial_rngs(seed, k, N)``.
    afferents_per_sensor : int
        Spindles per sensor, N (see :mod:`~lava_proprio.encoding.population`).
    gamma_spread : float or (float, float)
        Half-width (pps) of the population's drive grid.
    generator : {'pcg64', 'device'}
        The Poisson generator: numpy's PCG64 (:func:`trial_rngs`, the batch
        encoder's), or the sensor board's xoshiro128+
        (:class:`~lava_proprio.encoding.device_rng.DeviceRNG` of ``(seed, k)``),
        which reproduces the firmware's spikes from its rates (one spindle
        per sensor only, as the firmware encodes).

    Notes
    -----
    Call :meth:`reset` with the first reading of a trial (it starts the
    spindles in the steady state of that reading and seeds the generators for
    the trial), then :meth:`step` for every reading of the trial, the first
    one included. :meth:`run` does many steps at once with the same result.
    Spikes are (2CN,) per step in the layout of
    :class:`~lava_proprio.encoding.population.Population`.
    """

    def __init__(self, calibration, gamma_dynamic=70.0, gamma_static=70.0,
                 params: Optional[SpindleParams] = None, seed: int = 0,
                 afferents_per_sensor: int = 1, gamma_spread=0.0,
                 generator: str = "pcg64") -> None:
        self.params = SpindleParams() if params is None else params
        if not isinstance(self.params, SpindleParams):
            raise ValueError(f"params must be a SpindleParams, got {type(self.params).__name__}")
        self.population = Population(afferents_per_sensor, gamma_spread)
        cal = np.asarray(calibration, dtype=np.float64)
        self.n_channels = cal.shape[0] if cal.ndim == 2 else -1
        self.calibration = check_calibration(cal, self.n_channels)
        self.gamma_dynamic = check_gamma(gamma_dynamic, self.n_channels, "gamma_dynamic")
        self.gamma_static = check_gamma(gamma_static, self.n_channels, "gamma_static")
        self.population.drive_levels(self.gamma_dynamic, self.gamma_static)  # raises before any work
        self.seed = check_index(seed, "seed")
        if generator not in ("pcg64", "device"):
            raise ValueError(f"generator must be 'pcg64' or 'device', got {generator!r}")
        if generator == "device" and self.population.n != 1:
            raise ValueError("generator='device' reproduces the board's one spindle per sensor; "
                             f"got afferents_per_sensor={self.population.n}")
        self.generator = generator
        self._args = kernel.kernel_args(self.params)
        self._alpha = kernel.filter_alpha(self.params, DT)
        self._offsets_dyn, self._offsets_stat, self._pairs = self.population.design()
        n, c = self.population.n, self.n_channels
        self.n_outputs = self.population.n_outputs(c)
        self.state = kernel.steady_state(np.ones(c), np.zeros((c, self._offsets_dyn.size)),
                                         np.zeros((c, self._offsets_stat.size)), self.params)
        self.trial: Optional[int] = None
        self.rng: Optional[list] = None
        #: Steps whose reading was clipped, per channel, since the last reset.
        self.clipped = np.zeros(self.n_channels, dtype=np.int64)
        self._length1 = np.empty((c, 1))
        self._ia1 = np.empty((c, n, 1))
        self._ii1 = np.empty((c, n, 1))

    def _levels(self) -> tuple:
        """Drive levels (C, D), (C, G) from the current gamma arrays."""
        if self._offsets_dyn.size == 1 and self._offsets_stat.size == 1:
            return self.gamma_dynamic[:, None], self.gamma_static[:, None]
        # x + 0.0 == x: a drive without spread stays the drive, bit for bit
        gd = self.gamma_dynamic[:, None] + self._offsets_dyn[None, :]
        gs = self.gamma_static[:, None] + self._offsets_stat[None, :]
        if gd.min() < 0 or gs.min() < 0:  # a gamma Var set too low for the spread
            self.population.drive_levels(self.gamma_dynamic, self.gamma_static)  # raises, naming it
        return gd, gs

    def _lengths(self, readings: np.ndarray, out=None) -> np.ndarray:
        cal = self.calibration
        lengths, clipped = calibrate(readings, cal[:, 0:1], cal[:, 1:2], self.params.length_range, out=out)
        if clipped.any():
            self.clipped += clipped.sum(axis=1)
        return lengths

    def reset(self, reading, trial: int = 0) -> None:
        """Start trial ``trial`` in the steady state of ``reading`` (C,)."""
        reading = self._check_reading(reading)
        cal = self.calibration
        length, _ = calibrate(reading, cal[:, 0], cal[:, 1], self.params.length_range)
        gd, gs = self._levels()
        kernel.steady_state(length, gd, gs, self.params, out=self.state)
        if self.generator == "device":
            from lava_proprio.encoding.device_rng import DeviceRNG
            self.rng = [DeviceRNG(self.seed, check_index(trial, "trial index"))]
        else:
            self.rng = trial_rngs(self.seed, trial, self.population.n)
        self.trial = int(trial)
        self.clipped[:] = 0

    def _check_reading(self, reading) -> np.ndarray:
        reading = np.asarray(reading, dtype=np.float64)
        if reading.shape != (self.n_channels,):
            raise ValueError(f"a reading must have one value per channel ({self.n_channels}), "
                             f"got shape {reading.shape}")
        bad = np.flatnonzero(~np.isfinite(reading))
        if bad.size:
            raise ValueError(f"reading of channel {int(bad[0])} is not finite ({reading[bad[0]]}) "
                             f"in trial {self.trial}")
        return reading

    def _integrate(self, lengths: np.ndarray, ia: np.ndarray, ii: np.ndarray) -> None:
        gd, gs = self._levels()
        kernel.run(lengths, gd, gs, self._pairs, self.state, self._args, DT, self._alpha, ia, ii)

    def step(self, reading) -> np.ndarray:
        """Advance one 1 ms step; returns the (2CN,) bool spikes of the step."""
        if self.rng is None:
            raise RuntimeError("SpindleStream.reset(first_reading, trial) must be called first")
        reading = np.asarray(reading, dtype=np.float64)
        if reading.shape != (self.n_channels,) or not np.isfinite(reading).all():
            self._check_reading(reading)  # raises, naming the channel
        lengths = self._lengths(reading[:, None], out=self._length1)
        self._integrate(lengths, self._ia1, self._ii1)
        n_sp = self._ia1.shape[0] * self._ia1.shape[1]
        prob = interleave_probabilities(self._ia1.reshape(n_sp, 1), self._ii1.reshape(n_sp, 1))
        return poisson_spikes(prob, self.rng)[0]

    def rates(self, readings) -> tuple:
        """Advance ``T`` steps of (C, T) readings; returns (ia, ii) rates (C * N, T) in pps.

        Row ``c * N + j`` is spindle ``j`` of sensor ``c`` (with N = 1: row ``c``).
        """
        if self.rng is None:
            raise RuntimeError("SpindleStream.reset(first_reading, trial) must be called first")
        readings = np.asarray(readings, dtype=np.float64)
        if readings.ndim != 2 or readings.shape[0] != self.n_channels:
            raise ValueError(f"readings must be (channels={self.n_channels}, steps), got {readings.shape}")
        bad = np.argwhere(~np.isfinite(readings))
        if bad.size:
            c, t = (int(v) for v in bad[0])
            raise ValueError(f"reading of channel {c} at step {t} is not finite in trial {self.trial}")
        lengths = self._lengths(readings)
        shape = (self.n_channels, self.population.n, lengths.shape[1])
        ia = np.empty(shape)
        ii = np.empty(shape)
        self._integrate(lengths, ia, ii)
        return ia.reshape(-1, shape[2]), ii.reshape(-1, shape[2])

    def run(self, readings) -> np.ndarray:
        """Advance ``T`` steps of (C, T) readings; returns (2CN, T) bool spikes."""
        ia, ii = self.rates(readings)
        return poisson_spikes(interleave_probabilities(ia, ii), self.rng).T
