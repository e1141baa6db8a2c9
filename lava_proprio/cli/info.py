"""``lava-proprio info FILE.h5``: what a dataset file holds."""

from __future__ import annotations

import json


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "info", help="show what a dataset file holds",
        description="Classes with trial counts, channels, sample rate, trial lengths, calibration, "
                    "whether spikes are present, and provenance of a lava-proprio dataset file.")
    p.add_argument("file", help="dataset file (.h5)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--layout", action="store_true", help="also print the HDF5 layout (h5dump -H style)")
    p.add_argument("--plot", metavar="PNG", default=None,
                   help="also draw the readings per class (and trial 0's spikes, if encoded) into PNG")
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
            text = f"{len(value)} entries: " + _short(sorted(value), width - 10)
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


def run(args) -> int:
    from lava_proprio.data.layout import describe_layout, summarize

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
