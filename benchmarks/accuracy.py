"""Accuracy of every model against the information in the data, with the ``cpu`` preset.

Prints, for a dataset (default: the demo's, simulated first when it is missing):

* information ceilings: a 5-fold logistic regression on the input spike counts in 100 ms
  windows and over the whole trial, and on the raw readings (what any model could read);
* each model's train and test accuracy on the protocol's split (``seed`` 0), mean and std
  over ``--seeds`` training seeds, with the ``cpu`` preset (what ``make demo`` trains);
* the SNNs' training time per seed;
* with both SNNs, ``hybrid_minus_cuba: D +- SE``: the hybrid's test accuracy minus CUBA's,
  the mean over the seeds of the paired per-seed differences (repeat k of both networks
  trains at the same weight seed on the same split) and its standard error; a difference
  within about two standard errors is one the seeds cannot resolve;
* last, ``hybrid_gap: X``: the best non-spiking model's mean test accuracy minus the
  hybrid's (negative: the hybrid is the most accurate).

Usage::

    python benchmarks/accuracy.py [DATA.h5] [--seeds 3] [--out RUN_DIR] [--models all] [--executor local]
        [--snn NAME=VALUE ...] [--epochs N]

``--snn`` sets an SNN parameter on top of the preset's network, as ``lava-proprio train --snn``
does (e.g. ``--snn rf_threshold=2``; ``--snn cuba.NAME=VALUE`` for one network alone), so that a
setting chosen on validation can be checked on another dataset with the same command; the printed
header names it. ``--epochs N`` trains every model that trains by epochs (the SNNs and the LSTM)
for N epochs instead of the preset's 40, as ``lava-proprio train --epochs`` does.

RUN_DIR (default: a temporary directory) holds the protocol run; an existing one resumes.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from lava_proprio.cli.train import snn_param

DEMO = Path("datasets/ycb10-demo.h5")
SPIKING = ("hybrid", "cuba")


def simulate_demo(path: Path) -> None:
    """The demo's dataset (10 objects x 20 trials, seed 0), with the commands ``make demo`` runs."""
    from lava_proprio.demo import DEMO_DEFAULTS, demo_stages

    stages = demo_stages(path, path.parent / "unused-run", seed=0, **DEMO_DEFAULTS)
    for argv in (stage.argv for stage in stages if stage.name in ("simulate", "encode")):
        print("lava-proprio " + " ".join(argv), flush=True)
        subprocess.run([sys.executable, "-m", "lava_proprio", *argv], check=True)


def linear_probe(features: np.ndarray, labels: np.ndarray) -> float:
    """5-fold (fewer for small classes) cross-validated accuracy of a logistic regression on ``features``."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import StratifiedKFold, cross_val_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    folds = min(5, int(np.bincount(labels).min()))
    clf = make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=3000))
    cv = StratifiedKFold(folds, shuffle=True, random_state=0)
    return float(cross_val_score(clf, features.reshape(len(features), -1), labels, cv=cv).mean())


def window_counts(spikes: np.ndarray, window: int = 100) -> np.ndarray:
    """(trials, channels, windows) spike counts in consecutive ``window``-step (ms) windows."""
    n, c, t = spikes.shape
    return spikes[:, :, : t // window * window].reshape(n, c, t // window, window).sum(-1, dtype=np.float32)


def ceilings(data) -> dict:
    """5-fold logistic-regression accuracies on what the models read."""
    spikes = np.asarray(data.spikes, dtype=np.float32)
    return {
        "spike counts, 100 ms windows": linear_probe(window_counts(spikes), data.labels),
        "spike counts, whole trial": linear_probe(spikes.sum(-1), data.labels),
        "raw readings": linear_probe(np.asarray(data.raw, dtype=np.float32), data.labels),
    }


def paired_difference(a, b) -> tuple[float, float]:
    """Mean of the paired differences ``a[k] - b[k]`` and its standard error (0 for one pair)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim != 1 or a.shape != b.shape or not len(a):
        raise ValueError(f"need two equally long, non-empty sequences, got {a.size} and {b.size} values")
    d = a - b
    se = float(np.std(d, ddof=1) / np.sqrt(len(d))) if len(d) > 1 else 0.0
    return float(np.mean(d)), se


def train_accuracy(run_dir: Path, key: str, data, train) -> list[float]:
    """Each repeat's accuracy on the training trials it was fitted on."""
    from lava_proprio.models import load_model

    out = []
    for model_path in sorted((run_dir / key).glob("repeat_*/model.pt")):
        model = load_model(model_path)
        x = data.spikes if model.input_kind == "spikes" else data.raw
        lengths = None if model.input_kind == "spikes" else data.lengths[train]
        out.append(model.score(x[train], data.labels[train], lengths=lengths))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dataset", nargs="?", default=None, help=f"dataset file (default: {DEMO}, simulated if missing)")
    p.add_argument("--seeds", type=int, default=3, help="training seeds per model (the protocol's repeats)")
    p.add_argument("--out", default=None, help="run directory (default: temporary)")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local: one training after another (the timings reported); ray: single-threaded "
                        "trainings side by side on an embedded Ray (faster on 2 cores, other timings)")
    p.add_argument("--models", default="all",
                   help="comma list of models (default: all; the SNNs and one non-spiking model at least)")
    p.add_argument("--snn", action="append", type=snn_param, default=[], metavar="NAME=VALUE",
                   help="an SNN parameter on top of the cpu preset's network (as lava-proprio train --snn); "
                        "repeatable")
    p.add_argument("--epochs", type=int, default=None,
                   help="epochs of the SNNs and the LSTM (default: the cpu preset's)")
    a = p.parse_args(argv)

    from lava_proprio.data import read_dataset
    from lava_proprio.training import run_protocol
    from lava_proprio.training.protocol import resolve_models

    keys = resolve_models(a.models)
    if "hybrid" not in keys or all(k in SPIKING for k in keys):
        raise SystemExit(f"--models {a.models}: hybrid_gap needs the hybrid and a non-spiking model")
    path = Path(a.dataset) if a.dataset else DEMO
    if a.dataset is None and not path.is_file():
        simulate_demo(path)
    data = read_dataset(path)
    if data.spikes is None:
        raise SystemExit(f"{path} has no encoded spikes; run `lava-proprio encode {path}` first")
    t0 = time.perf_counter()
    print(f"dataset: {path} ({len(data.labels)} trials, {data.n_classes} classes)")
    print("information ceilings (5-fold logistic regression on all trials):")
    for name, acc in ceilings(data).items():
        print(f"  {name}: {acc:.3f}")

    with tempfile.TemporaryDirectory(prefix="accuracy-") as tmp:
        run_dir = Path(a.out) if a.out else Path(tmp)
        results = run_protocol(path, run_dir, models=a.models, executor=a.executor,
                               cpus_per_task=1 if a.executor == "ray" else None, preset="cpu", repeats=a.seeds,
                               epochs=a.epochs, snn=dict(a.snn), progress=False, report=False, log=lambda *_: None)
        import json

        split = json.loads((run_dir / "split.json").read_text())
        train = np.asarray(split["train"])
        changed = "".join(f", {k}={v}" for k, v in a.snn) + (f", {a.epochs} epochs" if a.epochs is not None else "")
        print(f"models (cpu preset{changed}, {a.seeds} seeds, {results['n_train']} train / {results['n_test']} test "
              f"trials): train accuracy, test accuracy (mean +- std)")
        means = {}
        for key in results["model_keys"]:
            tr = train_accuracy(run_dir, key, data, train)
            te = results[key]["accuracies"]
            means[key] = float(np.mean(te))
            line = (f"  {key:10s} train {np.mean(tr):.3f} +- {np.std(tr):.3f}   "
                    f"test {np.mean(te):.3f} +- {np.std(te):.3f}")
            if key in SPIKING:
                secs = [json.loads(f.read_text())["fit_seconds"]
                        for f in sorted((run_dir / key).glob("repeat_*/eval.json"))]
                line += f"   training {np.mean(secs):.0f} s per seed (max {np.max(secs):.0f} s)"
            print(line, flush=True)
    print(f"total time: {time.perf_counter() - t0:.0f} s")
    if all(k in results["model_keys"] for k in SPIKING):
        hybrid, cuba = results["hybrid"]["accuracies"], results["cuba"]["accuracies"]
        diff, se = paired_difference(hybrid, cuba)
        print(f"hybrid_minus_cuba: {diff:+.3f} +- {se:.3f} ({len(hybrid)} paired seeds)")
    best = max(v for k, v in means.items() if k not in SPIKING)
    print(f"hybrid_gap: {best - means['hybrid']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
