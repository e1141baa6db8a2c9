"""netx export of trained SNNs and what the exported file records.

The file is lava-dl's netx HDF5 layout (group ``layer/<i>`` per block, written
by each block's own ``export_hdf5``), so ``lava.lib.dl.netx.hdf5.Network``
loads it unchanged: the RF-IZ layer becomes a ``ComplexDense`` block, the CUBA
layers ``Dense`` blocks. Everything a graph builder needs beyond the network
lives in a ``lava_proprio`` group that netx never reads:

* attribute ``info`` (JSON): format/version, model class, channel layout,
  channel and class names, sample rate, encoder settings (seed, gammas,
  spindle parameters), trial duration, provenance (run dir, repeat, dataset);
* dataset ``calibration`` (C, 2): the min/max reading per sensor channel the
  encoder normalises with.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lava_proprio.atomic import replace_file
from lava_proprio.deploy.fixed_point import LayerSpec
from lava_proprio.timebase import duration_ms

META_GROUP = "lava_proprio"
META_FORMAT = "lava-proprio-netx"
META_VERSION = 1
CHANNEL_LAYOUT = "channel 2c = Ia afferent of sensor c, channel 2c+1 = II afferent of sensor c"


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

    @property
    def n_sensors(self) -> int:
        return self.n_inputs // 2

    def to_json(self) -> str:
        return json.dumps(
            {
                "format": META_FORMAT,
                "version": META_VERSION,
                "n_inputs": self.n_inputs,
                "n_classes": self.n_classes,
                "class_names": list(self.class_names),
                "channel_names": list(self.channel_names),
                "channel_layout": CHANNEL_LAYOUT,
                "layer_kinds": list(self.layer_kinds),
                "sample_rate_hz": self.sample_rate_hz,
                "encoder": self.encoder,
                "trial_ms": self.trial_ms,
                "model_class": self.model_class,
                "provenance": self.provenance,
            }
        )


def _block_kind(block) -> str:
    from lava.lib.dl.slayer.block import cuba, rf_iz

    if isinstance(block, rf_iz.Dense):
        return "rf_iz"
    if isinstance(block, cuba.Dense):
        return "cuba"
    raise ValueError(
        f"cannot deploy a {type(block).__module__}.{type(block).__name__}: only slayer "
        "cuba.Dense and rf_iz.Dense blocks are supported"
    )


def check_exportable(blocks) -> list[str]:
    """Refuse blocks whose netx/Lava behaviour would differ from training.

    Returns the layer kinds. Raises ValueError naming the block at fault.
    """
    kinds = []
    for i, b in enumerate(blocks):
        kind = _block_kind(b)
        n = b.neuron
        if getattr(b, "delay", None) is not None:
            raise ValueError(f"block {i}: axonal delays are not supported by the deploy graph")
        if not getattr(b, "delay_shift", True):
            raise ValueError(f"block {i}: delay_shift=False has no Lava counterpart")
        if getattr(n, "norm", None) is not None or getattr(n, "real_norm", None) is not None:
            raise ValueError(f"block {i}: neuron normalisation (bias) is not supported")
        if getattr(n, "graded_spike", False):
            raise ValueError(f"block {i}: graded spikes are not supported")
        # vThMant = int(threshold * 64): SLAYER compares with the exact
        # threshold, Lava with the truncated mantissa.
        th = float(n.threshold) * n.w_scale
        if th != int(th):
            raise ValueError(
                f"block {i}: threshold {n.threshold} * {n.w_scale} is not an integer, so the "
                "exported vThMant would differ from the trained threshold"
            )
        params = [n.sin_decay, n.cos_decay] if kind == "rf_iz" else [n.current_decay, n.voltage_decay]
        if any(p.numel() != 1 for p in params):
            raise ValueError(
                f"block {i}: per-neuron decays (shared_param=False) are not supported by "
                "netx's neuron processes"
            )
        kinds.append(kind)
    return kinds


def _write_atomic(out: Path, write) -> Path:
    import h5py

    def fill(tmp):
        with h5py.File(tmp, "w") as h:
            write(h)

    return replace_file(out, fill)


#: Added to RF-IZ ``sinDecay``/``cosDecay`` so netx's float round trip cannot
#: truncate them to the integer below (docs/deploy.md); far below 0.5, so any
#: reader that rounds or truncates still gets the trained integer.
RF_DECAY_NUDGE = 1e-6


def export_blocks(blocks, out, info: ModelInfo | None = None, netx_exact_rf: bool = True,
                  **info_kwargs) -> Path:
    """Write slayer blocks (+ deployment metadata) as a netx HDF5 file.

    Parameters
    ----------
    blocks : sequence of slayer blocks
        ``cuba.Dense`` / ``rf_iz.Dense`` in order (e.g. ``model.blocks``).
    out : path
        Output file, written atomically.
    info : ModelInfo, optional
        Metadata; built from ``info_kwargs`` and the blocks when omitted.
    netx_exact_rf : bool
        Store RF-IZ decays as ``integer + 1e-6`` (float64) where netx's
        period/decay round trip would otherwise truncate them to the integer
        below, so that plain ``netx.hdf5.Network`` builds the trained decays.
        False writes lava-dl's integers unchanged.
    """
    import torch

    blocks = list(blocks)
    kinds = check_exportable(blocks)
    n_inputs = int(blocks[0].synapse.in_channels)
    n_classes = int(blocks[-1].synapse.out_channels)
    if info is None:
        info_kwargs.setdefault("class_names", [f"class_{k}" for k in range(n_classes)])
        info_kwargs.setdefault(
            "channel_names", [f"sensor_{c}" for c in range((n_inputs + 1) // 2)]
        )
        info = ModelInfo(n_inputs=n_inputs, n_classes=n_classes, layer_kinds=kinds, **info_kwargs)
    if len(info.class_names) != n_classes:
        raise ValueError(
            f"{len(info.class_names)} class names for a network with {n_classes} outputs"
        )
    info.layer_kinds = kinds

    # SLAYER learns a neuron's shape on its first forward pass, and export_hdf5
    # writes it: a freshly loaded model needs one (silent) step first
    if any(b.neuron.shape is None for b in blocks):
        with torch.no_grad():
            x = torch.zeros(1, n_inputs, 1)
            for b in blocks:
                x = b(x)

    def write(h):
        layer = h.create_group("layer")
        with torch.no_grad():
            for i, b in enumerate(blocks):
                g = layer.create_group(f"{i}")
                b.export_hdf5(g)
                if netx_exact_rf and kinds[i] == "rf_iz":
                    _nudge_rf_decays(g["neuron"])
        meta = h.create_group(META_GROUP)
        meta.attrs["info"] = info.to_json()
        if info.calibration is not None:
            meta.create_dataset("calibration", data=np.asarray(info.calibration, np.float64))

    return _write_atomic(Path(out), write)


def _nudge_rf_decays(neuron) -> None:
    from lava_proprio.deploy.netx import rf_decay_roundtrip

    sin, cos = int(neuron["sinDecay"][()]), int(neuron["cosDecay"][()])
    if rf_decay_roundtrip(sin, cos) == (sin, cos):
        return  # netx already gets these right: keep lava-dl's integers
    for key, value in (("sinDecay", sin), ("cosDecay", cos)):
        del neuron[key]
        neuron.create_dataset(key, data=np.float64(value + RF_DECAY_NUDGE))
    if rf_decay_roundtrip(neuron["sinDecay"][()], neuron["cosDecay"][()]) != (sin, cos):
        raise AssertionError(f"RF decays {sin}, {cos}: the netx round trip is still off")


def load_layers(path) -> list[LayerSpec]:
    """Integer layer parameters of a netx file, read the way netx reads them."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    layers = []
    with h5py.File(path, "r") as h:
        if "layer" not in h:
            raise ValueError(f"{path} is not a netx file (no 'layer' group)")
        for i in range(len(h["layer"])):
            g = h["layer"][f"{i}"]
            typ = g["type"][0].decode("ascii")
            if typ != "dense":
                raise ValueError(f"{path}: layer {i} is {typ!r}; only dense layers are supported")
            nr = g["neuron"]
            ntype = nr["type"][()].decode("ascii") if nr["type"].shape == () else nr["type"][0].decode()
            if "weight/imag" in g:
                layers.append(LayerSpec(
                    kind="rf_iz",
                    weight=g["weight/real"][()].astype(int),
                    weight_imag=g["weight/imag"][()].astype(int),
                    vth_mant=int(nr["vThMant"][()]),
                    sin_decay=int(round(float(nr["sinDecay"][()]))),
                    cos_decay=int(round(float(nr["cosDecay"][()]))),
                ))
            elif ntype == "CUBA":
                layers.append(LayerSpec(
                    kind="cuba",
                    weight=g["weight"][()].astype(int),
                    vth_mant=int(nr["vThMant"][()]),
                    i_decay=int(nr["iDecay"][()]),
                    v_decay=int(nr["vDecay"][()]),
                ))
            else:
                raise ValueError(f"{path}: layer {i} has unsupported neuron type {ntype!r}")
            if "bias" in g or "delay" in g:
                raise ValueError(f"{path}: layer {i} has bias/delay, which the deploy graph lacks")
    return layers


def read_model_info(path) -> ModelInfo:
    """The deployment metadata of a file written by :func:`export_blocks`."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    with h5py.File(path, "r") as h:
        if META_GROUP not in h or "info" not in h[META_GROUP].attrs:
            raise ValueError(f"{path} has no lava_proprio metadata (export it with lava-proprio export)")
        d = json.loads(h[META_GROUP].attrs["info"])
        cal = h[META_GROUP]["calibration"][()] if "calibration" in h[META_GROUP] else None
    if d.get("format") != META_FORMAT or int(d.get("version", 0)) > META_VERSION:
        raise ValueError(f"{path}: unsupported metadata format {d.get('format')!r} v{d.get('version')}")
    return ModelInfo(
        n_inputs=int(d["n_inputs"]),
        n_classes=int(d["n_classes"]),
        class_names=list(d["class_names"]),
        channel_names=list(d["channel_names"]),
        layer_kinds=list(d["layer_kinds"]),
        sample_rate_hz=d.get("sample_rate_hz"),
        calibration=cal,
        encoder=d.get("encoder") or {},
        trial_ms=d.get("trial_ms"),
        model_class=d.get("model_class", ""),
        provenance=d.get("provenance") or {},
    )


# -- from a training run -------------------------------------------------------

def _first(d: dict, *keys, default=None):
    for k in keys:
        if k in d and d[k] is not None:
            return d[k]
    return default


def find_run_model(run_dir, repeat: int = 0, model_key: str | None = None) -> tuple[Path, dict]:
    """``(model.pt path, config dict)`` of a run's SNN (hybrid first, then cuba)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"no run directory at {run_dir}")
    keys = [model_key] if model_key else ["hybrid", "cuba"]
    for key in keys:
        d = run_dir / key / f"repeat_{int(repeat)}"
        if (d / "model.pt").is_file():
            cfg = {}
            if (d / "config.json").is_file():
                cfg = json.loads((d / "config.json").read_text())
            return d / "model.pt", cfg
    raise FileNotFoundError(
        f"{run_dir}: no {' or '.join(keys)} model for repeat {repeat} "
        f"(expected {run_dir}/<model>/repeat_{repeat}/model.pt)"
    )


def export_netx(run_dir, out, repeat: int = 0, model_key: str | None = None) -> Path:
    """Export a training run's SNN (RUN_DIR/<hybrid|cuba>/repeat_<k>) as netx HDF5.

    Channel/class names come from the run's config.json, the sample rate,
    calibration and encoder settings from the dataset it names (when it is
    still there).
    """
    from lava_proprio.models import load_model

    model_path, cfg = find_run_model(run_dir, repeat, model_key)
    model = load_model(model_path)
    if not hasattr(model, "blocks"):
        raise ValueError(f"{model_path} holds a {type(model).__name__}, which is not an SNN")
    meta = getattr(model, "metadata", {}) or {}
    merged = {**meta, **cfg}
    n_classes = int(model.blocks[-1].synapse.out_channels)
    class_names = list(_first(merged, "class_names", "label_names",
                              default=[f"class_{k}" for k in range(n_classes)]))
    channel_names = _first(merged, "channel_names", default=None)
    dataset = _first(merged, "dataset", "dataset_path", "data", default=None)
    rate = _first(merged, "sample_rate_hz", default=None)
    calibration, encoder, trial_ms = None, {}, None
    if dataset is not None:
        ds = Path(dataset)
        if not ds.is_absolute() and not ds.exists():
            ds = Path(run_dir) / ds
        if ds.is_file():
            from lava_proprio.data import read_dataset

            data = read_dataset(ds)
            rate = float(data.sample_rate_hz)
            calibration = np.asarray(data.calibration, np.float64)
            channel_names = channel_names or list(data.channel_names)
            if not class_names or class_names[0] == "class_0":
                class_names = list(data.label_names)
            encoder = dict(data.encoder or {})
            if encoder.get("calibration") is not None:
                # the calibration the training spikes were encoded with
                calibration = np.asarray(encoder["calibration"], np.float64)
            trial_ms = duration_ms(np.max(data.lengths), data.sample_rate_hz)
    if channel_names is None:
        n_in = int(model.blocks[0].synapse.in_channels)
        channel_names = [f"sensor_{c}" for c in range(n_in // 2)]
    info = ModelInfo(
        n_inputs=int(model.blocks[0].synapse.in_channels),
        n_classes=n_classes,
        class_names=[str(c) for c in class_names],
        channel_names=[str(c) for c in channel_names],
        layer_kinds=[],
        sample_rate_hz=rate,
        calibration=calibration,
        encoder=_jsonable(encoder),
        trial_ms=trial_ms,
        model_class=type(model).__name__,
        provenance={"run_dir": str(Path(run_dir).resolve()), "repeat": int(repeat),
                    "model_path": str(model_path), "dataset": None if dataset is None else str(dataset)},
    )
    return export_blocks(model.blocks, out, info=info)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if hasattr(x, "__dataclass_fields__"):
        from dataclasses import asdict

        return _jsonable(asdict(x))
    return x
