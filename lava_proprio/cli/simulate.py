"""``lava-proprio simulate``: the MuJoCo soft-hand simulator writes a dataset."""

from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate", help="simulate the active exploration of YCB objects and write a dataset",
        description="Simulate a QB-SoftHand-like hand exploring objects (MuJoCo) and write the "
                    "HDF5 dataset (docs/simulator.md).")
    p.add_argument("--out", required=True, help="dataset file to write (atomically)")
    p.add_argument("--trials-per-object", type=int, default=100, metavar="N",
                   help="trials simulated per object (default: 100, the paper's)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the whole dataset; each trial's generator derives from it (default: 0)")
    p.add_argument("--workers", type=int, default=2,
                   help="worker processes simulating trials in parallel (default: 2)")
    p.add_argument("--objects", nargs="+", default=None, metavar="NAME",
                   help="object names, space- or comma-separated as --model takes them "
                        "(default: the whole table, ten YCB objects)")
    p.add_argument("--object-table", default=None, metavar="JSON",
                   help="JSON object table (default: the packaged one)")
    p.add_argument("--variation", action="append", default=None, metavar="NAME=VALUE",
                   help="a field of the trial-to-trial spread (lava_proprio.sim.Variation), repeatable; "
                        "e.g. --variation timing=0.1 --variation timing_max=0.3 --variation delay_s=0.5 for "
                        "the pace of a hand moved by a person (default: none, a robot-driven rig's spread)")
    # --quiet as encode, record and train take it; --no-progress is the name it had first
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def parse_variation(items) -> dict:
    """``["timing=0.1", ...]`` -> ``{"timing": 0.1}``; a ValueError names the item at fault."""
    values = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"--variation {item!r}: expected NAME=VALUE, e.g. timing=0.1")
        try:
            values[name.strip()] = float(text)
        except ValueError:
            raise ValueError(f"--variation {item!r}: {text!r} is not a number") from None
    return values


def object_names(items):
    """``["orange,sugar_box", "tennis_ball"]`` -> ``["orange", "sugar_box", "tennis_ball"]``;
    None (the whole table) stays None."""
    if items is None:
        return None
    return [name.strip() for item in items for name in item.split(",") if name.strip()]


def run(args) -> int:
    from lava_proprio.sim import simulate_dataset

    variation = parse_variation(args.variation or [])  # simulate_dataset checks it before any trial
    path = simulate_dataset(args.out, trials_per_object=args.trials_per_object, seed=args.seed,
                            workers=args.workers, objects=object_names(args.objects), progress=not args.quiet,
                            object_table=args.object_table, variation=variation)
    print(path)
    return 0
