"""The object table: YCB objects as data (``objects.json``), loaded and validated."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from lava_proprio.errors import did_you_mean

GEOM_TYPES = {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3, "ellipsoid": 3}


@dataclass(frozen=True)
class ObjectSpec:
    """One object as presented to the hand.

    Attributes
    ----------
    name : label of the object in the dataset.
    mass : kg. friction : sliding friction against the glove.
    solref, solimp : MuJoCo contact parameters of its contact class.
    geoms : list of dicts (type, size, pos, euler in degrees, rgba, mass_fraction).
    top_z, bottom_z : height of its top under the palm and of its support, or None for
        the bounding box.
    """

    name: str
    mass: float
    friction: float
    contact: str
    solref: tuple
    solimp: tuple
    geoms: tuple
    ycb_id: str = ""
    published: str = ""
    top_z: float | None = None
    bottom_z: float | None = None
    extra: dict = field(default_factory=dict, compare=False)


def default_table_path() -> Path:
    return Path(str(resources.files("lava_proprio.sim").joinpath("objects.json")))


def _fail(path, where, msg):
    raise ValueError(f"{path}: {where}: {msg}")


def load_object_table(path=None) -> dict[str, ObjectSpec]:
    """Read and validate an object table; returns ``{name: ObjectSpec}`` in file order.

    Raises ValueError naming the file and the entry at fault.
    """
    path = Path(path) if path is not None else default_table_path()
    try:
        table = json.loads(Path(path).read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON: {exc}") from None
    classes = table.get("contact_classes", {})
    objects = table.get("objects")
    if not isinstance(objects, list) or not objects:
        _fail(path, "objects", "needs a non-empty list")
    out: dict[str, ObjectSpec] = {}
    for i, entry in enumerate(objects):
        where = f"objects[{i}] ({entry.get('name', '?')})"
        for key in ("name", "mass", "geoms", "contact"):
            if key not in entry:
                _fail(path, where, f"missing '{key}'")
        name = entry["name"]
        if name in out:
            _fail(path, where, "duplicate name")
        if not (isinstance(entry["mass"], (int, float)) and entry["mass"] > 0):
            _fail(path, where, f"mass must be > 0 kg, got {entry['mass']!r}")
        if entry["contact"] not in classes:
            _fail(path, where, f"unknown contact class {entry['contact']!r} (known: {sorted(classes)})")
        geoms = entry["geoms"]
        if not isinstance(geoms, list) or not geoms:
            _fail(path, where, "geoms must be a non-empty list")
        for j, g in enumerate(geoms):
            kind = g.get("type")
            if kind not in GEOM_TYPES:
                _fail(path, f"{where} geoms[{j}]", f"type must be one of {sorted(GEOM_TYPES)}, got {kind!r}")
            size = g.get("size", [])
            if len(size) != GEOM_TYPES[kind] or any(s <= 0 for s in size):
                _fail(path, f"{where} geoms[{j}]", f"{kind} needs {GEOM_TYPES[kind]} positive sizes, got {size}")
        fractions = [g.get("mass_fraction") for g in geoms]
        if any(f is not None for f in fractions) and (None in fractions or abs(sum(fractions) - 1) > 1e-6):
            _fail(path, where, "mass_fraction must be given for every geom and sum to 1")
        cls = classes[entry["contact"]]
        out[name] = ObjectSpec(
            name=name, mass=float(entry["mass"]), friction=float(entry.get("friction", 0.8)),
            contact=entry["contact"], solref=tuple(cls["solref"]), solimp=tuple(cls["solimp"]),
            geoms=tuple(geoms), ycb_id=str(entry.get("ycb_id", "")),
            published=str(entry.get("published", "")),
            top_z=entry.get("top_z"), bottom_z=entry.get("bottom_z"),
            extra={k: entry[k] for k in ("far_x",) if k in entry})
    return out


def select_objects(table: dict[str, ObjectSpec], names=None) -> list[ObjectSpec]:
    """The objects named (in the order given), or the whole table."""
    if names is None:
        return list(table.values())
    unknown = [n for n in names if n not in table]
    if unknown:
        hints = "".join(did_you_mean(n, table) for n in unknown[:1])
        raise ValueError(f"unknown object(s) {unknown}{hints}; the table has {list(table)}")
    return [table[n] for n in names]
