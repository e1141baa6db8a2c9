"""netx export of trained SNNs: the blocks' checks, the metadata a graph needs, a run's model.

The file format (layers, metadata, the RF-decay round trip) is
:mod:`lava_proprio.deploy.netx_file`'s; this module decides what goes in it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lava_proprio.deploy.netx_file import ModelInfo, write_netx
from lava_proprio.timebase import duration_ms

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
    blocks, kinds = list(blocks), []
    for i, b in enumerate(blocks):
        kind = _block_kind(b)
        n = b.neuron
        if getattr(b, "delay", None) is not None:
            # the next layer's synapses carry a block's output delays (netx_file.write_netx)
            if i == len(blocks) - 1:
                raise ValueError(f"block {i}: axonal delays on the output layer are not supported (no layer "
                                 "receives them; the decision reads the output spikes undelayed)")
            if _block_kind(blocks[i + 1]) == "rf_iz":
                raise ValueError(f"block {i}: its axonal delays would feed an RF-IZ layer, whose netx "
                                 "process (ComplexDense) has no delays")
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
        info = ModelInfo(n_inputs=n_inputs, n_classes=n_classes, layer_kinds=kinds,
                         **{"channel_names": [], **info_kwargs})
        if not info.channel_names:
            info.channel_names = [f"sensor_{c}" for c in range(info.n_sensors)]
    info.check_layout(out)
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

    return write_netx(Path(out), blocks, kinds, info, netx_exact_rf=netx_exact_rf)


# -- from a training run -------------------------------------------------------

def _first(d: dict, *keys, default=None):
    for k in keys:
        if k in d and d[k] is not None:
            return d[k]
    return default


def dataset_info(data) -> dict:
    """The ModelInfo fields a dataset gives a network trained on its spikes.

    ``class_names``, ``channel_names``, ``sample_rate_hz``, ``calibration``
    (the one its spikes were encoded with), ``encoder`` and ``trial_ms``:
    ``export_blocks(model.blocks, out, **dataset_info(data))`` writes a file
    that ``build_graph`` runs on the dataset's readings as
    :func:`export_netx` does for a training run.
    """
    encoder = dict(data.encoder or {})
    calibration = np.asarray(data.calibration, np.float64)
    if encoder.get("calibration") is not None:
        # the calibration the training spikes were encoded with
        calibration = np.asarray(encoder["calibration"], np.float64)
    return {"class_names": [str(c) for c in data.label_names],
            "channel_names": [str(c) for c in data.channel_names],
            "sample_rate_hz": float(data.sample_rate_hz), "calibration": calibration,
            "encoder": _jsonable(encoder), "trial_ms": duration_ms(np.max(data.lengths), data.sample_rate_hz)}


def export_model(model, out, data=None, train=None, **info) -> Path:
    """Export a trained SNN object (``HybridSNN``, ``CubaSNN``) as netx HDF5, with everything a
    Lava graph needs to run it as trained.

    What :func:`export_netx` does for a training run, for a model in hand (a notebook's, a
    script's): the file records the model's class, its time cells (the clock the graph's
    ``SpindleEncoder`` appends), its decision horizon and, from ``data``, the class and channel
    names, sample rate, calibration and encoder settings (:func:`dataset_info`). With ``train``
    (the indices of ``data``'s trials the model was trained on) the early-decision margin is
    calibrated on them (:func:`calibrate_early_decisions`); without it the file holds no margin
    and a graph takes no early decisions.

    Parameters
    ----------
    model : SpikingClassifier
        A fitted (or loaded) SNN with ``blocks``.
    out : path
        Output file, written atomically; checked before any work.
    data : ProprioData, optional
        The dataset the model was trained on.
    train : array of int, optional
        Its training trials, for the early-decision margin.
    **info
        :class:`~lava_proprio.deploy.netx_file.ModelInfo` fields that override what ``data``
        gives (``class_names``, ``channel_names``, ``sample_rate_hz``, ``provenance``, ...);
        a name that is not such a field, or one the network itself gives (``n_classes``, ...),
        is refused before any work.

    Returns
    -------
    Path
        The written file.
    """
    import dataclasses

    from lava_proprio.atomic import check_output
    from lava_proprio.errors import did_you_mean

    check_output(out, make_parents=True)  # before any forward pass
    if not hasattr(model, "blocks"):
        raise ValueError(f"a {type(model).__name__} is not an SNN: only HybridSNN and CubaSNN export to netx")
    # the network itself gives these; the rest may be overridden
    given = {"n_inputs", "n_classes", "layer_kinds", "model_class", "time_cells"}
    known = sorted({f.name for f in dataclasses.fields(ModelInfo)} - given)
    for name in info:
        if name not in known:
            raise ValueError(f"export_model: {name!r} is not a field it can set{did_you_mean(name, known)}; "
                             f"it sets {', '.join(known)}")
    fields = dataset_info(data) if data is not None else {}
    if data is not None and train is not None:
        fields["decision"] = calibrate_early_decisions(model, data, train)
    else:  # no early decisions; the horizon is the model's either way
        fields["decision"] = {"margin": None, "calibrated_on": None, "horizon": getattr(model, "horizon", None)}
    fields.update({k: v for k, v in info.items() if v is not None})
    for name in ("class_names", "channel_names"):
        if name in fields:
            fields[name] = [str(c) for c in fields[name]]
    if "encoder" in fields:
        fields["encoder"] = _jsonable(fields["encoder"])
    # export_blocks names what is still missing (class_k, sensor_c), as for any blocks
    return export_blocks(model.blocks, out, model_class=type(model).__name__,
                         time_cells={} if getattr(model, "clock", None) is None else model.clock.to_dict(),
                         **fields)


def export_netx(run_dir, out, repeat: int = 0, model_key: str | None = None) -> Path:
    """Export a training run's SNN (RUN_DIR/<hybrid|cuba>/repeat_<k>) as netx HDF5.

    Channel/class names come from the run's config.json, the sample rate,
    calibration and encoder settings from the dataset it names (when it is
    still there), and so does the early-decision margin: calibrated on the
    run's training trials (:func:`calibrate_early_decisions`), stored in the
    file's ``decision`` metadata for ``lava-proprio run`` beside the model's
    decision horizon. Without the dataset the file holds no margin and the
    run takes no early decisions. :func:`export_model` writes the file.
    """
    from lava_proprio.atomic import check_output
    from lava_proprio.models import load_model
    from lava_proprio.training.run_dir import RunDir

    check_output(out, make_parents=True)  # before the model is loaded and converted
    model_path, cfg = RunDir(run_dir).find_model(repeat, [model_key] if model_key else ("hybrid", "cuba"))
    model = load_model(model_path)
    if not hasattr(model, "blocks"):
        raise ValueError(f"{model_path} holds a {type(model).__name__}, which is not an SNN")
    meta = model.metadata or {}  # load_model always sets it
    merged = {**meta, **cfg}
    class_names = _first(merged, "class_names", "label_names", default=None)
    if class_names is not None and (not class_names or str(class_names[0]) == "class_0"):
        class_names = None  # placeholder names: the dataset's, when it is there
    dataset = _first(merged, "dataset", "dataset_path", "data", default=None)
    data = train = None
    if dataset is not None:
        ds = Path(dataset)
        if not ds.is_absolute() and not ds.exists():
            ds = Path(run_dir) / ds
        if ds.is_file():
            from lava_proprio.data import read_dataset

            data, train = read_dataset(ds), RunDir(run_dir).train_indices()
    provenance = {"run_dir": str(Path(run_dir).resolve()), "repeat": int(repeat),
                  "model_path": str(model_path), "dataset": None if dataset is None else str(dataset)}
    return export_model(model, out, data=data, train=train, class_names=class_names,
                        channel_names=_first(merged, "channel_names", default=None) or None,
                        sample_rate_hz=None if data is not None else _first(merged, "sample_rate_hz", default=None),
                        provenance=provenance)


def calibrate_early_decisions(model, data, train, batch_size: int = 32) -> dict:
    """The early-decision margin of ``model`` calibrated on the training trials ``train`` of ``data``.

    Runs the model over the trials' spikes (the torch forward pass, whose
    output spikes the fused Lava network reproduces bit for bit) and returns
    :func:`~lava_proprio.models.decision.calibrate_margin`'s dict (counting up
    to the model's decision horizon), plus ``calibrated_on`` ("training
    trials") and ``horizon``.
    """
    from lava_proprio.models.decision import calibrate_margin

    horizon = getattr(model, "horizon", None)
    train = np.sort(np.asarray(train, dtype=np.int64))
    if data.spikes is None or train.size == 0:
        return {"margin": None, "calibrated_on": None, "horizon": horizon}
    out = model.output_spikes(data.spikes[train], batch_size=batch_size)
    res = calibrate_margin(out, data.labels[train], lengths=data.spike_lengths[train], horizon=horizon)
    return {**res, "calibrated_on": "training trials", "horizon": horizon}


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
