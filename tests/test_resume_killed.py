"""Protocol-level resume: `lava-proprio train` killed mid-epoch and mid-repeat, then run again.

The killed run goes on from what it had saved (finished repeats kept, the repeat under way from
its last.pt) and must end bit for bit where an uninterrupted run ends: every model.pt tensor,
every history and every evaluation, for the CUBA SNN and for the hybrid with its held balance.
A later run with a larger --epochs continues the finished repeats instead of starting over, and
ends where a run asked for those epochs from the start ends.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from lava_proprio.cli import main
from lava_proprio.training.synthetic import write_synthetic_dataset
from sigkill import kill_when
MODELS = ("cuba", "hybrid")
REPEATS = 2

# `lava-proprio train` as a user runs it, each training batch slowed down by 30 ms so that
# a kill lands inside an epoch (the sleep changes no number).
SLOW_TRAIN = r'''
import sys, time
from lava_proprio.models import fitting
from lava_proprio.cli import main
original = fitting.Trainer.train
def slow(self, *a, **k):
    time.sleep(0.03)
    return original(self, *a, **k)
fitting.Trainer.train = slow
sys.exit(main(sys.argv[1:]))
'''


def _args(data, out, epochs):
    return ["train", str(data), "--model", ",".join(MODELS), "--epochs", str(epochs), "--repeats",
            str(REPEATS), "--out", str(out), "--hidden", "6,6", "--batch-size", "4", "--lr", "0.01",
            "--lr-schedule", "constant", "--hold-balance", "on", "--quiet",
            # every epoch evaluated: a run continued from 3 epochs to 4 keeps the evaluation of its
            # earlier last epoch, which a 4-epoch run with sparser evaluations would not have made
            "--eval-every", "1"]


def _outcome(run: Path) -> dict:
    out = {}
    for key in MODELS:
        for k in range(REPEATS):
            rdir = run / key / f"repeat_{k}"
            ev = json.loads((rdir / "eval.json").read_text())
            ev.pop("fit_seconds")
            state = torch.load(rdir / "model.pt", weights_only=False)
            out[key, k] = (ev, json.loads((rdir / "history.json").read_text()), state)
    return out


def _same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for key in a:
        (ev_a, hist_a, st_a), (ev_b, hist_b, st_b) = a[key], b[key]
        assert ev_a == ev_b, key
        assert hist_a == hist_b, key
        _same_tensors(st_a, st_b, key)


def _same_tensors(x, y, where):
    if isinstance(x, torch.Tensor):
        assert torch.equal(x, y), where
    elif isinstance(x, dict):
        assert x.keys() == y.keys(), where
        for k in x:
            _same_tensors(x[k], y[k], (where, k))
    elif isinstance(x, (list, tuple)):
        assert len(x) == len(y), where
        for i, (u, v) in enumerate(zip(x, y)):
            _same_tensors(u, v, (where, i))
    else:
        assert x == y, where


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return write_synthetic_dataset(tmp_path_factory.mktemp("data") / "syn.h5", n_per_class=6,
                                   n_classes=2, n_sensors=2, steps=120, seed=0)


def test_killed_train_resumes_to_the_uninterrupted_result(data, tmp_path, capsys, monkeypatch):
    straight = tmp_path / "straight"
    assert main(_args(data, straight, 3)) == 0

    killed = tmp_path / "killed"
    # kill once the hybrid's second repeat has saved its first epoch: the CUBA repeats and the
    # hybrid's first are done, the hybrid's second is in its second epoch
    last = killed / "hybrid" / f"repeat_{REPEATS - 1}" / "last.pt"
    kill_when(SLOW_TRAIN, _args(data, killed, 3), last.exists, delay=0.1)
    cut = killed / "hybrid" / f"repeat_{REPEATS - 1}"
    assert not (cut / "eval.json").exists()  # killed before that repeat ended ...
    epoch = torch.load(last, weights_only=False)["epoch"]
    assert epoch < 2  # ... and before its last epoch
    assert (killed / "hybrid" / "repeat_0" / "eval.json").exists()

    capsys.readouterr()
    assert main(_args(data, killed, 3)) == 0  # the same command again
    _same(_outcome(killed), _outcome(straight))

    # more epochs later: the finished repeats continue from their last.pt (one more epoch each,
    # not four) ...
    from lava_proprio.models import fitting

    epochs = []
    original = fitting.epoch_learning_rate

    def counted(*a, **k):  # called once at the start of every training epoch
        epochs[-1] += 1
        return original(*a, **k)

    monkeypatch.setattr(fitting, "epoch_learning_rate", counted)
    epochs.append(0)
    assert main(_args(data, killed, 4)) == 0
    longer = _outcome(killed)
    for key in longer:
        hist = longer[key][1]
        assert len(hist) == 4 and hist[:3] == _outcome(straight)[key][1]
    # ... and end where a 4-epoch run from the start ends
    epochs.append(0)
    assert main(_args(data, tmp_path / "four", 4)) == 0
    _same(longer, _outcome(tmp_path / "four"))
    assert epochs == [len(MODELS) * REPEATS, 4 * len(MODELS) * REPEATS]
