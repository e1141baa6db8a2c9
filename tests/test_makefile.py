"""The Makefile finds a Python 3.10 by itself, and says what to install when there is none."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _scratch(tmp_path):
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy(ROOT / name, tmp_path / name)
    return tmp_path


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_without_any_python310_it_stops_and_says_what_to_install(tmp_path):
    scratch = _scratch(tmp_path)
    bare = tmp_path / "bin"
    bare.mkdir()
    for tool in ("sh", "make", "env", "touch", "echo", "test", "["):
        found = shutil.which(tool)
        if found:
            os.symlink(found, bare / tool)
    proc = subprocess.run(["make", "venv"], cwd=scratch, capture_output=True, text=True,
                          env={"PATH": str(bare), "HOME": str(tmp_path / "home")})
    assert proc.returncode != 0
    assert "no Python 3.10 found" in proc.stderr
    assert "pyenv install 3.10" in proc.stderr
    assert not (scratch / ".venv").exists()


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_the_python_it_picks_is_a_310(tmp_path):
    scratch = _scratch(tmp_path)
    proc = subprocess.run(["make", "-n", "venv"], cwd=scratch, capture_output=True, text=True)
    found = re.search(r'if \[ -z "([^"]*)" \]', proc.stdout)
    assert found, proc.stdout
    python = found.group(1)
    if not python:
        pytest.skip("this machine has no Python 3.10 (the other test covers that case)")
    version = subprocess.run([python, "-c", "import sys; print(sys.version_info[:2])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    assert version == "(3, 10)"
    assert sys.version_info[:2] == (3, 10)  # and the suite itself runs in the venv made from it


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
@pytest.mark.parametrize("installer, expected", [
    (None, "-m uv pip install --python .venv/bin/python -e '.[dev,ray]'"),
    ("uv", "-m uv pip install --python .venv/bin/python -e '.[dev,ray]'"),
    ("pip", ".venv/bin/python -m pip install -e '.[dev,ray]'"),
])
def test_the_install_runs_through_uv_unless_told_pip(tmp_path, installer, expected):
    scratch = _scratch(tmp_path)
    args = ["make", "-n", "-B", "venv"] + ([f"INSTALLER={installer}"] if installer else [])
    proc = subprocess.run(args, cwd=scratch, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert expected in proc.stdout
    if installer == "pip":
        assert "uv pip" not in proc.stdout and "'uv>=" not in proc.stdout


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_an_unknown_installer_stops_before_anything_is_made(tmp_path):
    scratch = _scratch(tmp_path)
    proc = subprocess.run(["make", "venv", "INSTALLER=conda"], cwd=scratch, capture_output=True, text=True)
    assert proc.returncode != 0
    assert "INSTALLER must be uv or pip, got 'conda'" in proc.stderr
    assert not (scratch / ".venv").exists()
