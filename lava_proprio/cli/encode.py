"""``lava-proprio encode IN.h5 [--out OUT.h5]``: add spindle spikes to a dataset file."""

from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "encode", help="encode a dataset's readings into muscle-spindle spikes",
        description="Encode every trial of a dataset file with the muscle-spindle model "
                    "(Ia and II afferent per spindle, N spindles per sensor, 1 ms steps) and store the "
                    "spikes, their channel layout and the encoder settings in the file (or in --out). "
                    "The file is replaced atomically.")
    p.add_argument("file", help="dataset file (.h5)")
    p.add_argument("--out", default=None, help="write the encoded dataset here instead of replacing FILE")
    p.add_argument("--seed", type=int, default=0, help="base seed of the Poisson spikes (trial k uses (seed, k))")
    p.add_argument("--gamma-dynamic", type=float, default=70.0, help="dynamic fusimotor drive, pps (default 70)")
    p.add_argument("--gamma-static", type=float, default=70.0, help="static fusimotor drive, pps (default 70)")
    p.add_argument("--afferents-per-sensor", type=int, default=1, metavar="N",
                   help="muscle spindles per sensor (population coding; default 1, the paper's encoder)")
    p.add_argument("--gamma-spread", type=_spread, default=0.0, metavar="S[,S_STATIC]",
                   help="half-width (pps) of the fusimotor drive grid over a sensor's spindles, one value "
                        "for both drives or DYNAMIC,STATIC (default 0; docs/encoding.md)")
    p.add_argument("--batch", type=int, default=32, help="trials per encoder call (default 32)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _spread(text: str):
    import argparse

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) not in (1, 2):
        raise argparse.ArgumentTypeError(f"expected S or S_DYNAMIC,S_STATIC in pps, got {text!r}")
    return values[0] if len(values) == 1 else values


def _stored_spikes(path) -> str | None:
    """What spikes ``path`` already holds, in words (None if it holds none or is not a readable
    dataset: encode_dataset reports that), so that replacing them is said."""
    from pathlib import Path

    from lava_proprio.data.dataset_file import DatasetFile

    if not Path(path).is_file():
        return None
    try:
        with DatasetFile(path) as f:
            if not f.has_spikes:
                return None
            n = int((f.spike_layout or {}).get("afferents_per_sensor", 1))
            seed = (f.encoder or {}).get("seed")
            return (f"{n} spindle{'s' if n > 1 else ''} per sensor"
                    + ("" if seed is None else f", seed {seed}"))
    except (OSError, ValueError):
        return None


def run(args) -> int:
    from lava_proprio.data import encode_dataset
    from lava_proprio.data.layout import summarize

    replaced = _stored_spikes(args.out or args.file)
    out = encode_dataset(args.file, out=args.out, seed=args.seed, gamma_dynamic=args.gamma_dynamic,
                         gamma_static=args.gamma_static, batch_trials=args.batch, progress=not args.quiet,
                         afferents_per_sensor=args.afferents_per_sensor, gamma_spread=args.gamma_spread)
    sp = summarize(out)["spikes"]
    lay = sp["layout"]
    n = lay["afferents_per_sensor"]
    print(f"encoded {args.file} -> {out}: {sp['channels']} afferent channels x {sp['steps']} steps "
          f"({lay['n_sensors']} sensors x {n} spindle{'s' if n > 1 else ''} x Ia, II), "
          f"seed {sp['seed']}, mean rate {sp['mean_rate_hz']:.1f} Hz"
          + ("" if replaced is None else f"; replaced its spikes of {replaced} (runs trained on those "
                                         "are refused by verify)"))
    return 0
