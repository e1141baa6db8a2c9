"""The stretch sensor's reading model: gain, offset, drift, noise and quantisation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StretchSensorModel:
    """How a dorsal tendon's length becomes a reading (millimetres of stretch).

    reading = gain * 1000 * (length - rest_length) + offset + drift(t) + noise, then
    rounded to ``quantum_mm``. Gain and offset vary from trial to trial (the sensors sit
    a little differently in the finger cots each time); drift is a linear creep plus a
    small random walk; noise is white. Magnitudes are assumptions for a soft capacitive
    stretch sensor of the Bend Labs kind: white noise below the weighing signal of a light
    object, and a trial-to-trial offset (1 mm) and gain (5 %) spread of the order that a
    sensor end sliding in its finger cot gives.
    """

    prestretch_mm: tuple = (3.0, 2.5, 2.5, 2.5)   # mounting pre-tension per channel
    # the sensor's free end sits in a finger cot that shifts a little between grasps
    offset_spread_mm: float = 1.0
    gain_spread: float = 0.05
    drift_rate_mm_s: float = 0.01                 # std of the linear creep rate
    drift_walk_mm_sqrt_s: float = 0.005           # random-walk intensity
    noise_mm: float = 0.02
    quantum_mm: float = 0.01

    def apply(self, lengths_m: np.ndarray, rest_m: np.ndarray, fs: float,
              rng: np.random.Generator) -> np.ndarray:
        """Readings (C, S) float32 from true tendon lengths (C, S) in metres."""
        c, s = lengths_m.shape
        t = np.arange(s) / fs
        gain = 1.0 + self.gain_spread * rng.standard_normal((c, 1))
        offset = np.asarray(self.prestretch_mm[:c])[:, None] + self.offset_spread_mm * rng.standard_normal((c, 1))
        drift = self.drift_rate_mm_s * rng.standard_normal((c, 1)) * t
        drift = drift + np.cumsum(self.drift_walk_mm_sqrt_s * np.sqrt(1.0 / fs)
                                  * rng.standard_normal((c, s)), axis=1)
        noise = self.noise_mm * rng.standard_normal((c, s))
        value = gain * 1000.0 * (lengths_m - rest_m[:, None]) + offset + drift + noise
        return (np.round(value / self.quantum_mm) * self.quantum_mm).astype(np.float32)
