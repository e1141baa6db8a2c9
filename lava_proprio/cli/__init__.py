"""The ``lava-proprio`` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable
taking the parsed ``argparse.Namespace`` and returning an exit code). Heavy
imports (torch, lava) happen inside ``func`` so that ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from lava_proprio import __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lava-proprio",
        description="Neuromorphic proprioception: encode, record, simulate, train, export and run.",
    )
    parser.add_argument("--version", action="version", version=f"lava-proprio {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()
    except KeyboardInterrupt:
        print("lava-proprio: interrupted", file=sys.stderr)
        return 130
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except Exception as exc:
        # Bad input is the user's to fix (and a task that failed on a cluster
        # says which and why): one clear line, no traceback. TaskError is looked
        # up only once raised: importing the executor loads torch (2 s a command).
        executor = sys.modules.get("lava_proprio.training.executor")
        if not (isinstance(exc, (ValueError, OSError))
                or (executor is not None and isinstance(exc, executor.TaskError))):
            raise
        print(f"lava-proprio {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # Writers finish a file they have begun (lava_proprio.atomic), so nothing is half-written.
        print(f"lava-proprio {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
