"""The active exploration of the paper as a timeline of wrist poses and motor commands.

Phases (nominal durations, seconds): light grasp, hold, release, strong grasp, hold,
lift, rotate palm up, weigh (up and down twice), a 100 ms tail that ends the
recording, then restore (rotate back), put down and open, which are simulated but
not recorded. The recording starts with the grasp command.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

PHASES = ("light_grasp", "light_hold", "release", "strong_grasp", "strong_hold", "lift",
          "rotate", "weigh", "tail", "restore", "put_down", "open")
#: The recording ends with the tail (100 ms after the weighing).
RECORDED = PHASES[: PHASES.index("tail") + 1]


@dataclass(frozen=True)
class Protocol:
    """Durations and amplitudes of the exploration.

    ``light_level`` and ``strong_level`` are motor targets as fractions of the tendon
    travel of the fully closed free hand (the strong grasp asks for more than any object
    lets the fingers reach, so the motor ends at its force limit, as a position-controlled
    SoftHand with a current limit does).
    """

    durations: dict = field(default_factory=lambda: {
        "light_grasp": 0.50, "light_hold": 0.40, "release": 0.40, "strong_grasp": 0.60,
        "strong_hold": 0.40, "lift": 0.70, "rotate": 0.90, "weigh": 2.00, "tail": 0.10,
        "restore": 0.90, "put_down": 0.70, "open": 0.50})
    light_level: float = 0.75
    strong_level: float = 1.10
    lift_height: float = 0.10       # m
    weigh_amplitude: float = 0.04   # m, peak-to-peak of each up-and-down
    weigh_cycles: int = 2
    roll: float = -np.pi  # palm down -> palm up
    turn_axis: str = "y"            # y: across the palm (fingertips up first); x: about the forearm
    record_s: float = 6.0           # recording window from the grasp command
    sample_rate_hz: float = 350.0

    def jittered(self, rng: np.random.Generator, spread: float = 0.02, delay_s: float = 0.03,
                 max_scale: float = 0.1) -> "Protocol":
        """A copy with every phase scaled by 1 + N(0, spread), clipped to 1 +- max_scale, and
        the first delayed by U(0, delay_s).

        The recording window stays ``record_s`` long, so the weighing ends a little
        earlier or later within it, as trials of a real rig do.
        """
        lo, hi = 1.0 - float(max_scale), 1.0 + float(max_scale)
        d = {k: float(v) * float(np.clip(1.0 + spread * rng.standard_normal(), lo, hi))
             for k, v in self.durations.items()}
        d = {"delay": float(rng.uniform(0.0, delay_s)), **d}
        return replace(self, durations=d)

    def boundaries(self) -> dict[str, tuple[float, float]]:
        """Start and end time of every phase (seconds from the grasp command)."""
        t, out = 0.0, {}
        for name in ("delay",) + PHASES:
            dur = self.durations.get(name, 0.0)
            out[name] = (t, t + dur)
            t += dur
        return out

    @property
    def total_s(self) -> float:
        return self.boundaries()["open"][1]

    @property
    def n_samples(self) -> int:
        return int(round(self.record_s * self.sample_rate_hz))


def _smooth(u):
    """Minimum-jerk ramp 0 -> 1 on u in [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


class Timeline:
    """Vectorised motor command, lift height and roll of a protocol over time."""

    def __init__(self, protocol: Protocol):
        self.p = protocol
        self.b = protocol.boundaries()

    def _ramp(self, t, phase):
        s, e = self.b[phase]
        return _smooth((np.asarray(t) - s) / max(e - s, 1e-9))

    def motor(self, t):
        """Motor target as a fraction of full closure."""
        p = self.p
        light = p.light_level * (self._ramp(t, "light_grasp") - self._ramp(t, "release"))
        strong = p.strong_level * (self._ramp(t, "strong_grasp") - self._ramp(t, "open"))
        return light + strong

    def height(self, t):
        """Lift of the grasp centre above its start (m)."""
        p = self.p
        t = np.asarray(t, float)
        z = p.lift_height * (self._ramp(t, "lift") - self._ramp(t, "put_down"))
        s, e = self.b["weigh"]
        u = np.clip((t - s) / max(e - s, 1e-9), 0.0, 1.0)
        z = z + 0.5 * p.weigh_amplitude * (1.0 - np.cos(2.0 * np.pi * p.weigh_cycles * u))
        return z

    def roll(self, t):
        """Rotation of the hand: 0 palm down, pi palm up."""
        return self.p.roll * (self._ramp(t, "rotate") - self._ramp(t, "restore"))
