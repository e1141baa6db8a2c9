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
                   help="object names (default: the whole table, ten YCB objects)")
    p.add_argument("--object-table", default=None, metavar="JSON",
                   help="JSON object table (default: the packaged one)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from lava_proprio.sim import simulate_dataset

    path = simulate_dataset(args.out, trials_per_object=args.trials_per_object, seed=args.seed,
                            workers=args.workers, objects=args.objects, progress=not args.no_progress,
                            object_table=args.object_table)
    print(path)
    return 0
