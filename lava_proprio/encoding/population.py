"""Population coding: ``N`` muscle spindles per sensor, and the channel layout.

A real muscle holds tens to hundreds of spindles, each with its own fusimotor
(gamma) drive. :class:`Population` says how many spindles each stretch sensor
drives (``afferents_per_sensor``, N) and how their drives differ
(``gamma_spread``); everything that reads or writes spikes takes the channel
layout from :meth:`Population.layout` (stored in the dataset file).

Channel layout (sensor-major, then spindle, then afferent)::

    channel 2 * (c * N + j) + a      sensor c, spindle j of its N, a = 0: Ia, a = 1: II

With ``N = 1`` this is the single-spindle layout ``2c`` = Ia, ``2c + 1`` = II.

Drives. Dynamic (bag1) and static (bag2, chain) fusimotor axons are separate
axons, so across a muscle a spindle's dynamic and static drive vary
independently. With both drives spread, the N spindles of a sensor sit on a
grid of ``D x G`` drive levels, ``D = ceil(sqrt(N))`` dynamic and
``G = ceil(N / D)`` static ones, evenly spaced over ``gamma +- spread``
(``linspace(-1, 1, D)``; one level = no offset): spindle ``j`` takes dynamic
level ``j % D`` and static level ``j // D``. With one drive spread, the N
spindles take N levels of that drive (``linspace(-1, 1, N)``) and share the
other; with no spread they share both. For N = 4
and a spread s: (g_d - s, g_s - s), (g_d + s, g_s - s), (g_d - s, g_s + s),
(g_d + s, g_s + s). The fibres of one spindle are independent given the length
(they meet only in the afferent sums), so the kernel integrates each distinct
bag1 drive once and each distinct static drive's bag2 and chain once and shares
them among the spindles that use them: N = 4 costs 2 + 2 x 2 = 6 fibres per
sensor instead of 12 (the conditioning and smoothing filter are shared too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Name of the channel ordering recorded in dataset files.
LAYOUT_ORDER = "sensor, spindle, afferent"
AFFERENTS = ("Ia", "II")


def _check_n(n) -> int:
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"afferents_per_sensor must be an int >= 1 (spindles per sensor), got {n!r}")
    return int(n)


def _check_spread(spread) -> tuple:
    values = np.asarray(spread, dtype=np.float64) if not isinstance(spread, str) else None
    if values is None or values.ndim > 1 or values.size not in (1, 2) or not np.isfinite(values).all() \
            or (values < 0).any():
        raise ValueError(f"gamma_spread must be a finite number >= 0 (pps) or a pair (dynamic, static) "
                         f"of them, got {spread!r}")
    if values.size == 1:
        values = np.repeat(values.reshape(1), 2)
    return float(values[0]), float(values[1])


def grid_offsets(n: int) -> tuple:
    """(dynamic offsets (D,), static offsets (G,), pairs (N, 2)) in units of the spread."""
    n = _check_n(n)
    n_dyn = math.ceil(math.sqrt(n))
    n_stat = math.ceil(n / n_dyn)
    levels = lambda k: np.zeros(1) if k == 1 else np.linspace(-1.0, 1.0, k)  # noqa: E731
    pairs = np.array([(j % n_dyn, j // n_dyn) for j in range(n)], dtype=np.int64)
    return levels(n_dyn), levels(n_stat), pairs


@dataclass(frozen=True)
class Population:
    """How many spindles each sensor drives and how their fusimotor drives differ.

    Parameters
    ----------
    afferents_per_sensor : int
        Spindles per sensor, N >= 1 (each gives an Ia and a II afferent).
    gamma_spread : float or (float, float)
        Half-width (pps) of the drive grid, one number for both drives or
        (dynamic, static). 0 (default): all N spindles have the sensor's drives
        and differ only in their Poisson draws.
    """

    afferents_per_sensor: int = 1
    gamma_spread: tuple = (0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "afferents_per_sensor", _check_n(self.afferents_per_sensor))
        object.__setattr__(self, "gamma_spread", _check_spread(self.gamma_spread))

    @property
    def n(self) -> int:
        """Spindles per sensor."""
        return self.afferents_per_sensor

    def design(self) -> tuple:
        """(dynamic offsets (D,), static offsets (G,), pairs (N, 2)) in pps.

        A drive with no spread has one level, so identical spindles share all
        their fibres (only the Poisson draws differ).
        """
        sd, ss = self.gamma_spread
        if sd > 0.0 and ss > 0.0:
            dyn, stat, pairs = grid_offsets(self.n)
        else:  # one drive spread (or none): all N spindles on its levels
            line = np.linspace(-1.0, 1.0, self.n) if self.n > 1 else np.zeros(1)
            ranks = np.arange(self.n, dtype=np.int64)
            none = np.zeros(self.n, dtype=np.int64)
            if sd > 0.0:
                dyn, stat, pairs = line, np.zeros(1), np.stack([ranks, none], axis=1)
            elif ss > 0.0:
                dyn, stat, pairs = np.zeros(1), line, np.stack([none, ranks], axis=1)
            else:
                dyn, stat, pairs = np.zeros(1), np.zeros(1), np.stack([none, none], axis=1)
        return dyn * sd, stat * ss, np.ascontiguousarray(pairs)

    def drive_levels(self, gamma_dynamic: np.ndarray, gamma_static: np.ndarray) -> tuple:
        """Drive levels per sensor: (dynamic (C, D), static (C, G)) in pps.

        Raises ValueError, naming the sensor, where the spread would make a
        drive negative.
        """
        dyn, stat, _ = self.design()
        out = []
        for gamma, offsets, name, spread in ((gamma_dynamic, dyn, "gamma_dynamic", self.gamma_spread[0]),
                                             (gamma_static, stat, "gamma_static", self.gamma_spread[1])):
            gamma = np.asarray(gamma, dtype=np.float64)
            if offsets.size == 1:  # no spread: the drive itself, bit for bit
                levels = gamma[:, None].copy()
            else:
                levels = gamma[:, None] + offsets[None, :]
            bad = np.argwhere(levels < 0)
            if bad.size:
                c = int(bad[0, 0])
                raise ValueError(f"gamma_spread {spread:g} pps would make the {name} of sensor {c} "
                                 f"negative ({gamma[c]:g} - {spread:g} = {levels[c].min():g} pps); "
                                 f"use a spread <= {gamma.min():g} pps or raise {name}")
            out.append(np.ascontiguousarray(levels))
        return tuple(out)

    def spindle_drives(self, gamma_dynamic, gamma_static) -> tuple:
        """(dynamic, static) drive of every spindle, each (C, N) in pps."""
        gd, gs = self.drive_levels(gamma_dynamic, gamma_static)
        _, _, pairs = self.design()
        return gd[:, pairs[:, 0]], gs[:, pairs[:, 1]]

    def n_outputs(self, n_sensors: int) -> int:
        """Spike channels for ``n_sensors`` sensors: 2 * C * N."""
        return 2 * int(n_sensors) * self.n

    def channel(self, sensor: int, spindle: int, afferent: str) -> int:
        """Index of (sensor, spindle, 'Ia' or 'II') in the layout."""
        return 2 * (int(sensor) * self.n + int(spindle)) + AFFERENTS.index(afferent)

    def channel_names(self, sensor_names) -> list:
        """'<sensor>/s<j>/Ia' and '/II' per channel, in layout order (no '/s<j>' when N = 1)."""
        names = []
        for s in sensor_names:
            for j in range(self.n):
                prefix = f"{s}/s{j}" if self.n > 1 else str(s)
                names.extend(f"{prefix}/{a}" for a in AFFERENTS)
        return names

    def layout(self, n_sensors: int, gamma_dynamic=None, gamma_static=None) -> dict:
        """The channel layout as a JSON-able dict (what dataset files and exported models record)."""
        d = {"order": LAYOUT_ORDER, "n_sensors": int(n_sensors), "afferents_per_sensor": self.n,
             "afferents": list(AFFERENTS), "channels": self.n_outputs(n_sensors),
             "channel_formula": "2 * (sensor * afferents_per_sensor + spindle) + afferent",
             "gamma_spread": list(self.gamma_spread)}
        if gamma_dynamic is not None and gamma_static is not None:
            gd, gs = self.spindle_drives(np.broadcast_to(np.asarray(gamma_dynamic, float), (n_sensors,)),
                                         np.broadcast_to(np.asarray(gamma_static, float), (n_sensors,)))
            d["spindle_gamma_dynamic"] = gd.tolist()
            d["spindle_gamma_static"] = gs.tolist()
        return d

    @classmethod
    def from_layout(cls, layout: dict | None) -> "Population":
        """The population a layout dict describes (None: one spindle per sensor)."""
        if not layout:
            return cls()
        if layout.get("order", LAYOUT_ORDER) != LAYOUT_ORDER:
            raise ValueError(f"unknown channel layout order {layout.get('order')!r} (expected "
                             f"{LAYOUT_ORDER!r})")
        return cls(int(layout.get("afferents_per_sensor", 1)), tuple(layout.get("gamma_spread", (0.0, 0.0))))

