"""``lava-proprio report``: rebuild results.md and figures of a training run."""

from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "report",
        help="rebuild results.md and the figures of a training run",
        description="Re-summarise RUN_DIR's per-repeat evaluations into results.json and rewrite "
                    "results.md and the PNGs (nothing is retrained).",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="directory written by lava-proprio train")
    p.set_defaults(func=run)


def run(args) -> int:
    from lava_proprio.training.report import write_report

    for path in write_report(args.run_dir):
        print(path)
    return 0
