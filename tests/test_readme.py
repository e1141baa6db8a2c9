"""The README cannot go stale: every command in it is run here or by ``make demo``.

- The "What make demo does" block must equal the demo's own command list
  (``python -m lava_proprio.demo --dry-run``), which ``make demo`` runs.
- The Python quick start is executed as written, in a scratch directory.
- Every other ``lava-proprio`` / ``python -m`` line is run in order, in a
  scratch directory, with sizes shrunk so the suite stays fast (trials,
  epochs, repeats, hidden sizes, durations) and the hardware port replaced by
  the board emulator on a free local port. Nothing else about a command
  changes, so a renamed flag or subcommand fails here.
"""

from __future__ import annotations

import re
import shlex
import socket
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def _demo_block() -> str:
    part = README.split("<!-- demo-commands:start -->")[1].split("<!-- demo-commands:end -->")[0]
    return re.findall(r"```bash\n(.*?)```", part, flags=re.S)[0]


def _commands() -> list[str]:
    """The lines of the README's bash blocks that are commands of ours, outside the demo block."""
    demo = _demo_block()
    out = []
    for block in _blocks("bash"):
        if block == demo:
            continue
        for line in block.splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith(("lava-proprio ", "python -m lava_proprio")):
                out.append(line)
    return out


def test_demo_block_is_the_demo_command_list():
    from lava_proprio.demo import DEMO_DEFAULTS, demo_stages

    stages = demo_stages(Path("datasets/ycb10-demo.h5"), Path("runs/demo"), seed=0, **DEMO_DEFAULTS)
    readme_lines = [ln.strip() for ln in _demo_block().splitlines() if ln.strip()]
    assert len(readme_lines) == len(stages)
    for line, stage in zip(readme_lines, stages):
        if stage.name == "run":  # its trials come from the split written by the train stage
            assert line.startswith("lava-proprio run runs/demo/hybrid.net --source file:datasets/ycb10-demo.h5:")
        else:
            assert line == stage.command


def test_every_readme_command_parses():
    from lava_proprio.cli import build_parser

    parser = build_parser()
    lines = _commands() + [ln.strip() for ln in _demo_block().splitlines() if ln.strip()]
    assert lines, "the README lists no lava-proprio commands"
    for line in lines:
        if line.startswith("lava-proprio "):
            argv = [a.replace("TEST_TRIALS", "0") for a in shlex.split(line)[1:] if a != "&"]
            parser.parse_args(argv)  # raises SystemExit on an unknown flag or subcommand


# -- running them, at a small size -------------------------------------------------------------

#: flag -> value used here (the README's numbers are for people; these keep the suite fast)
SMALL = {
    "--trials-per-object": "3",  # 3 a class: the sweep carves a validation trial out of 2 training trials
    "--epochs": "1",
    "--repeats": "1",
    "--trials": "1",
    "--hidden": "8,8",
    "--duration": "0.5",
    "--seconds": "1",
    "--grid": "lr=0.01 snn.rf_decay=0.01,0.02",  # two points, one of them over an SNN parameter
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _shrink(argv: list[str], port: int, board_port: int) -> list[str]:
    out = []
    for i, a in enumerate(argv):
        if i > 0 and argv[i - 1] in SMALL:
            a = SMALL[argv[i - 1]]
        a = a.replace("5555", str(port)).replace("/dev/ttyUSB0", f"socket://127.0.0.1:{board_port}")
        out.append(a)
    if out[:1] == ["simulate"]:
        out += ["--objects", "orange", "tennis_ball", "--no-progress"]
    if out[:1] in (["train"], ["sweep"]):
        out += ["--hidden", SMALL["--hidden"], "--lstm-hidden", SMALL["--hidden"], "--quiet"]
    if out[:1] == ["record"] and "--auto" not in out:
        out += ["--auto", "--pause", "0.2"]
    return out


def test_readme_cli_commands_run_in_order(tmp_path):
    from lava_proprio.cli import main

    (tmp_path / "datasets").mkdir()  # as in the repository, where the README's commands run
    port, board_port = _free_port(), _free_port()
    emulators = []

    def emulate(args):
        emulators.append(subprocess.Popen([sys.executable, "-m", "lava_proprio.sensors.emulator", *args],
                                          cwd=tmp_path, stdout=subprocess.PIPE, text=True))
        emulators[-1].stdout.readline()  # it prints its URL once it listens

    try:
        emulate(["--tcp", str(board_port)])  # stands in for the board on /dev/ttyUSB0
        for line in _commands():
            argv = shlex.split(line)
            if argv[:3] == ["python", "-m", "lava_proprio.sensors.emulator"]:
                emulate(_shrink([a for a in argv[3:] if a != "&"], port, board_port))
                continue
            argv = _shrink(argv[1:], port, board_port)
            if argv[0] in ("train", "sweep"):  # a preset's schedule, cut to the small size
                argv += [a for flag in ("--epochs", "--repeats") if flag not in argv for a in (flag, SMALL[flag])]
            with pytest.MonkeyPatch.context() as mp:
                mp.chdir(tmp_path)
                code = main(argv)
            assert code == 0, f"README command failed (exit {code}): lava-proprio {' '.join(argv)}"
    finally:
        for proc in emulators:
            proc.terminate()
            proc.wait(timeout=10)
    assert (tmp_path / "runs/small/results.md").exists()
    assert (tmp_path / "runs/small/hybrid.net").exists()
    assert (tmp_path / "datasets/emulated.h5").exists()
    assert (tmp_path / "runs/paper/results.json").exists()


def test_readme_python_quick_start_runs(tmp_path):
    (tmp_path / "datasets").mkdir()
    code = _blocks("python")[0]
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "(12, 4, 2100) -> (12, 8, 6000)" in proc.stdout
    assert "test accuracy:" in proc.stdout
    assert (tmp_path / "runs/quick/hybrid.net").exists()
    # it plays the run's test trials, prints the history with named columns, and shows no bar
    import json

    test = json.loads((tmp_path / "runs/quick/split.json").read_text())["test"]
    header = next(line for line in proc.stdout.splitlines() if line.split()[:3] == ["trial", "label", "decision"])
    rows = proc.stdout.split(header)[1].strip().splitlines()
    assert sorted(int(r.split()[0]) for r in rows) == sorted(test)
    assert rows[0].split()[1] in ("orange", "tennis_ball", "sugar_box")
    assert "%|" not in proc.stderr and "it/s" not in proc.stderr, proc.stderr[-3000:]
