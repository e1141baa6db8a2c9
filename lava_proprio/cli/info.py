"""``lava-proprio info FILE``: what a dataset file, an exported model or a saved model holds."""

from __future__ import annotations

import json
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "info", help="show what a dataset or model file holds",
        description="For a dataset: classes with trial counts, channels, sample rate, trial lengths, "
                    "calibration, whether spikes are present, and provenance. For a model exported "
                    "by `lava-proprio export` (.net): its layers, inputs, classes, encoder, "
                    "decision rule and provenance. For a model saved by training (model.pt): its "
                    "class, constructor parameters and what the run recorded with it.")
    p.add_argument("file", help="dataset file (.h5), exported model (.net) or saved model (.pt)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--layout", action="store_true", help="also print the HDF5 layout (h5dump -H style)")
    p.add_argument("--plot", metavar="PNG", default=None,
                   help="dataset: also draw the readings per class (and trial 0's spikes, if encoded) into PNG")
    p.set_defaults(func=run)


def _short(items, width: int) -> str:
    """Comma-joined items, ending in ', ...' at an item boundary when longer than width."""
    text = ""
    for k, item in enumerate(items):
        more = f", {item}" if k else str(item)
        if len(text) + len(more) > width:
            return text + ", ..."
        text += more
    return text


def _settings_lines(settings: dict, width: int = 88) -> list[str]:
    """One line per setting: a value as it is (long ones cut at a word), a group by its count and names."""
    lines = []
    for key in sorted(settings):
        value = settings[key]
        if isinstance(value, dict):
            inline = "{" + ", ".join(f"{k}: {v}" for k, v in value.items()) + "}"
            small = all(not isinstance(v, (dict, list, tuple)) for v in value.values()) and len(inline) <= width
            text = inline if small else f"{len(value)} entries: " + _short(sorted(value), width - 10)
        elif isinstance(value, (list, tuple)):
            text = (f"{len(value)} items" if any(isinstance(v, (dict, list)) for v in value)
                    else "[" + _short(value, width - 2) + "]")
        else:
            text = str(value)
            if len(text) > width:
                text = text[:width].rsplit(" ", 1)[0] + " ..."
        lines.append(f"  {key}: {text}")
    return lines


def _format(info: dict) -> str:
    out = [f"{info['path']}: lava-proprio dataset, format version {info['format_version']}"]
    prov = dict(info["provenance"])
    kind = prov.pop("kind", "?")
    created = prov.pop("created", "?")
    line = f"provenance: {kind}, created {created}"
    if "modified" in prov:
        line += f", last appended {prov.pop('modified')}"
    version = prov.pop("lava_proprio_version", None)
    if version:
        line += f", written by lava-proprio {version}"
    out.append(line)
    settings = prov.pop("settings", {})
    prov.pop("json_attrs", None)
    out.append(f"trials: {info['n_trials']} in {len(info['classes'])} classes")
    width = max(len(c["name"]) for c in info["classes"])
    for c in info["classes"]:
        out.append(f"  {c['label']:>3}  {c['name']:<{width}}  {c['trials']:>6}")
    out.append(f"channels: {len(info['channels'])} ({', '.join(info['channels'])})")
    out.append(f"sample rate: {info['sample_rate_hz']:g} Hz")
    ln = info["lengths"]
    if ln["min"] == ln["max"]:
        out.append(f"lengths: {ln['min']} samples ({ln['min_s']:.3f} s) each")
    else:
        out.append(f"lengths: {ln['min']}..{ln['max']} samples (median {ln['median']:g}; "
                   f"{ln['min_s']:.3f}..{ln['max_s']:.3f} s)")
    out.append(f"calibration ({info['calibration_source'] or 'given'}; min, max reading -> 0.95, 1.08 L0):")
    cw = max(len(c["channel"]) for c in info["calibration"])
    for c in info["calibration"]:
        out.append(f"  {c['channel']:<{cw}}  {c['min']:10.4g}  {c['max']:10.4g}")
    sp = info["spikes"]
    if sp is None:
        out.append(f"spikes: none (run `lava-proprio encode {info['path']}`)")
    else:
        lay = sp["layout"]
        out.append(f"spikes: {sp['channels']} afferent channels x {sp['steps']} steps of 1 ms, "
                   f"seed {sp['seed']}, mean rate {sp['mean_rate_hz']:.1f} Hz")
        spread = lay["gamma_spread"]
        n = lay["afferents_per_sensor"]
        out.append(f"spike layout: {lay['n_sensors']} sensors x {n} spindle{'s' if n > 1 else ''} x "
                   f"(Ia, II), order {lay['order']}: channel = {lay['channel_formula']}"
                   f"; gamma_spread {spread[0]:g}/{spread[1]:g} pps (dynamic/static)")
        names = sp["channel_names"]
        shown = ", ".join(f"{i}={n}" for i, n in enumerate(names[:8]))
        out.append(f"  channels: {shown}{', ...' if len(names) > 8 else ''}")
    if settings:
        out.append(f"settings (all of them: lava-proprio info {info['path']} --json):")
        out.extend(_settings_lines(settings))
    for k, v in sorted(prov.items()):
        out.append(f"{k}: {v}")
    return "\n".join(out)


def file_kind(path) -> str:
    """``"netx"`` for a model ``lava-proprio export`` wrote, ``"torch"`` for a saved model (a torch
    zip archive), else ``"dataset"`` (whose reader then says what is wrong with the file)."""
    import h5py

    path = Path(path)
    if not path.is_file():
        return "dataset"
    if h5py.is_hdf5(path):
        from lava_proprio.deploy.netx_file import META_GROUP

        try:
            with h5py.File(path, "r") as h:
                return "netx" if META_GROUP in h else "dataset"
        except OSError:
            return "dataset"
    with open(path, "rb") as f:
        return "torch" if f.read(4) == b"PK\x03\x04" else "dataset"


def netx_summary(path) -> dict:
    """What an exported model records (:class:`~lava_proprio.deploy.netx_file.ModelInfo`) and its layers."""
    import dataclasses

    from lava_proprio.deploy import load_layers, read_model_info

    info = read_model_info(path)
    layers = [{"kind": spec.kind, "inputs": int(spec.weight.shape[1]), "neurons": int(spec.weight.shape[0]),
               "max_axonal_delay": None if spec.input_delay is None else int(spec.input_delay.max())}
              for spec in load_layers(path)]
    summary = dataclasses.asdict(info)
    summary["calibration"] = None if info.calibration is None else info.calibration.tolist()
    return {"path": str(path), "kind": "netx model", "layers": layers, "n_afferents": info.n_afferents,
            "early_margin": info.early_margin, "decision_horizon": info.decision_horizon, **summary}


def _format_netx(s: dict) -> str:
    cells = int(s["time_cells"].get("n_cells", 0)) if s["time_cells"] else 0
    inputs = f"{s['n_inputs']} inputs" + (f" ({s['n_afferents']} afferents + {cells} time cells)" if cells else "")
    out = [f"{s['path']}: netx model of a {s['model_class'] or 'network'}, exported by lava-proprio",
           "network: " + " -> ".join([inputs] + [f"{layer['neurons']} {layer['kind']}" + (
               f" (axonal delays up to {layer['max_axonal_delay']} steps)" if layer["max_axonal_delay"] else "")
               for layer in s["layers"]])]
    out.append(f"classes: {s['n_classes']} ({', '.join(s['class_names'])})")
    rate = f" at {s['sample_rate_hz']:g} Hz" if s["sample_rate_hz"] else ""
    out.append(f"sensor channels: {len(s['channel_names'])} ({', '.join(s['channel_names'])}){rate}")
    enc = s["encoder"] or {}
    if enc:
        n = enc.get("afferents_per_sensor", 1)
        out.append(f"encoder: {n} spindle{'s' if n > 1 else ''} per sensor, gamma dynamic/static "
                   f"{enc.get('gamma_dynamic')}/{enc.get('gamma_static')} pps, seed {enc.get('seed')}")
    if cells:
        tc = s["time_cells"]
        out.append(f"time cells: {cells} over {tc['span']} steps, a spike every {tc['interval']} steps while active")
    margin, horizon = s["early_margin"], s["decision_horizon"]
    dec = s["decision"] or {}
    early = ("none (no calibration recorded: decisions at the trial's end only)" if margin is None else
             f"margin {margin} spike{'' if margin == 1 else 's'}, calibrated on {dec.get('trials', '?')} {dec.get('calibrated_on', 'trials')}")
    out.append(f"early decisions: {early}")
    out.append(f"decision horizon: {'the whole trial' if horizon is None else f'{horizon} steps'}")
    if s["trial_ms"]:
        out.append(f"trained on trials of {s['trial_ms']} ms")
    for key, value in sorted((s["provenance"] or {}).items()):
        out.append(f"{key}: {value}")
    return "\n".join(out)


def torch_summary(path) -> dict:
    """A saved model's class, constructor parameters and the metadata saved with it."""
    from lava_proprio.models.base import read_payload

    payload = read_payload(path)
    metadata = {k: v for k, v in dict(payload.get("metadata") or {}).items() if k != "kwargs"}
    return {"path": str(path), "kind": "saved model", "class": payload.get("class"),
            "format_version": payload.get("version"), "parameters": dict(payload.get("kwargs") or {}),
            "metadata": metadata}


def _format_torch(s: dict) -> str:
    out = [f"{s['path']}: a saved {s['class']} (lava-proprio model format {s['format_version']})",
           "parameters:"]
    out.extend(_settings_lines(s["parameters"]))
    if s["metadata"]:
        out.append("recorded with it:")
        out.extend(_settings_lines(s["metadata"]))
    return "\n".join(out)


def run(args) -> int:
    from lava_proprio.data.layout import describe_layout, summarize

    if (Path(args.file) / "results.json").is_file():  # a RUN_DIR: say where its summary is
        raise ValueError(f"{args.file} is a training run's directory, not a file: its results are in "
                         f"{Path(args.file) / 'results.md'} (`lava-proprio report {args.file}` rebuilds them); "
                         f"info reads a dataset (.h5), an exported model (.net) or a saved model (.pt)")
    kind = file_kind(args.file)
    if kind != "dataset":
        if args.plot:
            raise ValueError(f"{args.file}: --plot draws a dataset's readings; this is a {kind} model file")
        summary = netx_summary(args.file) if kind == "netx" else torch_summary(args.file)
        text = (_format_netx if kind == "netx" else _format_torch)(summary)
        print(json.dumps(summary, indent=2, sort_keys=True, default=str) if args.json else text)
        if args.layout and kind == "netx":
            print()
            print(describe_layout(args.file))
        return 0
    info = summarize(args.file)
    if args.json:
        print(json.dumps(info, indent=2, sort_keys=True, default=str))
    else:
        print(_format(info))
    if args.layout:
        print()
        print(describe_layout(args.file))
    if args.plot:
        from lava_proprio.data.plot import plot_dataset

        print(f"plot: {plot_dataset(args.file, args.plot)}")
    return 0
