"""Start a Python child on this checkout's package and SIGKILL it when a condition holds.

A module with a unique name (not conftest), shared by the tests that kill real writers.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import lava_proprio

ROOT = Path(lava_proprio.__file__).resolve().parents[1]


def child_env(**extra) -> dict:
    """The environment of a child that imports this checkout's ``lava_proprio``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
    env.update({k: str(v) for k, v in extra.items()})
    return env


def kill_when(code: str, args, ready, env=None, timeout: float = 300.0, poll: float = 0.01,
              delay: float = 0.0) -> int:
    """Run ``python -c code *args``; SIGKILL it once ``ready()`` is true (after ``delay`` s).

    Fails if the child ends by itself first (with its stderr) or ``ready`` never holds;
    returns the child's exit status (``-SIGKILL``).
    """
    child = subprocess.Popen([sys.executable, "-c", code, *map(str, args)], env=env or child_env(),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout
    try:
        while not ready():
            if child.poll() is not None:
                raise AssertionError(f"the child ended before it was killed: {child.stderr.read()[-2000:]}")
            if time.monotonic() > deadline:
                raise AssertionError(f"the child did not get there in {timeout:g} s")
            time.sleep(poll)
        time.sleep(delay)
        child.send_signal(signal.SIGKILL)
        child.wait(30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == -signal.SIGKILL, child.returncode
    return child.returncode
