"""MJCF model of a QB-SoftHand-like underactuated hand, generated from parameters.

The hand is a kinematic (mocap) palm carrying five elastic fingers. One motor pulls
one tendon (a fixed tendon summing every flexion joint, weighted by its pulley
radius): a finger stopped by the object stays while the others keep closing, the
adaptive synergy of the SoftHand. Four spatial tendons over dorsal sites of thumb,
index, middle and ring finger stand for the stretch sensors; their lengths are
read with ``tendonpos`` sensors.

Frame of the hand (palm down, the pose at the start of a grasp): x along the
fingers, y across the palm (thumb at -y), z out of the back of the hand.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Fingers carrying a stretch sensor, in channel order.
SENSOR_FINGERS = ("thumb", "index", "middle", "ring")
#: Every finger, thumb first.
FINGERS = ("thumb", "index", "middle", "ring", "little")
JOINTS_PER_FINGER = 3


@dataclass(frozen=True)
class HandParams:
    """Geometry, elasticity and actuation of the simulated hand (SI units).

    Sizes follow a human-sized hand like the QB SoftHand (palm about 100 x 85 mm,
    fingers 90 to 125 mm). Joint stiffnesses and the tendon's pulley radius are
    chosen so that the free hand closes fully at about 45 N of tendon force, well
    inside the motor's force limit.
    """

    palm_half: tuple = (0.05, 0.0425, 0.0125)   # box half sizes, x from the wrist
    finger_radius: float = 0.0085
    # (proximal, middle, distal) phalanx lengths
    finger_lengths: dict = field(default_factory=lambda: {
        "thumb": (0.050, 0.040, 0.035),
        "index": (0.048, 0.030, 0.025),
        "middle": (0.052, 0.033, 0.026),
        "ring": (0.049, 0.031, 0.025),
        "little": (0.040, 0.025, 0.022),
    })
    finger_y: dict = field(default_factory=lambda: {
        "index": -0.028, "middle": -0.009, "ring": 0.010, "little": 0.029})
    finger_range: tuple = (1.57, 1.57, 1.40)     # flexion limits (rad) per joint
    thumb_range: tuple = (1.30, 1.20, 1.20)
    # N m / rad, (MCP, PIP, DIP): the proximal joint is the most compliant, so a finger
    # first swings in as a whole and then curls around what it meets (enveloping grasp)
    stiffness: tuple = (0.15, 0.22, 0.25)
    thumb_stiffness: tuple = (0.18, 0.25, 0.25)
    damping: float = 0.004                       # N m s / rad per joint
    # dry friction per joint (N m): the tendon's friction in its sheaths, which lets the
    # real hand hold a configuration against small external loads
    frictionloss: float = 0.02
    armature: float = 2e-5                       # kg m^2, rotor-like inertia, keeps steps stable
    pulley_radius: float = 0.008                 # m, tendon coefficient of every finger joint
    thumb_pulley_radius: float = 0.012           # m, the thumb's (it opposes four fingers)
    thumb_y: float = -0.008                      # opposes index and middle finger
    thumb_open_deg: float = 20.0                 # open thumb, back from the vertical
    # The thumb's springs are preloaded against its open stop (rad of spring travel), so
    # the fingers close first and the thumb follows once the tendon pulls harder.
    thumb_preload: float = 0.15
    motor_kp: float = 6000.0                     # N / m of tendon length error
    motor_force: float = 120.0                    # N, the motor's current limit
    sensor_height: float = 0.0025                # m above the finger surface (sensor thickness)
    pad_stiffness: float = 250.0                 # N / m, the palm's soft pad
    pad_damping: float = 3.0
    hand_friction: float = 1.0                   # the rubber glove
    grip_force: float = 8.0                      # N of adhesion per phalanx at full grasp
    palm_grip_force: float = 10.0                # N of adhesion of the palm pad
    timestep: float = 0.002

    @property
    def full_closure(self) -> float:
        """Tendon length with every joint at its flexion limit (the motor's 'closed')."""
        return (self.pulley_radius * 4 * sum(self.finger_range)
                + self.thumb_pulley_radius * sum(self.thumb_range))


def _fmt(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in np.ravel(values))


def _finger_chain(name: str, lengths, ranges, stiffness, p: HandParams, springref: float = 0.0) -> list[str]:
    """Nested bodies of one finger along local +x, flexing about local +y (toward -z)."""
    r = p.finger_radius
    h = r + p.sensor_height
    seg = ("proximal", "middle", "distal")
    joint = ("mcp", "pip", "dip") if name != "thumb" else ("cmc", "mcp", "ip")
    lines, closes = [], []
    for k in range(3):
        L = lengths[k]
        if k > 0:
            lines.append(f'<body name="{name}_{seg[k]}" pos="{lengths[k - 1]:.6g} 0 0">')
        lines.append(
            f'<joint name="{name}_{joint[k]}" type="hinge" axis="0 1 0" range="0 {ranges[k]:.6g}" '
            f'stiffness="{stiffness[k]:.6g}" springref="{springref:.6g}" damping="{p.damping:.6g}" frictionloss="{p.frictionloss:.6g}" '
            f'armature="{p.armature:.6g}"/>')
        lines.append(
            f'<geom name="{name}_{seg[k]}_geom" class="hand" type="capsule" '
            f'fromto="0 0 0 {L:.6g} 0 0" size="{r:.6g}" mass="{0.012 if k == 0 else 0.007:.6g}"/>')
        lines.append(f'<site name="{name}_{seg[k]}_dorsal_a" pos="{0.2 * L:.6g} 0 {h:.6g}"/>')
        lines.append(f'<site name="{name}_{seg[k]}_dorsal_b" pos="{0.9 * L:.6g} 0 {h:.6g}"/>')
        closes.append("</body>")
    # the first <body> is opened by the caller
    return lines + closes[1:]


def hand_xml(p: HandParams) -> tuple[str, str, str, str]:
    """The hand as an MJCF ``<body>`` (mocap) with its tendons, motor and sensors.

    Returns a tuple of XML fragments: (body, tendon, actuator, sensor).
    """
    px, py, pz = p.palm_half
    body = [
        f'<body name="hand" mocap="true">',
        f'<geom name="palm" class="hand" type="box" pos="{px:.6g} 0 0" size="{_fmt(p.palm_half)}"/>',
        # the soft palm pad on a spring: the object's weight and inertia press into it
        f'<body name="palm_pad" pos="{px:.6g} 0 {-pz:.6g}">',
        f'<joint name="palm_pad" type="slide" axis="0 0 1" range="-0.012 0.012" '
        f'stiffness="{p.pad_stiffness:.6g}" damping="{p.pad_damping:.6g}" armature="0.01"/>',
        f'<geom name="palm_pad_geom" class="hand" type="box" pos="0 0 -0.003" '
        f'size="{px * 0.9:.6g} {py * 0.9:.6g} 0.003" mass="0.02"/>',
        '</body>',
    ]
    h = p.finger_radius + p.sensor_height
    for name in FINGERS[1:]:
        y = p.finger_y[name]
        body.append(f'<site name="{name}_anchor" pos="{2 * px - 0.03:.6g} {y:.6g} {pz + p.sensor_height:.6g}"/>')
        body.append(f'<body name="{name}_proximal" pos="{2 * px:.6g} {y:.6g} {-0.004:.6g}">')
        body += _finger_chain(name, p.finger_lengths[name], p.finger_range, p.stiffness, p)
        body.append("</body>")
    # Thumb: below the proximal palm, open pointing down and back (30 deg from vertical),
    # flexing forward toward the fingers; its dorsal side faces away from the palm.
    a = np.deg2rad(p.thumb_open_deg)
    x_axis = (-np.sin(a), 0.0, -np.cos(a))
    y_axis = (0.0, -1.0, 0.0)
    body.append(f'<body name="thumb_proximal" pos="{0.005:.6g} {p.thumb_y:.6g} {-pz - 0.008:.6g}" '
                f'xyaxes="{_fmt(x_axis)} {_fmt(y_axis)}">')
    body.append(f'<site name="thumb_anchor" pos="-0.02 0 {h:.6g}"/>')
    body += _finger_chain("thumb", p.finger_lengths["thumb"], p.thumb_range, p.thumb_stiffness, p,
                          springref=-p.thumb_preload)
    body.append("</body>")
    body.append("</body>")

    tendon = ['<fixed name="synergy">']
    for name in FINGERS:
        joints = ("cmc", "mcp", "ip") if name == "thumb" else ("mcp", "pip", "dip")
        for j in joints:
            r = p.thumb_pulley_radius if name == "thumb" else p.pulley_radius
            tendon.append(f'<joint joint="{name}_{j}" coef="{r:.6g}"/>')
    tendon.append("</fixed>")
    for name in SENSOR_FINGERS:
        tendon.append(f'<spatial name="stretch_{name}" width="0.0015" rgba="0.1 0.3 0.9 1">')
        tendon.append(f'<site site="{name}_anchor"/>')
        for s in ("proximal", "middle", "distal"):
            tendon.append(f'<site site="{name}_{s}_dorsal_a"/>')
            tendon.append(f'<site site="{name}_{s}_dorsal_b"/>')
        tendon.append("</spatial>")

    actuator = [
        f'<position name="motor" tendon="synergy" kp="{p.motor_kp:.6g}" '
        f'ctrlrange="0 {p.full_closure:.6g}" forcerange="0 {p.motor_force:.6g}"/>']
    # The glove's grip: the real silicone fingers deform into area contacts that rigid
    # capsules lack; adhesion on each phalanx, driven with the grasp, stands for it.
    for name in FINGERS:
        for seg in ("proximal", "middle", "distal"):
            actuator.append(f'<adhesion name="grip_{name}_{seg}" body="{name}_{seg}" ctrlrange="0 1" '
                            f'gain="{p.grip_force:.6g}"/>')
    actuator.append(f'<adhesion name="grip_palm" body="palm_pad" ctrlrange="0 1" gain="{p.palm_grip_force:.6g}"/>')
    sensor = [f'<tendonpos name="stretch_{n}" tendon="stretch_{n}"/>' for n in SENSOR_FINGERS]
    sensor.append('<actuatorfrc name="motor_force" actuator="motor"/>')
    return "\n".join(body), "\n".join(tendon), "\n".join(actuator), "\n".join(sensor)
