"""The netx file format: one module reads and writes it.

The file is lava-dl's netx HDF5 layout (group ``layer/<i>`` per block, written
by each block's own ``export_hdf5``), so ``lava.lib.dl.netx.hdf5.Network``
loads it unchanged: the RF-IZ layer becomes a ``ComplexDense`` block, the CUBA
layers ``Dense`` blocks. Layers are read here through netx's own
``lava.lib.dl.netx.utils.NetDict``, i.e. exactly as netx reads them.
Everything a graph builder needs beyond the network lives in a
``lava_proprio`` group that netx never reads:

* attribute ``info`` (JSON): format/version, model class, channel layout,
  channel and class names, sample rate, encoder settings (seed, gammas,
  spindle parameters), trial duration, provenance (run dir, repeat, dataset),
  the early-decision margin calibrated on the training trials and the
  model's decision horizon (``decision``);
* dataset ``calibration`` (C, 2): the min/max reading per sensor channel the
  encoder normalises with.

Axonal delays: lava-dl writes a block's (per-neuron, output) delays into the
block's own group, where netx would read them as delays of that layer's inputs.
:func:`write_netx` moves them to the receiving layer as an (out, in) matrix of
synaptic delays (column ``i``: sending neuron ``i``'s delay), which netx builds
as trained; :func:`load_layers` reads them back as ``LayerSpec.input_delay``.

The RF-decay round trip: netx (lava-dl 0.6.0) does not pass an RF-IZ layer's
integer ``sinDecay`` / ``cosDecay`` to ``lava.proc.rf_iz.RF_IZ``: it converts
them to a period and a decay (``slayer.neuron.rf.neuron_params``) and the
process converts those back with ``np.int32((1 - alpha) * sin(2 pi / period) *
4096)``, which *truncates*. The float round trip lands just below the integer
for many values (e.g. cosDecay 3247 -> 3246.9999999999995 -> 3246 for period
10, decay 0.02). :func:`write_netx` therefore stores the decays nudged by 1e-6
where the round trip would truncate (:func:`rf_decay_roundtrip` tells), and
:func:`lava_proprio.deploy.netx.load_network` also writes the exact integers
back into netx's RF_IZ processes (docs/deploy.md).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lava_proprio.atomic import replace_file
from lava_proprio.data.format import channel_name
from lava_proprio.errors import InputError
from lava_proprio.deploy.fixed_point import LayerSpec

META_GROUP = "lava_proprio"
META_FORMAT = "lava-proprio-netx"
META_VERSION = 1


@dataclass
class ModelInfo:
    """What an exported model file records besides the network."""

    n_inputs: int
    n_classes: int
    class_names: list[str]
    channel_names: list[str]
    layer_kinds: list[str]
    sample_rate_hz: float | None = None
    calibration: np.ndarray | None = None
    encoder: dict = field(default_factory=dict)
    trial_ms: int | None = None
    model_class: str = ""
    provenance: dict = field(default_factory=dict)
    #: The decision rule: the early-decision calibration (:func:`lava_proprio.models.decision.calibrate_margin`'s
    #: dict: ``margin`` and the training figures it was chosen on) and the model's decision
    #: ``horizon`` (steps; None or absent: the whole trial); empty if none was recorded.
    decision: dict = field(default_factory=dict)
    #: The network's elapsed-time afferents (:meth:`TimeCells.to_dict`), appended after the
    #: spindle channels by the encoder; empty if the network has none.
    time_cells: dict = field(default_factory=dict)

    @property
    def clock(self):
        """The :class:`~lava_proprio.time_cells.TimeCells` the network reads, or None."""
        from lava_proprio.time_cells import TimeCells

        return TimeCells.from_dict(self.time_cells)

    @property
    def n_afferents(self) -> int:
        """Spindle channels of the input (``n_inputs`` less the time cells)."""
        return self.n_inputs - (int(self.time_cells["n_cells"]) if self.time_cells else 0)

    @property
    def layout(self) -> dict:
        """The input channel layout: the one the training spikes were encoded with
        (``encoder["layout"]``, :class:`~lava_proprio.encoding.Population`), or one
        spindle per sensor (2 channels each) where none was recorded."""
        from lava_proprio.encoding.population import Population

        recorded = (self.encoder or {}).get("layout")
        return dict(recorded) if recorded else Population(1).layout(self.n_afferents // 2)

    @property
    def n_sensors(self) -> int:
        """Sensor channels the network's inputs come from (``layout``)."""
        return int(self.layout["n_sensors"])

    def check_layout(self, path=None) -> None:
        """ValueError unless the layout and the time cells make ``n_inputs`` channels."""
        try:
            self.clock
        except (ValueError, TypeError) as e:
            raise ValueError(f"{path or 'model'}: bad time_cells {self.time_cells!r}: {e}") from None
        lay = self.layout
        if int(lay["channels"]) != self.n_afferents:
            clock = f" and {self.n_inputs - self.n_afferents} time cells" if self.time_cells else ""
            raise ValueError(f"{path or 'model'}: the network has {self.n_inputs} inputs, but the channel layout "
                             f"({lay['n_sensors']} sensors x {lay['afferents_per_sensor']} spindles x 2 "
                             f"afferents) has {lay['channels']}{clock}")

    @property
    def early_margin(self) -> int | None:
        """The calibrated early-decision margin; None: no early decisions (none qualified, or uncalibrated)."""
        m = self.decision.get("margin")
        return None if m is None else int(m)

    @property
    def decision_horizon(self) -> int | None:
        """Steps of a trial the decision counts (the model's ``decision_horizon``); None: all."""
        h = self.decision.get("horizon")
        return None if h is None else int(h)

    def to_json(self) -> str:
        return json.dumps(
            {
                "format": META_FORMAT,
                "version": META_VERSION,
                "n_inputs": self.n_inputs,
                "n_classes": self.n_classes,
                "class_names": list(self.class_names),
                "channel_names": list(self.channel_names),
                "channel_layout": self.layout,
                "layer_kinds": list(self.layer_kinds),
                "sample_rate_hz": self.sample_rate_hz,
                "encoder": self.encoder,
                "trial_ms": self.trial_ms,
                "model_class": self.model_class,
                "provenance": self.provenance,
                "decision": self.decision,
                "time_cells": self.time_cells,
            }
        )


@dataclass
class NetxFile:
    """A netx file read once: its path, deployment metadata and integer layers."""

    path: Path
    info: ModelInfo
    layers: list[LayerSpec]


#: Added to RF-IZ ``sinDecay``/``cosDecay`` so netx's float round trip cannot
#: truncate them to the integer below (docs/deploy.md); far below 0.5, so any
#: reader that rounds or truncates still gets the trained integer.
RF_DECAY_NUDGE = 1e-6


def rf_decay_roundtrip(sin_decay, cos_decay) -> tuple:
    """The (sin, cos) decays netx's RF_IZ process ends up with for the stored values.

    Scalars give a pair of ints; arrays (elementwise, e.g. a whole grid of pairs) a pair of
    int32 arrays.
    """
    from lava.lib.dl.slayer.neuron.rf import neuron_params

    p = neuron_params({"sinDecay": sin_decay, "cosDecay": cos_decay, "vThMant": 64})
    s = (1 - p["decay"]) * np.sin(np.pi * 2 / p["period"])
    c = (1 - p["decay"]) * np.cos(np.pi * 2 / p["period"])
    s, c = np.int32(s * (1 << 12)), np.int32(c * (1 << 12))
    if np.ndim(s) == 0:
        return int(s), int(c)
    return s, c


def write_netx(out, blocks, kinds, info: ModelInfo, netx_exact_rf: bool = True) -> Path:
    """Write slayer blocks and ``info`` as a netx file, atomically (see the module docstring)."""
    import h5py
    import torch

    def fill(tmp):
        with h5py.File(tmp, "w") as h, torch.no_grad():
            layer = h.create_group("layer")
            carried = None  # the previous block's output delays, which this layer's synapses carry
            for i, b in enumerate(blocks):
                g = layer.create_group(f"{i}")
                b.export_hdf5(g)
                if netx_exact_rf and kinds[i] == "rf_iz":
                    _nudge_rf_decays(g["neuron"])
                own = None
                if "delay" in g:  # lava-dl writes a block's output delays into its own group
                    own = np.asarray(g["delay"][()]).astype(np.int64)
                    del g["delay"]
                if carried is not None:
                    n_out = int(b.synapse.out_channels)
                    g.create_dataset("delay", data=np.repeat(carried[None, :], n_out, axis=0))
                carried = own
            if carried is not None:
                raise ValueError("the output layer's axonal delays have no layer to carry them")
            meta = h.create_group(META_GROUP)
            meta.attrs["info"] = info.to_json()
            if info.calibration is not None:
                meta.create_dataset("calibration", data=np.asarray(info.calibration, np.float64))

    return replace_file(out, fill)


def _nudge_rf_decays(neuron) -> None:
    sin, cos = int(neuron["sinDecay"][()]), int(neuron["cosDecay"][()])
    if rf_decay_roundtrip(sin, cos) == (sin, cos):
        return  # netx already gets these right: keep lava-dl's integers
    for key, value in (("sinDecay", sin), ("cosDecay", cos)):
        del neuron[key]
        neuron.create_dataset(key, data=np.float64(value + RF_DECAY_NUDGE))
    if rf_decay_roundtrip(neuron["sinDecay"][()], neuron["cosDecay"][()]) != (sin, cos):
        raise AssertionError(f"RF decays {sin}, {cos}: the netx round trip is still off")


def _open(path):
    import h5py

    path = Path(path)
    if path.is_dir():  # a RUN_DIR, most likely: name the models exported into it
        nets = sorted(str(p) for p in path.glob("*.net"))
        raise FileNotFoundError(
            f"{path} is a directory, not a model file; give the .net file `lava-proprio export` wrote"
            + (f" ({', '.join(nets)})" if nets else f" (`lava-proprio export {path} --out MODEL.net` makes one)"))
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    if not h5py.is_hdf5(path):
        raise InputError("is not an HDF5 netx model file (export one with lava-proprio export)", path=path)
    try:
        return h5py.File(path, "r")
    except OSError as exc:  # a truncated or damaged file
        raise InputError(f"cannot be opened as a netx model file: it is damaged or truncated ({exc})",
                         path=path) from None


def _layers(h, path: Path) -> list[LayerSpec]:
    from lava.lib.dl.netx.utils import NetDict

    if "layer" not in h:
        raise ValueError(f"{path} is not a netx file (no 'layer' group)")
    names = sorted(h["layer"].keys(), key=lambda k: int(k) if k.isdigit() else -1)
    if names != [str(i) for i in range(len(names))]:
        raise InputError(f"layers must be numbered 0..{len(names) - 1}, found {names}", path=path, field="layer")
    net = NetDict(f=h)["layer"]
    layers = []
    for i in range(len(net)):
        try:
            g = net[i]
            g["type"], g["neuron"]["type"]
        except KeyError as exc:
            raise InputError(f"misses {exc}", path=path, field=f"layer/{i}") from None
        typ = g["type"]
        if typ != "dense":
            raise ValueError(f"{path}: layer {i} is {typ!r}; only dense layers are supported")
        nr = g["neuron"]
        ntype = nr["type"]
        if "weight/imag" in g.f:
            layers.append(LayerSpec(
                kind="rf_iz",
                weight=g["weight/real"],
                weight_imag=g["weight/imag"],
                vth_mant=int(nr["vThMant"]),
                sin_decay=int(round(float(nr["sinDecay"]))),
                cos_decay=int(round(float(nr["cosDecay"]))),
            ))
        elif ntype == "CUBA":
            layers.append(LayerSpec(
                kind="cuba",
                weight=g["weight"],
                vth_mant=int(nr["vThMant"]),
                i_decay=int(nr["iDecay"]),
                v_decay=int(nr["vDecay"]),
            ))
        else:
            raise ValueError(f"{path}: layer {i} has unsupported neuron type {ntype!r}")
        if "bias" in g.f:
            raise ValueError(f"{path}: layer {i} has a bias, which the deploy graph lacks")
        if "delay" in g.f:
            layers[-1] = _with_axonal_delays(layers[-1], g["delay"], path, i)
    return layers


def _with_axonal_delays(spec: LayerSpec, delay, path: Path, i: int) -> LayerSpec:
    """``spec`` with layer ``i``'s synaptic delays (out, in) as one delay per input: the axonal
    delays :func:`write_netx` stores (the sending neuron's delay on each of its synapses)."""
    d = np.asarray(delay)
    if spec.kind == "rf_iz":
        raise InputError("has delays on an RF-IZ layer, which netx's ComplexDense does not build",
                         path=path, field=f"layer/{i}/delay")
    if d.shape != (spec.n_out, spec.n_in):
        raise InputError(f"has delays shaped {d.shape}; lava-proprio files hold one per synapse, "
                         f"{(spec.n_out, spec.n_in)} (export the model with lava-proprio export)",
                         path=path, field=f"layer/{i}/delay")
    if (d != d[:1]).any():
        raise InputError("has synaptic delays that differ between the synapses of one input; only axonal "
                         "delays (one per sending neuron) are supported", path=path, field=f"layer/{i}/delay")
    try:  # LayerSpec checks the delays' range, as for a spec built in Python
        return dataclasses.replace(spec, input_delay=d[0])
    except ValueError as exc:
        raise InputError(str(exc), path=path, field=f"layer/{i}/delay") from None


def _info(h, path: Path) -> ModelInfo:
    if META_GROUP not in h or "info" not in h[META_GROUP].attrs:
        from lava_proprio.data import format as F
        from lava_proprio.data.dataset import decode_text

        if decode_text(h.attrs.get(F.ATTR_FORMAT)) == F.FORMAT_NAME:
            raise ValueError(f"{path} is a dataset file, not a model (`lava-proprio export RUN_DIR --out "
                             f"MODEL.net` writes one from a training run)")
        raise ValueError(f"{path} has no lava_proprio metadata (export it with lava-proprio export)")
    try:
        d = json.loads(h[META_GROUP].attrs["info"])
    except (TypeError, ValueError) as exc:
        raise InputError(f"is not valid JSON ({exc})", path=path, field=f"{META_GROUP}/info") from None
    cal = h[META_GROUP]["calibration"][()] if "calibration" in h[META_GROUP] else None
    if not isinstance(d, dict) or d.get("format") != META_FORMAT or int(d.get("version", 0)) > META_VERSION:
        raise ValueError(f"{path}: unsupported metadata format {d.get('format')!r} v{d.get('version')}")
    missing = [k for k in ("n_inputs", "n_classes", "class_names", "channel_names", "layer_kinds") if k not in d]
    if missing:
        raise InputError(f"misses {missing}", path=path, field=f"{META_GROUP}/info")
    if len(d["class_names"]) != int(d["n_classes"]):
        raise InputError(f"{len(d['class_names'])} class names for {d['n_classes']} outputs: {d['class_names']}",
                         path=path, field=f"{META_GROUP}/info")
    info = ModelInfo(
        n_inputs=int(d["n_inputs"]),
        n_classes=int(d["n_classes"]),
        class_names=list(d["class_names"]),
        channel_names=[channel_name(c) for c in d["channel_names"]],
        layer_kinds=list(d["layer_kinds"]),
        sample_rate_hz=d.get("sample_rate_hz"),
        calibration=cal,
        encoder=d.get("encoder") or {},
        trial_ms=d.get("trial_ms"),
        model_class=d.get("model_class", ""),
        provenance=d.get("provenance") or {},
        decision=d.get("decision") or {},
        time_cells=d.get("time_cells") or {},
    )
    info.check_layout(path)
    return info


def load_layers(path) -> list[LayerSpec]:
    """Integer layer parameters of a netx file, read the way netx reads them (``NetDict``)."""
    with _open(path) as h:
        return _layers(h, Path(path))


def read_model_info(path) -> ModelInfo:
    """The deployment metadata of a file written by :func:`write_netx`."""
    with _open(path) as h:
        return _info(h, Path(path))


def read_netx(path) -> NetxFile:
    """Metadata and layers of an exported file, opening it once; a :class:`NetxFile` is passed through."""
    if isinstance(path, NetxFile):
        return path
    with _open(path) as h:
        return _consistent(NetxFile(Path(path), _info(h, Path(path)), _layers(h, Path(path))))


def _consistent(f: NetxFile) -> NetxFile:
    """The layers must be those the metadata describes: a missing layer or a wrong size is named."""
    kinds = [L.kind for L in f.layers]
    if kinds != list(f.info.layer_kinds):
        raise InputError(f"has layers {kinds}, its metadata says {list(f.info.layer_kinds)} (a layer is missing "
                         f"or foreign)", path=f.path, field="layer")
    if f.layers[-1].n_out != f.info.n_classes:
        raise InputError(f"the last layer has {f.layers[-1].n_out} neurons for {f.info.n_classes} classes",
                         path=f.path, field=f"layer/{len(f.layers) - 1}")
    if f.layers[0].n_in != f.info.n_inputs:
        raise InputError(f"the first layer takes {f.layers[0].n_in} inputs, the metadata says {f.info.n_inputs}",
                         path=f.path, field="layer/0")
    for k in range(1, len(f.layers)):
        if f.layers[k].n_in != f.layers[k - 1].n_out:
            raise InputError(f"takes {f.layers[k].n_in} inputs but layer {k - 1} has {f.layers[k - 1].n_out} "
                             f"neurons", path=f.path, field=f"layer/{k}")
    return f
