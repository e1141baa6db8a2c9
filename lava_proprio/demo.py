"""The main job behind ``make demo``.

For now: the encoder demo (a generated stretch profile encoded into spindle
spikes, plotted to ``runs/demo/``). The end-to-end pipeline replaces it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lava_proprio.demo")
    parser.add_argument("--out", type=Path, default=Path("runs/demo"))
    args = parser.parse_args(argv)
    from lava_proprio.encoding.demo import run_encoder_demo

    png = run_encoder_demo(args.out)
    print(f"encoder demo written to {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
