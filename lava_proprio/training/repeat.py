"""One (model, repeat) training: the unit of work of the protocol and the sweep.

:func:`train_repeat` trains one model with one seed on given train trials,
evaluates it on given evaluation trials and writes its repeat directory
(``model.pt``, ``config.json``, ``history.json``, ``eval.json``, and the
torch models' ``last.pt``/``best.pt``). The protocol's local loop and its
Ray tasks call it alike (:mod:`lava_proprio.training.executor`), and so do
the sweep's points, so every executor trains the same way.
"""

from __future__ import annotations

import os
import socket
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lava_proprio.training.protocol import (LSTM_LR, TORCH_KEYS, evaluate_model, model_kwargs, read_json,
                                            write_json)


@dataclass(frozen=True)
class RepeatSpec:
    """What one (model, repeat) training needs besides the data.

    ``train``/``test`` are trial indices into the dataset (the protocol's test
    split, or the sweep's validation trials); ``settings`` holds the
    protocol's training settings (``epochs``, ``lr``, ``lstm_lr``,
    ``batch_size``, ``hidden``, ``lstm_hidden``, ``window_ms``,
    ``stride_ms``, ``step_ms``, ``eval_every``, ``weight_norm``,
    ``lr_schedule``, ``hold_balance``, ``input_gain``, ``device``,
    ``accel``).
    """

    key: str
    repeat: int
    seed: int
    train: tuple
    test: tuple
    rdir: str
    dataset: str
    settings: dict = field(hash=False)
    resume: bool = True
    progress: bool = False

    @property
    def label(self) -> str:
        return f"{self.key} repeat {self.repeat}"

    @property
    def epochs(self):
        """What eval.json records as trained epochs (None for the kNNs)."""
        return int(self.settings["epochs"]) if self.key in TORCH_KEYS else None

    @property
    def lr_schedule(self):
        return self.settings["lr_schedule"] if self.key in TORCH_KEYS else None


def finished_eval(spec: RepeatSpec) -> dict | None:
    """The repeat's eval.json when it was trained as ``spec`` asks (resume keeps it), else None."""
    done = Path(spec.rdir) / "eval.json"
    if not (spec.resume and done.is_file()):
        return None
    kept = read_json(done)
    # files from before lr_schedule was recorded were constant-rate runs
    schedule = kept.get("lr_schedule", "constant" if spec.lr_schedule else None)
    if schedule != spec.lr_schedule or kept.get("epochs") != spec.epochs:
        return None
    return kept


def check_writable(directory) -> None:
    """An OSError naming the directory and this host when this process cannot write ``directory``."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-probe.", dir=directory)
        os.close(fd)
        os.remove(probe)
    except OSError as exc:
        raise OSError(
            f"cannot write the run directory {directory} on host {socket.gethostname()}: "
            f"{exc.strerror or exc}; every worker must reach RUN_DIR at the same path "
            f"(a shared filesystem on a cluster, see docs/scale.md)"
        ) from None


def train_repeat(data, spec: RepeatSpec) -> dict:
    """Train, save and evaluate one (model, repeat); returns what eval.json holds.

    ``data`` is the dataset (:class:`lava_proprio.data.ProprioData`) with
    spikes when the model needs them.
    """
    import torch

    from lava_proprio.models import MODEL_CLASSES
    from lava_proprio.training.loop import pick_device

    rdir = Path(spec.rdir)
    check_writable(rdir)
    s = spec.settings
    key, k, rseed = spec.key, int(spec.repeat), int(spec.seed)
    train, test = np.asarray(spec.train, dtype=int), np.asarray(spec.test, dtype=int)
    cls = MODEL_CLASSES[key]
    x = data.spikes if cls.input_kind == "spikes" else data.raw
    lengths_test = None if cls.input_kind == "spikes" else data.lengths[test]
    y_train, y_test = data.labels[train], data.labels[test]
    # a repeat trained another way is retrained from scratch, not resumed
    done = rdir / "eval.json"
    other_schedule = (spec.resume and done.is_file()
                      and read_json(done).get("lr_schedule", "constant" if spec.lr_schedule else None)
                      != spec.lr_schedule)
    kwargs = model_kwargs(key, data, s["hidden"], s["lstm_hidden"], s["window_ms"], s["stride_ms"], rseed,
                          s["weight_norm"], s["hold_balance"], s["input_gain"])
    torch.manual_seed(rseed)
    np.random.seed(rseed % (2**32))
    model = cls(**kwargs)
    t0 = time.perf_counter()
    if key in TORCH_KEYS:
        model.fit(
            x[train], y_train, epochs=int(s["epochs"]),
            lr=float(s["lstm_lr"] or LSTM_LR) if key == "lstm" else float(s["lr"]),
            batch_size=int(s["batch_size"]), eval_data=(x[test], y_test), device=s["device"], seed=rseed,
            checkpoint_dir=rdir, resume=spec.resume and not other_schedule, progress=spec.progress,
            desc=f"{key} #{k}", accel=s["accel"], eval_every=int(s["eval_every"]),
            lr_schedule=s["lr_schedule"],
        )
        history = model.history
    else:
        model.fit(x[train], y_train)
        history = []
    fit_s = time.perf_counter() - t0
    config = {
        "model_key": key, "model_class": cls.__name__, "kwargs": model.config(),
        "input_kind": cls.input_kind, "channel_names": list(data.channel_names),
        "label_names": list(data.label_names), "dataset": spec.dataset,
        "sample_rate_hz": float(data.sample_rate_hz), "repeat": k, "seed": rseed,
        "n_steps": int(x.shape[-1]),
    }
    model.save(rdir / "model.pt", metadata=config)
    write_json(rdir / "config.json", config)
    write_json(rdir / "history.json", history)
    ev = evaluate_model(model, x[test], y_test, step_ms=int(s["step_ms"]), lengths=lengths_test,
                        n_classes=data.n_classes)
    ev.update({"epochs": spec.epochs, "lr_schedule": spec.lr_schedule, "fit_seconds": fit_s,
               "device": str(pick_device(s["device"])),
               "seed": rseed, "test_indices": [int(i) for i in test]})
    if key not in TORCH_KEYS:
        ev["k"] = int(model.k_)
        ev["cv_scores"] = {str(a): b for a, b in model.cv_scores_.items()}
    write_json(done, ev)
    return ev
