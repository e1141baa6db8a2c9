"""The Python examples of docs/ run as written (with a test's files in place of the example names)."""

import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _python_blocks(page: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", (DOCS / page).read_text(), flags=re.S)


def _run(code: str, cwd) -> str:
    proc = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout


def _substitute(code: str, names: dict) -> str:
    for old, new in names.items():
        assert old in code, f"the example no longer holds {old!r}: update this test with it"
        code = code.replace(old, new)
    return code


def test_dataset_format_example_writes_and_encodes_its_three_trials(tmp_path):
    from lava_proprio.data import read_dataset

    _run(_python_blocks("dataset-format.md")[0], tmp_path)
    data = read_dataset(tmp_path / "example.h5")
    assert list(data.lengths) == [2100, 2100, 1960]
    assert data.label_names == ["apple", "tennis_ball"] and list(data.labels) == [0, 1, 1]
    assert data.spikes is not None and data.spikes.shape[:2] == (3, 8)
    with h5py.File(tmp_path / "example.h5") as f:
        assert f.attrs["kind"] == "simulated"


def test_deploy_example_prints_the_finished_trials_with_the_models_class_names(trained_run, tmp_path):
    from lava_proprio.data import read_dataset
    from lava_proprio.deploy import export_netx

    data_path, run_dir = trained_run
    model = export_netx(run_dir, tmp_path / "model.net")
    code = _substitute(_python_blocks("deploy.md")[0],
                       {'"model.net"': repr(str(model)), "DATA.h5:3,17,42": f"{data_path}:0,4"})
    out = _run(code, tmp_path).splitlines()
    header = next(k for k, line in enumerate(out) if line.split()[:3] == ["trial", "label", "decision"])
    rows = [line.split() for line in out[header + 1:]]
    names = read_dataset(data_path, spikes=False).label_names
    assert [int(r[0]) for r in rows] == [0, 4]
    assert all(r[1] in names and r[2] in names + ["-"] for r in rows), rows


def test_sources_example_plays_its_trials_through_the_encoder(trained_run, tmp_path):
    from lava_proprio.data import read_dataset

    data_path, _ = trained_run
    code = _substitute(_python_blocks("sources.md")[0],
                       {'"dataset.h5"': repr(str(data_path)), "trials=[3, 17, 42]": "trials=[1, 2]"})
    code += "\nprint('steps', src.schedule.total_steps)\n"
    out = _run(code, tmp_path)
    steps = int(out.split("steps")[1].split()[0])
    n_steps = read_dataset(data_path).spikes.shape[-1]
    # the two trials on the 1 ms grid, and the pauses around them
    assert 2 * n_steps <= steps < 2 * n_steps + 1000, out
