"""One exploration trial: trial-to-trial variation, the physics loop and the readout."""

from __future__ import annotations

import math
import numbers
import zlib
from dataclasses import asdict, dataclass, field, fields

import mujoco
import numpy as np

from lava_proprio.errors import did_you_mean
from lava_proprio.sim.hand import HandParams
from lava_proprio.sim.protocol import Protocol, Timeline
from lava_proprio.sim.scene import Scene
from lava_proprio.sim.sensor import StretchSensorModel


@dataclass(frozen=True)
class Variation:
    """Trial-to-trial spread of a real rig (standard deviations; placement is clipped).

    The defaults are a robot-driven rig's: the exploration follows its script to within
    a few percent. ``timing`` and ``delay_s`` make the pace vary as a hand moved by a
    person does (``lava-proprio simulate --variation timing=0.1 --variation delay_s=0.5``;
    docs/simulator.md, "Trial-to-trial variation"). :func:`make_variation` checks a set of
    values and names the one at fault.
    """

    placement_m: float = 0.004       # x, y of the object, clipped to +-1 cm
    placement_max_m: float = 0.010
    yaw_deg: float = 2.0             # about the vertical, clipped to +-5 deg
    yaw_max_deg: float = 5.0
    mass: float = 0.03               # relative
    friction: float = 0.05           # relative
    timing: float = 0.02             # relative, per phase
    timing_max: float = 0.10         # each phase's scale clipped to 1 +- this (below 1)
    delay_s: float = 0.03            # uniform start delay of the grasp command


def make_variation(values=None) -> Variation:
    """A :class:`Variation` from ``values``: None (the defaults), a Variation, or a mapping
    of field names to numbers that replace the defaults.

    Raises
    ------
    ValueError
        naming an unknown field (and listing the known ones), a value that is not a
        finite number >= 0, or a ``timing_max`` of 1 or more (a phase would last no time).
    """
    if values is None:
        return Variation()
    if isinstance(values, Variation):
        values = asdict(values)
    names = [f.name for f in fields(Variation)]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ValueError(f"unknown variation field(s) {', '.join(map(repr, unknown))}"
                         f"{did_you_mean(unknown[0], names)}; "
                         f"the fields are {', '.join(names)}")
    checked = {}
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
                or value < 0:
            raise ValueError(f"variation {name} must be a finite number >= 0, got {value!r}")
        checked[name] = float(value)
    if checked.get("timing_max", 0.0) >= 1.0:
        raise ValueError(f"variation timing_max must be below 1 (a phase's scale is clipped to "
                         f"1 +- timing_max), got {checked['timing_max']!r}")
    return Variation(**checked)


@dataclass
class TrialResult:
    """Readings and the ground truth of one trial.

    ``readings`` (4, samples) float32 is what the dataset stores. The physics-rate
    arrays (``t``, ``stretch`` in metres, ``joints`` in rad, ``object_pos``,
    ``wrist_pos``, ``motor_force``) are kept for tests and figures.
    """

    readings: np.ndarray
    t: np.ndarray
    stretch: np.ndarray
    joints: np.ndarray
    object_pos: np.ndarray
    wrist_pos: np.ndarray
    motor_force: np.ndarray
    boundaries: dict
    warnings: int
    finite: bool
    settings: dict = field(default_factory=dict)
    #: MuJoCo's warning counters of this trial by kind (``mjtWarning`` name -> count)
    warning_kinds: dict = field(default_factory=dict)
    #: fastest speed of the object (m/s, from its positions) and the time it occurred
    max_object_speed: float = 0.0
    max_object_speed_t: float = float("nan")
    #: time the put-down's guarded move stopped at the object's contact with its support
    #: (nan: it did not, the wrist went down to the pick-up height)
    put_down_contact_t: float = float("nan")

    @property
    def instabilities(self) -> list[str]:
        """Why this trial is not physically trustworthy (empty when it is).

        MuJoCo counts a diverged step as a warning (``BADQACC``) and then silently
        resets the state and carries on, so a trial can end with finite numbers
        after an instability; an object faster than any the protocol can produce
        (``MAX_OBJECT_SPEED``) is caught as well, since energy injected by a
        contact can fling an object without tripping MuJoCo's threshold.
        """
        out = []
        if self.warnings:
            kinds = ", ".join(f"{k} x{n}" for k, n in self.warning_kinds.items()) or str(self.warnings)
            out.append(f"{self.warnings} MuJoCo warning(s) ({kinds})")
        if not self.finite:
            out.append("non-finite state or sensor values")
        if not self.max_object_speed <= MAX_OBJECT_SPEED:
            out.append(f"object speed {self.max_object_speed:.3g} m/s at t = {self.max_object_speed_t:.3f} s "
                       f"(> {MAX_OBJECT_SPEED} m/s)")
        return out


#: No motion of the protocol moves the object faster than about 1 m/s, and an object
#: dropped from the lifted hand reaches about 3 m/s on the floor; faster is an
#: instability (energy created by a contact), not physics.
MAX_OBJECT_SPEED = 5.0

#: Seconds simulated after the hand has opened in a ``full`` trial: the fingers
#: are still swinging open and the released object settles or falls (an object
#: squeezed by the old put-down was flung away 0.6 s after the opening).
AFTER_OPEN_S = 1.0


def simulation_rng(seed: int, object_name: str, trial: int) -> np.random.Generator:
    """The generator of one trial, a function of (seed, object name, trial) only.

    Workers and the order trials run in therefore do not change results, and adding
    an object to the table leaves the others' trials as they were.
    """
    key = zlib.crc32(object_name.encode("utf-8"))
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(key, int(trial))))


def _quat_y(angle):
    angle = np.asarray(angle, float)
    z = np.zeros_like(angle)
    return np.stack([np.cos(angle / 2), z, np.sin(angle / 2), z], -1)


def wrist_pose(scene: Scene, timeline: Timeline, t):
    """Mocap position (T, 3) and orientation (T, 4) of the wrist at times ``t``.

    With ``turn_axis='y'`` (the default) the hand turns palm up about the axis across the
    palm through the grasp centre, fingertips going up first (``roll`` = -pi), so that
    while the palm is vertical the object rests on the thumb and the palm rather than
    hanging from the fingertips; ``'x'`` turns it about the forearm axis.
    """
    t = np.asarray(t, float)
    a = timeline.roll(t)
    off = scene.wrist_offset
    if timeline.p.turn_axis == "x":
        rotated = np.stack([off[0] * np.ones_like(a),
                            off[1] * np.cos(a) - off[2] * np.sin(a),
                            off[1] * np.sin(a) + off[2] * np.cos(a)], -1)
        z = np.zeros_like(a)
        quat = np.stack([np.cos(a / 2), np.sin(a / 2), z, z], -1)
    else:
        rotated = np.stack([off[0] * np.cos(a) + off[2] * np.sin(a),
                            off[1] * np.ones_like(a),
                            -off[0] * np.sin(a) + off[2] * np.cos(a)], -1)
        quat = _quat_y(a)
    pos = scene.object_pos + rotated + timeline.height(t)[:, None] * np.array([0.0, 0.0, 1.0])
    return pos, quat


class TrialRunner:
    """Runs trials of one compiled scene (keeps one MjData; not thread safe)."""

    def __init__(self, scene: Scene, protocol: Protocol = Protocol(), hand: HandParams = HandParams(),
                 sensor: StretchSensorModel = StretchSensorModel(), variation: Variation = Variation()):
        self.scene, self.protocol, self.hand = scene, protocol, hand
        self.sensor, self.variation = sensor, variation
        m = scene.model
        self.data = mujoco.MjData(m)
        self.nominal_mass = m.body_mass.copy()
        self.nominal_inertia = m.body_inertia.copy()
        self.nominal_friction = m.geom_friction.copy()
        # rest length of every stretch sensor: the open hand
        mujoco.mj_resetData(m, self.data)
        mujoco.mj_forward(m, self.data)
        self.rest = self.data.sensordata[scene.sensors].copy()

    def _vary(self, rng):
        s, m, v = self.scene, self.scene.model, self.variation
        m.body_mass[:] = self.nominal_mass
        m.body_inertia[:] = self.nominal_inertia
        m.geom_friction[:] = self.nominal_friction
        dx, dy = np.clip(v.placement_m * rng.standard_normal(2), -v.placement_max_m, v.placement_max_m)
        yaw = np.deg2rad(np.clip(v.yaw_deg * rng.standard_normal(), -v.yaw_max_deg, v.yaw_max_deg))
        mass = float(np.clip(1.0 + v.mass * rng.standard_normal(), 0.85, 1.15))
        fric = float(np.clip(1.0 + v.friction * rng.standard_normal(), 0.8, 1.2))
        if s.object_body >= 0:
            m.body_mass[s.object_body] *= mass
            m.body_inertia[s.object_body] *= mass
            m.geom_friction[s.object_geoms, 0] *= fric
        return {"dx": float(dx), "dy": float(dy), "yaw": float(yaw), "mass_scale": mass, "friction_scale": fric}

    def run(self, rng: np.random.Generator, full: bool = False, settle_s: float = 0.1,
            callback=None, after_open_s: float = AFTER_OPEN_S, guarded_put_down: bool = True) -> TrialResult:
        """Simulate one trial.

        Without ``full`` the physics stops at the end of the recording window
        (``record_s``); with ``full`` it runs the whole exploration, restore, put
        down and open included, and ``after_open_s`` more. Both give the same
        readings: nothing after the recording window draws randomness.

        The put-down is a guarded move, as a robot arm puts an object down: the wrist
        descends until the object touches its support (cup, stand or floor) and holds
        that height while the hand opens. Driving the kinematic wrist down to the
        pick-up height instead squeezed an object that had shifted in the grasp
        between the hand and the stand, and the opening fingers then flung it away
        (tomato soup can, seed 0, trial 21: 6 m/s, then a diverged step);
        ``guarded_put_down=False`` restores that old motion (kept for the regression test).

        ``callback(t, data)``, if given, is called after every physics step (for rendering).
        """
        s, m, d, p = self.scene, self.scene.model, self.data, self.protocol
        var = self._vary(rng)
        proto = p.jittered(rng, self.variation.timing, self.variation.delay_s, self.variation.timing_max)
        timeline = Timeline(proto)
        mujoco.mj_resetData(m, d)
        if s.object_qpos >= 0:
            q = s.object_qpos
            d.qpos[q:q + 3] = s.object_pos + [var["dx"], var["dy"], 0.0]
            yaw = np.array([np.cos(var["yaw"] / 2), 0, 0, np.sin(var["yaw"] / 2)])
            quat = np.empty(4)
            mujoco.mju_mulQuat(quat, yaw, s.object_quat)
            d.qpos[q + 3:q + 7] = quat
        dt = m.opt.timestep
        end = max(proto.total_s + float(after_open_s), p.record_s) if full else p.record_s
        n_settle = int(round(settle_s / dt))
        n = int(np.ceil(end / dt))
        t = np.arange(-n_settle, n) * dt
        ctrl = timeline.motor(t) * self.hand.full_closure
        # the glove's grip builds up only beyond the light grasp's squeeze
        lvl = proto.light_level
        grip = np.clip((timeline.motor(t) - lvl) / max(1.0 - lvl, 1e-6), 0.0, 1.0)
        pos, quat = wrist_pose(s, timeline, t)
        steps = len(t)
        stretch = np.empty((steps, len(s.sensors)))
        joints = np.empty((steps, len(s.finger_joints)))
        obj = np.full((steps, 3), np.nan)
        force = np.empty(steps)
        sens, fj, qo = s.sensors, s.finger_joints, s.object_qpos
        mocap = s.mocap
        d.mocap_pos[mocap] = pos[0]
        d.mocap_quat[mocap] = quat[0]
        mujoco.mj_forward(m, d)
        # guarded put-down: from the start of the put-down until the object meets its support
        k_guard = steps
        if qo >= 0 and guarded_put_down:
            k_guard = int(np.searchsorted(t, proto.boundaries()["put_down"][0]))
        support = s.support_geoms
        contact_t = float("nan")
        for k in range(steps):
            if k >= k_guard and d.ncon:
                c = d.contact
                hit = ((np.isin(c.geom1, support) & np.isin(c.geom2, s.object_geoms))
                       | (np.isin(c.geom2, support) & np.isin(c.geom1, s.object_geoms)))
                if hit.any():
                    pos[k:, 2] = np.maximum(pos[k:, 2], d.mocap_pos[mocap][2])
                    contact_t, k_guard = float(t[k]), steps
            d.ctrl[0] = ctrl[k]
            d.ctrl[1:] = grip[k]
            d.mocap_pos[mocap] = pos[k]
            d.mocap_quat[mocap] = quat[k]
            mujoco.mj_step(m, d)
            stretch[k] = d.sensordata[sens]
            joints[k] = d.qpos[fj]
            force[k] = d.actuator_force[0]
            if qo >= 0:
                obj[k] = d.qpos[qo:qo + 3]
            if callback is not None:
                callback(t[k] + dt, d)
        kinds = {mujoco.mjtWarning(i).name.replace("mjWARN_", ""): int(w.number)
                 for i, w in enumerate(d.warning) if w.number}
        warnings = int(sum(kinds.values()))
        finite = bool(np.isfinite(d.qpos).all() and np.isfinite(stretch).all())
        if qo >= 0 and steps > 1:
            speed = np.linalg.norm(np.diff(obj, axis=0), axis=1) / dt
            i_fast = int(np.nanargmax(speed)) if np.isfinite(speed).any() else 0
            v_max, v_t = float(speed[i_fast]), float(t[i_fast + 1] + dt)
        else:
            v_max, v_t = 0.0, float("nan")
        # the state after step k belongs to time t[k] + dt; the readout samples at 350 Hz
        t_state = t + dt
        fs = p.sample_rate_hz
        ts = np.arange(p.n_samples) / fs
        true = np.stack([np.interp(ts, t_state, stretch[:, c]) for c in range(stretch.shape[1])])
        readings = self.sensor.apply(true, self.rest, fs, rng)
        keep = t_state >= 0
        return TrialResult(readings=readings, t=t_state[keep], stretch=stretch[keep].T,
                           joints=joints[keep].T, object_pos=obj[keep], wrist_pos=pos[keep],
                           motor_force=force[keep], boundaries=proto.boundaries(),
                           warnings=warnings, finite=finite, settings=var, warning_kinds=kinds,
                           max_object_speed=v_max, max_object_speed_t=v_t, put_down_contact_t=contact_t)
