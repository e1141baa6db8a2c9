"""A scene: the hand over one object resting in an egg cup on a thin stand, compiled to MuJoCo."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from lava_proprio.sim.hand import FINGERS, SENSOR_FINGERS, HandParams, hand_xml
from lava_proprio.sim.objects import ObjectSpec

#: Height of the object's origin above the floor (the stand lifts it off the table so
#: that the fingertips can reach under it, as a hand reaching over a table edge would).
OBJECT_HEIGHT = 0.30
#: The object's far side (toward the fingertips) lies this far beyond the finger base,
#: so that the fingers close over it and the thumb opposes from the palm side.
REACH_BEYOND_FINGER_BASE = 0.005
#: Gap between the palm pad and the object's top at the start of a grasp.
CLEARANCE = 0.003


@dataclass
class Scene:
    """A compiled scene and the ids the simulation needs."""

    model: mujoco.MjModel
    obj: ObjectSpec | None
    wrist_offset: np.ndarray   # wrist position relative to the object origin, hand frame
    object_pos: np.ndarray     # object origin at rest in its cup, world
    object_quat: np.ndarray
    object_body: int           # -1 without an object
    object_qpos: int           # address of the free joint in qpos, -1 without
    object_geoms: np.ndarray
    mocap: int
    sensors: np.ndarray        # sensordata addresses of the four stretch sensors
    finger_joints: np.ndarray  # qpos addresses of the 15 flexion joints (thumb first)
    joint_ranges: np.ndarray   # their upper limits
    support_geoms: np.ndarray  # what the object rests on when put down: floor, stand and cup


def _geom_xml(g: dict, obj: ObjectSpec, k: int) -> str:
    size = " ".join(f"{s:.6g}" for s in g["size"])
    pos = " ".join(f"{s:.6g}" for s in g.get("pos", (0, 0, 0)))
    euler = " ".join(f"{s:.6g}" for s in np.deg2rad(g.get("euler", (0, 0, 0))))
    rgba = " ".join(f"{s:.6g}" for s in g.get("rgba", (0.6, 0.6, 0.6, 1)))
    frac = g.get("mass_fraction", 1.0 / len(obj.geoms))
    return (f'<geom name="object_{k}" class="object" type="{g["type"]}" size="{size}" pos="{pos}" '
            f'euler="{euler}" rgba="{rgba}" mass="{obj.mass * frac:.6g}"/>')


def _cup_xml(z: float, radius: float, n: int = 8) -> str:
    """A ring of capsules (an egg cup) the object rests in; only objects collide with it."""
    out = []
    for k in range(n):
        a0, a1 = 2 * np.pi * k / n, 2 * np.pi * (k + 1) / n
        p0 = (radius * np.cos(a0), radius * np.sin(a0), z)
        p1 = (radius * np.cos(a1), radius * np.sin(a1), z)
        out.append(f'<geom name="cup_{k}" type="capsule" size="0.003" fromto="{_f(p0)} {_f(p1)}" '
                   'rgba="0.55 0.45 0.35 1" contype="0" conaffinity="2" friction="1 0.005 0.0001"/>')
    return "\n  ".join(out)


def _f(v) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def object_extent(obj: ObjectSpec) -> tuple[float, float, float, float]:
    """(bottom_z, top_z, far_x, half_xy) of the object's geometry in its own frame.

    half_xy is the larger horizontal half extent (it sizes the cup).

    The table's ``top_z``/``bottom_z``/``far_x`` override the bounding box.
    """
    xml = ("<mujoco><compiler angle='radian'/><default><default class='object'/></default>"
           "<worldbody>" + "".join(_geom_xml(g, obj, k) for k, g in enumerate(obj.geoms))
           + "</worldbody></mujoco>")
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    lo, hi, far = np.inf, -np.inf, -np.inf
    xy_lo, xy_hi = np.full(2, np.inf), np.full(2, -np.inf)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    for i in range(m.ngeom):
        c, h = m.geom_aabb[i, :3], m.geom_aabb[i, 3:]
        pts = d.geom_xpos[i] + (c + corners * h) @ d.geom_xmat[i].reshape(3, 3).T
        lo, hi = min(lo, pts[:, 2].min()), max(hi, pts[:, 2].max())
        far = max(far, pts[:, 0].max())
        xy_lo, xy_hi = np.minimum(xy_lo, pts[:, :2].min(0)), np.maximum(xy_hi, pts[:, :2].max(0))
    bottom = obj.bottom_z if obj.bottom_z is not None else lo
    top = obj.top_z if obj.top_z is not None else hi
    far = obj.extra.get("far_x", far)
    return float(bottom), float(top), float(far), float(0.5 * (xy_hi - xy_lo).max())


def scene_xml(obj: ObjectSpec | None, hand: HandParams = HandParams()) -> tuple[str, np.ndarray, np.ndarray]:
    """MJCF text of the scene, the wrist offset from the object origin, the object position."""
    body, tendon, actuator, sensor = hand_xml(hand)
    if obj is not None:
        bottom, top, far, half_xy = object_extent(obj)
    else:
        bottom, top, far, half_xy = -0.03, 0.03, 0.03, 0.03
    pz = hand.palm_half[2]
    pad_depth = 0.006
    grasp_x = 2 * hand.palm_half[0] + REACH_BEYOND_FINGER_BASE - far
    wrist_offset = np.array([-grasp_x, 0.0, top + CLEARANCE + pad_depth + pz])
    object_pos = np.array([0.0, 0.0, OBJECT_HEIGHT])
    stand_top = OBJECT_HEIGHT + bottom
    ring = float(np.clip(0.85 * half_xy, 0.012, 0.035))
    objxml = ""
    if obj is not None:
        solref = " ".join(f"{v:.6g}" for v in obj.solref)
        solimp = " ".join(f"{v:.6g}" for v in obj.solimp)
        objxml = (
            f'<body name="object" pos="0 0 {OBJECT_HEIGHT:.6g}">'
            '<freejoint name="object"/>'
            + "".join(_geom_xml(g, obj, k) for k, g in enumerate(obj.geoms))
            + "</body>")
        object_default = (
            f'<default class="object"><geom contype="2" conaffinity="1" condim="4" priority="1" '
            f'friction="{obj.friction:.6g} 0.005 0.0001" solref="{solref}" solimp="{solimp}"/></default>')
    else:
        object_default = '<default class="object"/>'
    wx, wy, wz = object_pos + wrist_offset
    xml = f"""<mujoco model="softhand_{obj.name if obj else 'empty'}">
<compiler angle="radian" autolimits="true"/>
<option timestep="{hand.timestep:.6g}" integrator="implicitfast" cone="elliptic" impratio="10"/>
<visual><global offwidth="640" offheight="480"/><quality shadowsize="1024"/></visual>
<default>
  <default class="hand"><geom contype="1" conaffinity="0" condim="4" friction="{hand.hand_friction:.6g} 0.005 0.0001"
     rgba="0.25 0.25 0.28 1" density="1100"/></default>
  {object_default}
  <site size="0.002" rgba="0.1 0.3 0.9 1"/>
</default>
<asset>
  <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.85 0.85" rgb2="0.75 0.75 0.75" width="256" height="256"/>
  <material name="floor" texture="grid" texrepeat="8 8"/>
</asset>
<worldbody>
  <light pos="0.3 -0.5 1.2" dir="-0.3 0.5 -1" diffuse="0.8 0.8 0.8"/>
  <!-- a drop mat under the rig: rolling friction (2 cm) stops a dropped object within a couple of
       metres; on a frictionless-rolling plane a flung chips can (seed 0, trial 89) rolled 11 m at
       85 rad/s until its contact tripled its energy -->
  <geom name="floor" type="plane" size="1 1 0.01" material="floor" contype="0" conaffinity="2"
        priority="2" condim="6" friction="1 0.005 0.02" solref="0.02 1"/>
  <geom name="stand" type="cylinder" fromto="0 0 0 0 0 {stand_top - 0.012:.6g}" size="0.008"
        rgba="0.55 0.45 0.35 1" contype="0" conaffinity="2"/>
  {_cup_xml(stand_top, ring)}
  {objxml}
  {body.replace('<body name="hand" mocap="true">', f'<body name="hand" mocap="true" pos="{wx:.6g} {wy:.6g} {wz:.6g}">', 1)}
</worldbody>
<tendon>
{tendon}
</tendon>
<actuator>
{actuator}
</actuator>
<sensor>
{sensor}
</sensor>
</mujoco>"""
    return xml, wrist_offset, object_pos


def _settle(model, qadr, mocap, seconds=0.4):
    """Let the object settle into its cup with the hand out of the way."""
    d = mujoco.MjData(model)
    d.mocap_pos[mocap] = [0.0, 0.0, 1.0]
    for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, d)
    return d.qpos[qadr:qadr + 3].copy(), d.qpos[qadr + 3:qadr + 7].copy()


def build_scene(obj: ObjectSpec | None, hand: HandParams = HandParams()) -> Scene:
    """Compile the scene of ``obj`` (None: the empty hand)."""
    xml, wrist_offset, object_pos = scene_xml(obj, hand)
    model = mujoco.MjModel.from_xml_string(xml)
    if obj is not None:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
        jnt = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "object")
        qadr = int(model.jnt_qposadr[jnt])
        geoms = np.flatnonzero(model.geom_bodyid == body)
    else:
        body, qadr, geoms = -1, -1, np.zeros(0, int)
    names = []
    for f in FINGERS:
        names += [f"{f}_{j}" for j in (("cmc", "mcp", "ip") if f == "thumb" else ("mcp", "pip", "dip"))]
    jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    sensors = [model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"stretch_{f}")]
               for f in SENSOR_FINGERS]
    hand_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hand")
    if obj is not None:
        object_pos, object_quat = _settle(model, qadr, int(model.body_mocapid[hand_body]))
    else:
        object_quat = np.array([1.0, 0, 0, 0])
    return Scene(object_quat=object_quat, model=model, obj=obj, wrist_offset=wrist_offset, object_pos=object_pos,
                 object_body=body, object_qpos=qadr, object_geoms=geoms,
                 mocap=int(model.body_mocapid[hand_body]), sensors=np.array(sensors),
                 finger_joints=np.array([model.jnt_qposadr[j] for j in jids]),
                 joint_ranges=np.array([model.jnt_range[j, 1] for j in jids]),
                 support_geoms=np.array([i for i in range(model.ngeom)
                                         if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "")
                                         .startswith(("floor", "stand", "cup_"))]))
