"""Seconds for `make venv` from nothing: the install through uv (the default) against pip alone.

Each installer runs the repository's own Makefile (`make venv INSTALLER=uv|pip`) in a scratch
copy of the files the install reads (Makefile, pyproject.toml, README.md, lava_proprio/), with a
fresh, empty package cache, so every wheel is downloaded and unpacked again as on a fresh clone.
It prints each installer's seconds, ``uv_speedup`` (pip's seconds over uv's) and whether the two
venvs hold the same packages at the same versions. It downloads about 5 GB per installer and
needs about 12 GB of free disk under the scratch directory while it runs.

    .venv/bin/python benchmarks/install.py                 # both installers
    .venv/bin/python benchmarks/install.py --installers uv # one
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
INSTALL_FILES = ("Makefile", "pyproject.toml", "README.md")


def scratch_copy(where: Path) -> Path:
    """The files `make venv` reads, copied to ``where``."""
    where.mkdir(parents=True)
    for name in INSTALL_FILES:
        shutil.copy(ROOT / name, where / name)
    shutil.copytree(ROOT / "lava_proprio", where / "lava_proprio",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    return where


def timed_make_venv(installer: str, scratch: Path) -> tuple[float, list[str]]:
    """Seconds of `make venv INSTALLER=installer` with empty caches, and the venv's packages."""
    repo = scratch_copy(scratch / f"repo-{installer}")
    env = dict(os.environ)
    env.update({"UV_CACHE_DIR": str(scratch / f"uv-cache-{installer}"), "PIP_NO_CACHE_DIR": "1"})
    t0 = time.perf_counter()
    proc = subprocess.run(["make", "venv", f"INSTALLER={installer}"], cwd=repo, env=env,
                          capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"make venv INSTALLER={installer} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    freeze = subprocess.run([str(repo / ".venv/bin/python"), "-m", "pip", "freeze", "--exclude-editable"],
                            capture_output=True, text=True, check=True).stdout.split()
    # uv installs itself into the venv it uses; it is the tool, not one of the project's packages
    return seconds, sorted(p for p in freeze if not p.lower().startswith("uv=="))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--installers", default="uv,pip", help="comma-separated: uv, pip (default: both)")
    p.add_argument("--scratch", default=None, help="directory for the scratch copies (default: a temporary one)")
    a = p.parse_args()
    installers = [s.strip() for s in a.installers.split(",") if s.strip()]
    bad = set(installers) - {"uv", "pip"}
    if bad or not installers:
        p.error(f"--installers takes uv and/or pip, got {a.installers!r}")
    if shutil.which("make") is None:
        sys.exit("needs make")
    base = Path(a.scratch) if a.scratch else Path(tempfile.mkdtemp(prefix="lava-proprio-install-"))
    results = {}
    try:
        for installer in installers:
            seconds, packages = timed_make_venv(installer, base)
            results[installer] = (seconds, packages)
            print(f"make venv INSTALLER={installer}: {seconds:.1f} s ({len(packages)} packages)", flush=True)
    finally:
        if not a.scratch:
            shutil.rmtree(base, ignore_errors=True)
    if {"uv", "pip"} <= set(results):
        print(f"same packages and versions: {'yes' if results['uv'][1] == results['pip'][1] else 'no'}")
        print(f"uv_speedup: {results['pip'][0] / results['uv'][0]:.2f}")


if __name__ == "__main__":
    main()
