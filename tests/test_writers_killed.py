"""Every kind of file the package writes survives its writer being killed (SIGKILL) mid-write.

A child process runs the real writer of each artifact over an existing file. The child's
``os.replace`` is wrapped so that, when the finished temporary file is about to be renamed over
the target, it signals and waits: the parent then SIGKILLs it. (The dataset is also killed while
h5py is still writing a large temporary file, with no hook at all.) The old file must be intact
and readable, a temporary file must be left (the kill hit a write under way), and the next write
of the same file must remove it (lava_proprio.atomic names temporaries by process id and clears
those of dead processes).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from sigkill import child_env, kill_when

# The writers, one per artifact. ``variant`` changes the content so old and new differ.
WRITERS = r'''
import json, os, sys, time
from pathlib import Path
import numpy as np


def dataset(target, variant):
    from lava_proprio.data import write_dataset
    n = int(os.environ.get("KILL_TEST_TRIALS", "4"))
    rng = np.random.default_rng(variant)
    raw = rng.random((n, 4, 350)).astype(np.float32)
    write_dataset(target, raw, np.arange(n) % 2, 350.0, ["a", "b"])


def appended_trial(target, variant):
    from lava_proprio.data import append_trial
    append_trial(target, np.random.default_rng(variant).random((4, 350)), "c")


def simulated_dataset(target, variant):
    from lava_proprio.sim import simulate_dataset
    simulate_dataset(target, trials_per_object=1, seed=variant, workers=1, objects=["tennis_ball"],
                     progress=False)


def netx_model(target, variant):
    import torch
    import lava.lib.dl.slayer as slayer
    from lava_proprio.deploy import export_blocks
    torch.manual_seed(variant)
    p = {"threshold": 1.25, "current_decay": 0.25, "voltage_decay": 0.03}
    blocks = torch.nn.ModuleList([slayer.block.cuba.Dense(p, 4, 6), slayer.block.cuba.Dense(p, 6, 2)])
    export_blocks(blocks, target)


def checkpoints(target, variant):
    # the real training loop writes best.pt and last.pt after every epoch; the hook stops the
    # write of the target in epoch ``variant``
    import torch
    from lava_proprio.models import CubaSNN
    from lava_proprio.training import train_torch
    from lava_proprio.training.synthetic import timing_spikes
    x, y = timing_spikes(4, 2, 4, 60, spikes_per_channel=4, seed=0)
    torch.manual_seed(0)
    train_torch(CubaSNN(4, 2, hidden=(6, 6)), x, y, epochs=3, lr=0.01, batch_size=4, seed=1,
                progress=False, checkpoint_dir=Path(target).parent, resume=False)


def results_json(target, variant):
    from lava_proprio.training.run_dir import RunDir
    RunDir(Path(target).parent).write_results({"model_keys": ["knn-raw"], "variant": variant,
                                               "padding": "x" * 100000})


def figure(target, variant):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from lava_proprio.atomic import save_figure
    fig, ax = plt.subplots()
    ax.plot(np.random.default_rng(variant).random(100))
    save_figure(fig, target)


WRITERS = dict(dataset=dataset, appended_trial=appended_trial, simulated_dataset=simulated_dataset,
               netx_model=netx_model, checkpoints=checkpoints, best_checkpoint=checkpoints,
               results_json=results_json, figure=figure)
'''

CHILD = WRITERS + r'''
case, target, marker, variant, nth = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
if nth > 0:
    real_replace, calls = os.replace, []

    def held_replace(src, dst, *args, **kwargs):
        if os.path.basename(os.fspath(dst)) == os.path.basename(target):
            calls.append(dst)
            if len(calls) == nth:  # the new file is complete in its temporary: stop before the rename
                Path(marker).write_text(os.fspath(src))
                time.sleep(600)
        return real_replace(src, dst, *args, **kwargs)

    os.replace = held_replace
WRITERS[case](target, variant)
'''

_NS: dict = {}
exec(WRITERS, _NS)  # the same writers, run in this process for the old file and the later run


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _temporaries(target: Path) -> list[Path]:
    return sorted(p for p in target.parent.iterdir() if p.name.startswith(f".{target.name}."))


def _readable(case: str, target: Path):
    if case in ("dataset", "appended_trial", "simulated_dataset"):
        from lava_proprio.data import read_dataset

        return read_dataset(target).n_trials
    if case == "netx_model":
        from lava_proprio.deploy import load_layers

        return len(load_layers(target))
    if case in ("checkpoints", "best_checkpoint"):
        import torch

        return torch.load(target, weights_only=True)["epoch"]
    if case == "results_json":
        return json.loads(target.read_text())["variant"]
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return True


def _kill_when_held(case, target: Path, variant: int, nth: int) -> str:
    marker = target.parent / f"held-{case}"
    kill_when(CHILD, [case, target, marker, variant, nth], marker.exists, timeout=120, poll=0.02)
    held = marker.read_text()
    marker.unlink()
    return held


CASES = {  # artifact: (file name, hook on the n-th rename of it)
    "dataset": ("data.h5", 1),
    "appended_trial": ("data.h5", 1),
    "simulated_dataset": ("sim.h5", 1),
    "netx_model": ("model.net", 1),
    "checkpoints": ("last.pt", 2),
    "best_checkpoint": ("best.pt", 1),  # the first one: there is no old file, and none may appear
    "results_json": ("results.json", 1),
    "figure": ("accuracy_over_time.png", 1),
}


@pytest.mark.parametrize("case", list(CASES))
def test_sigkill_mid_write_keeps_the_old_file_and_the_next_write_cleans_up(case, tmp_path):
    name, nth = CASES[case]
    target = tmp_path / name
    if case == "appended_trial":
        _NS["WRITERS"]["dataset"](target, 0)
    elif case not in ("checkpoints", "best_checkpoint"):
        _NS["WRITERS"][case](target, 0)
    # checkpoints: the child itself wrote epoch 0's last.pt before the hook holds epoch 1's
    before = _digest(target) if target.exists() else None
    old = _readable(case, target) if target.exists() else None
    held = _kill_when_held(case, target, 1, nth)
    if case == "best_checkpoint":
        assert not target.exists()  # no half-written file appears where there was none
    else:
        if before is not None:
            assert _digest(target) == before  # untouched, byte for byte
            assert _readable(case, target) == old
        if case == "checkpoints":
            assert _readable(case, target) == 0  # epoch 0's checkpoint, whole
    left = _temporaries(target)
    assert left and str(left[0]) == held, left  # the kill hit a write under way
    _NS["WRITERS"][case](target, 2)  # a later run
    assert _temporaries(target) == []
    _readable(case, target)


def test_sigkill_while_hdf5_is_still_writing_the_temporary(tmp_path):
    # no hook: the child writes a ~50 MB dataset and is killed while the temporary file grows
    target = tmp_path / "big.h5"
    _NS["WRITERS"]["dataset"](target, 0)
    before = _digest(target)

    def growing():
        tmp = _temporaries(target)
        return bool(tmp) and tmp[0].stat().st_size > 1 << 20

    kill_when(CHILD, ["dataset", target, "-", 1, 0], growing, env=child_env(KILL_TEST_TRIALS=9000),
              timeout=120, poll=0.005)
    assert _digest(target) == before and _readable("dataset", target) == 4
    assert _temporaries(target)
    _NS["WRITERS"]["dataset"](target, 2)
    assert _temporaries(target) == [] and _readable("dataset", target) == 4


def test_a_live_writers_temporary_is_not_removed(tmp_path):
    from lava_proprio.atomic import remove_stale_temporaries

    target = tmp_path / "f.json"
    alive = tmp_path / f".f.json.{os.getppid()}.abc.tmp"  # our parent process runs
    dead = tmp_path / ".f.json.999999999.abc.tmp"          # no such process
    other = tmp_path / ".g.json.999999999.abc.tmp"         # another file's
    for p in (alive, dead, other):
        p.write_text("x")
    assert remove_stale_temporaries(target) == [dead]
    assert alive.exists() and other.exists() and not dead.exists()
    assert np.all([alive.exists(), other.exists()])
