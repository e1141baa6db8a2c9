"""The paper's experiment protocol (Table III and Fig. 7).

One stratified 80/20 split per run, shared by every model (``split.json``);
``repeats`` trainings of each model with different seeds (seed + repeat);
accuracy on the test split, its mean and standard deviation over repeats,
and accuracy over time every 100 ms.

RUN_DIR layout::

    split.json                          {"seed", "train", "test", ...}
    <model_key>/repeat_<k>/model.pt     last-epoch model (load_model)
    <model_key>/repeat_<k>/config.json  class, kwargs, names, dataset path
    <model_key>/repeat_<k>/last.pt      resumable checkpoint (torch models)
    <model_key>/repeat_<k>/best.pt      best-epoch weights (torch models)
    <model_key>/repeat_<k>/history.json per-epoch loss and accuracy
    <model_key>/repeat_<k>/eval.json    test accuracy, over time, confusion
    results.json, results.md, *.png
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

SNN_KEYS = ("hybrid", "cuba")
TORCH_KEYS = ("hybrid", "cuba", "lstm")
# LSTM defaults (docs/training.md): 64-64 runs 2100 samples x 160 trials an
# epoch in ~3 s on 2 cores and learns at lr 0.01 (with gradient clipping);
# the paper's 400-400 at the SNN's lr took ~50 s for 24 trials and stayed at chance.
LSTM_HIDDEN = (64, 64)
LSTM_LR = 0.01
SPIKE_KEYS = ("hybrid", "cuba", "knn-spike")


def write_json(path, obj) -> None:
    """JSON through a temp file in the same directory, then ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(obj, fh, indent=1)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def read_json(path):
    with open(path) as fh:
        return json.load(fh)


def resolve_models(models) -> list[str]:
    """Model keys from a key, a comma list, ``all``, or a sequence of those."""
    from lava_proprio.models import MODEL_KEYS

    if isinstance(models, str):
        models = [models]
    keys: list[str] = []
    for item in models:
        for key in str(item).split(","):
            key = key.strip()
            if not key:
                continue
            if key == "all":
                keys.extend(MODEL_KEYS)
            elif key in MODEL_KEYS:
                keys.append(key)
            else:
                raise ValueError(f"unknown model {key!r}; choose from {', '.join(MODEL_KEYS)} or all")
    if not keys:
        raise ValueError("no model given")
    return list(dict.fromkeys(keys))


def limit_indices(labels: np.ndarray, limit_per_class: int | None) -> np.ndarray:
    """The first ``limit_per_class`` trials of every class (all when None)."""
    if limit_per_class is None:
        return np.arange(len(labels))
    if int(limit_per_class) < 2:
        raise ValueError(f"--limit-per-class must be at least 2 (one train, one test), got {limit_per_class}")
    keep = [np.flatnonzero(labels == c)[: int(limit_per_class)] for c in np.unique(labels)]
    return np.sort(np.concatenate(keep))


def model_kwargs(key: str, data, hidden, lstm_hidden, window_ms, stride_ms, seed, weight_norm=False,
                 hold_balance="default", input_gain="default") -> dict:
    n_classes = data.n_classes
    if key in SNN_KEYS:
        return {"n_inputs": int(data.spikes.shape[1]), "n_classes": n_classes, "hidden": list(hidden),
                "weight_norm": bool(weight_norm), "hold_balance": hold_balance, "input_gain": input_gain}
    if key == "lstm":
        return {"n_inputs": data.n_channels, "n_classes": n_classes,
                "hidden": list(lstm_hidden or LSTM_HIDDEN), "sample_rate_hz": float(data.sample_rate_hz)}
    if key == "knn-raw":
        return {"n_inputs": data.n_channels, "n_classes": n_classes,
                "sample_rate_hz": float(data.sample_rate_hz), "seed": int(seed)}
    if key == "knn-spike":
        return {"n_inputs": int(data.spikes.shape[1]), "n_classes": n_classes,
                "window_ms": int(window_ms), "stride_ms": int(stride_ms or window_ms), "seed": int(seed)}
    raise ValueError(f"unknown model {key!r}")


def _prepare_split(out: Path, data_path: str, labels, subset, seed, train_fraction, resume) -> dict:
    from lava_proprio.data import stratified_split

    tr, te = stratified_split(labels[subset], train_fraction=train_fraction, seed=seed)
    split = {
        "seed": int(seed),
        "train": [int(i) for i in subset[tr]],
        "test": [int(i) for i in subset[te]],
        "train_fraction": float(train_fraction),
        "dataset": str(data_path),
    }
    path = out / "split.json"
    if path.is_file():
        old = read_json(path)
        if old.get("train") != split["train"] or old.get("test") != split["test"]:
            if not resume:
                raise ValueError(f"{path} exists with a different split; pass a new --out")
            raise ValueError(
                f"{path} holds a different split (seed {old.get('seed')}, {len(old.get('train', []))} train "
                f"trials) than this run asks for; resume with the same data/--seed/--limit-per-class or "
                f"use a new --out"
            )
    write_json(path, split)
    return split


def run_protocol(
    data_path,
    out,
    models: str | Sequence[str] = "all",
    epochs: int = 1000,
    repeats: int = 5,
    seed: int = 0,
    limit_per_class: int | None = None,
    batch_size: int = 32,
    lr: float = 1e-3,
    hidden: Sequence[int] = (400, 400),
    lstm_hidden: Sequence[int] | None = None,
    lstm_lr: float | None = None,
    window_ms: int = 100,
    stride_ms: int | None = None,
    step_ms: int = 100,
    train_fraction: float = 0.8,
    device=None,
    resume: bool = True,
    progress: bool = True,
    accel: bool = True,
    report: bool = True,
    eval_every: int = 1,
    weight_norm: bool = False,
    lr_schedule: str = "constant",
    hold_balance: bool | str = "default",
    input_gain: float | str = "default",
    executor: str = "local",
    ray_address: str | None = None,
    cpus_per_task: float = 1,
    gpus_per_task: float = 0,
    ray_cpus: int | None = None,
    log=print,
) -> dict:
    """Run the protocol on a dataset file and write RUN_DIR; returns results.json's dict.

    Parameters
    ----------
    data_path : dataset file (``lava_proprio.data`` format); the SNNs and
        ``knn-spike`` need its encoded spikes.
    out : RUN_DIR (created; an interrupted run resumes from it)
    models : ``"all"``, a key, a comma list or a sequence of keys
        (``hybrid``, ``cuba``, ``lstm``, ``knn-raw``, ``knn-spike``)
    epochs, repeats : the paper's 1000 and 5
    seed : seed of the split; repeat k trains with seed + k
    limit_per_class : use only the first K trials of every class
    batch_size, lr : Adam's batches and learning rate (``lstm_lr`` for the LSTM)
    hidden : SNN hidden sizes (the paper's 400, 400); ``lstm_hidden`` for the LSTM
    window_ms, stride_ms : knn-spike's count windows
    step_ms : spacing of accuracy over time
    weight_norm : lava-dl weight normalisation in the SNN blocks (default off)
    eval_every : evaluate the test split during training every this many epochs
        (for the curves and best.pt; the final evaluation always runs)
    lr_schedule : ``"constant"`` or ``"cosine"`` (see
        :func:`lava_proprio.training.train_torch`), for every torch model
    hold_balance, input_gain : the SNNs' options of the same names
        (:class:`lava_proprio.models.HybridSNN`); ``"default"`` keeps each
        model's own default (held and x3 for the hybrid, neither for CUBA)
    executor : ``"local"`` (one repeat after another in this process) or
        ``"ray"`` (every (model, repeat) a Ray task; see
        :mod:`lava_proprio.training.executor`): same results either way
    ray_address : Ray cluster to join (default ``RAY_ADDRESS``, else an
        embedded Ray on this machine with ``ray_cpus`` CPUs, default all)
    cpus_per_task, gpus_per_task : a Ray task's resources; its torch threads
        follow ``cpus_per_task``
    """
    from lava_proprio.data import read_dataset
    from lava_proprio.training.executor import check_executor
    from lava_proprio.training.loop import check_lr_schedule, enable_accel, pick_device

    keys = resolve_models(models)
    epochs, repeats, batch_size = int(epochs), int(repeats), int(batch_size)
    if epochs < 1:
        raise ValueError(f"epochs must be at least 1, got {epochs}")
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    if batch_size < 1:
        raise ValueError(f"batch size must be at least 1, got {batch_size}")
    if not lr > 0:
        raise ValueError(f"learning rate must be positive, got {lr}")
    check_lr_schedule(lr_schedule)
    check_executor(executor, cpus_per_task, gpus_per_task)
    hidden = [int(h) for h in hidden]
    data_path = str(data_path)
    data = read_dataset(data_path, spikes=any(k in SPIKE_KEYS for k in keys))
    needs_spikes = [k for k in keys if k in SPIKE_KEYS]
    if needs_spikes and data.spikes is None:
        raise ValueError(
            f"{data_path} has no encoded spikes, which {', '.join(needs_spikes)} need; "
            f"encode it first (lava_proprio.data.encode_dataset) or train only lstm/knn-raw"
        )
    if data.n_classes < 2:
        raise ValueError(f"{data_path} has {data.n_classes} class(es); classification needs at least 2")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    subset = limit_indices(data.labels, limit_per_class)
    split = _prepare_split(out, data_path, data.labels, subset, seed, train_fraction, resume)
    train, test = np.asarray(split["train"]), np.asarray(split["test"])
    if len(test) == 0:
        raise ValueError(f"{data_path}: too few trials per class for a test split")
    dev = pick_device(device)
    accel_on = enable_accel() if accel else False
    settings = {
        "models": keys, "epochs": epochs, "repeats": repeats, "seed": int(seed),
        "limit_per_class": limit_per_class, "batch_size": batch_size, "lr": float(lr),
        "lstm_lr": float(lstm_lr or LSTM_LR), "hidden": hidden,
        "lstm_hidden": [int(h) for h in (lstm_hidden or LSTM_HIDDEN)], "window_ms": int(window_ms),
        "stride_ms": int(stride_ms or window_ms), "step_ms": int(step_ms),
        "train_fraction": float(train_fraction), "device": str(dev), "accel": bool(accel_on),
        "eval_every": int(eval_every), "weight_norm": bool(weight_norm), "lr_schedule": lr_schedule,
        "hold_balance": hold_balance, "input_gain": input_gain,
        "loss": {"snn": "slayer.loss.SpikeRate(true_rate=0.5, false_rate=0.1, reduction='sum')",
                 "lstm": "cross-entropy at every time step"},
    }
    results = {
        "dataset": data_path, "split_seed": int(seed), "settings": settings,
        "n_train": int(len(train)), "n_test": int(len(test)),
        "label_names": list(data.label_names), "channel_names": list(data.channel_names),
        "model_keys": [],
    }
    if (out / "results.json").is_file():
        old = read_json(out / "results.json")
        results["model_keys"] = [k for k in old.get("model_keys", []) if k not in keys]
        for k in results["model_keys"]:
            results[k] = old[k]

    from lava_proprio.training.executor import Task, run_tasks
    from lava_proprio.training.repeat import RepeatSpec, finished_eval, train_repeat

    # what a task needs: the requested device and accel (a worker picks its own GPU)
    task_settings = {**settings, "device": device, "accel": bool(accel)}
    evals, pending = {}, []
    for key in keys:
        for k in range(repeats):
            spec = RepeatSpec(key=key, repeat=k, seed=int(seed) + k, train=tuple(int(i) for i in train),
                              test=tuple(int(i) for i in test), rdir=str(out / key / f"repeat_{k}"),
                              dataset=data_path, settings=task_settings, resume=resume,
                              progress=progress and executor == "local")
            kept = finished_eval(spec)
            if kept is None:
                pending.append(spec)
            else:
                log(f"{key} repeat {k}: already done, kept")
                evals[key, k] = kept
    kept_keys = list(results["model_keys"])

    def summarize_finished():
        # every model whose repeats are all in, in the order asked for
        done = [key for key in keys if all((key, k) in evals for k in range(repeats))]
        for key in done:
            results[key] = summarize([evals[key, k] for k in range(repeats)])
        results["model_keys"] = kept_keys + done
        write_json(out / "results.json", results)

    def landed(task, ev):
        spec = task.args[0]
        evals[spec.key, spec.repeat] = ev
        if all((spec.key, k) in evals for k in range(repeats)):
            summarize_finished()
        return f"{spec.label}: test accuracy {ev['accuracy']:.3f} ({ev['fit_seconds']:.1f} s)"

    summarize_finished()
    run_tasks(train_repeat, [Task(spec.label, (spec,)) for spec in pending], shared=data, executor=executor,
              address=ray_address, cpus_per_task=cpus_per_task, gpus_per_task=gpus_per_task, num_cpus=ray_cpus,
              progress=progress, desc="repeats", on_result=landed, log=log)
    summarize_finished()
    if report:
        from lava_proprio.training.report import write_report

        write_report(out)
    return results


def evaluate_model(model, x, y, step_ms=100, lengths=None, n_classes=None) -> dict:
    """Test accuracy, accuracy over time and confusion matrix of a fitted model."""
    from sklearn.metrics import confusion_matrix

    t_ms, preds = model.predictions_over_time(x, step_ms=step_ms, lengths=lengths)
    final = preds[-1]
    n_classes = n_classes or model.n_classes
    return {
        "accuracy": float((final == y).mean()),
        "t_ms": [int(t) for t in t_ms],
        "accuracy_over_time": [float(a) for a in (preds == y[None, :]).mean(axis=1)],
        "predictions": [int(p) for p in final],
        "labels": [int(v) for v in y],
        "confusion": confusion_matrix(y, final, labels=list(range(n_classes))).tolist(),
    }


def summarize(evals: list[dict]) -> dict:
    """Mean/std over repeats (population std, ddof=0)."""
    acc = np.array([e["accuracy"] for e in evals], dtype=float)
    aot = np.array([e["accuracy_over_time"] for e in evals], dtype=float)
    conf = np.sum([np.asarray(e["confusion"]) for e in evals], axis=0)
    return {
        "accuracy_mean": float(acc.mean()),
        "accuracy_std": float(acc.std()),
        "accuracies": [float(a) for a in acc],
        "accuracy_over_time": {
            "t_ms": list(evals[0]["t_ms"]),
            "mean": [float(v) for v in aot.mean(axis=0)],
            "std": [float(v) for v in aot.std(axis=0)],
        },
        "confusion": conf.tolist(),
        "repeats": len(evals),
    }
