"""The one atomic writer: files get the user's umask, failures leave the old file and no temp file."""

import os
import stat

import numpy as np
import pytest
import torch

from lava_proprio.atomic import replace_file, save_figure, write_json, write_text
from lava_proprio.data import write_dataset
from lava_proprio.models.utils import atomic_torch_save


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


def _writers(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def figure(p):
        fig, ax = plt.subplots()
        ax.plot([0, 1])
        save_figure(fig, p)

    return {
        "x.json": lambda p: write_json(p, {"a": 1}),
        "x.md": lambda p: write_text(p, "# hi\n"),
        "x.png": figure,
        "x.pt": lambda p: atomic_torch_save({"w": torch.zeros(2)}, p),
        "x.h5": lambda p: write_dataset(p, np.zeros((2, 1, 8)), [0, 1], 350.0, ["a", "b"]),
    }


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o027, 0o640), (0o077, 0o600)])
def test_new_files_get_the_users_umask(tmp_path, umask, mask, expected):
    umask(mask)
    for name, write in _writers(tmp_path).items():
        path = tmp_path / name
        write(path)
        assert _mode(path) == expected, name
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp") or p.startswith(".")]


def test_replacing_keeps_the_files_mode(tmp_path, umask):
    path = tmp_path / "x.json"
    write_json(path, {"a": 1})
    os.chmod(path, 0o664)
    write_json(path, {"a": 2})
    assert _mode(path) == 0o664
    assert path.read_text() == '{\n "a": 2\n}\n'


def test_failure_leaves_the_old_file_and_no_temp_file(tmp_path):
    path = tmp_path / "x.txt"
    write_text(path, "good")

    def bad(tmp):
        with open(tmp, "w") as fh:
            fh.write("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        replace_file(path, bad)
    assert path.read_text() == "good"
    assert os.listdir(tmp_path) == ["x.txt"]


def test_missing_folder_is_named_when_not_made(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        replace_file(tmp_path / "nope" / "x", lambda tmp: None, make_parents=False)
    replace_file(tmp_path / "made" / "x", lambda tmp: None)
    assert (tmp_path / "made" / "x").is_file()
