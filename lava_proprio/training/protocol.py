"""The paper's experiment protocol (Table III and Fig. 7).

One stratified 80/20 split per run, shared by every model (``split.json``);
``repeats`` trainings of each model with different seeds (seed + repeat);
accuracy on the test split, its mean and standard deviation over repeats,
and accuracy over time every 100 ms.

The run directory's layout is :class:`~lava_proprio.training.run_dir.RunDir`'s.
"""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np

from lava_proprio.atomic import write_json
from lava_proprio.training.report import summarize, write_report
from lava_proprio.training.run_dir import RunDir, read_json

# LSTM defaults (docs/training.md): 64-64 runs 2100 samples x 160 trials an
# epoch in ~3 s on 2 cores and learns at lr 0.01 (with gradient clipping);
# the paper's 400-400 at the SNN's lr took ~50 s for 24 trials and stayed at chance.
LSTM_HIDDEN = (64, 64)
LSTM_LR = 0.01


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


def _prepare_split(run: RunDir, data_path: str, labels, subset, seed, train_fraction, resume) -> dict:
    from lava_proprio.data import stratified_split

    tr, te = stratified_split(labels[subset], train_fraction=train_fraction, seed=seed)
    split = {
        "seed": int(seed),
        "train": [int(i) for i in subset[tr]],
        "test": [int(i) for i in subset[te]],
        "train_fraction": float(train_fraction),
        "dataset": str(data_path),
    }
    path = run.split_path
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
    run.write_split(split)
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
    """
    import torch

    from lava_proprio.data import read_dataset
    from lava_proprio.models import MODEL_CLASSES
    from lava_proprio.models.fitting import check_lr_schedule, enable_accel, pick_device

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
    hidden = [int(h) for h in hidden]
    data_path = str(data_path)
    needs_spikes = [k for k in keys if MODEL_CLASSES[k].input_kind == "spikes"]
    data = read_dataset(data_path, spikes=bool(needs_spikes))
    if needs_spikes and data.spikes is None:
        raise ValueError(
            f"{data_path} has no encoded spikes, which {', '.join(needs_spikes)} need; "
            f"encode it first (lava_proprio.data.encode_dataset) or train only lstm/knn-raw"
        )
    if data.n_classes < 2:
        raise ValueError(f"{data_path} has {data.n_classes} class(es); classification needs at least 2")
    run = RunDir(out)
    run.path.mkdir(parents=True, exist_ok=True)
    subset = limit_indices(data.labels, limit_per_class)
    split = _prepare_split(run, data_path, data.labels, subset, seed, train_fraction, resume)
    train, test = np.asarray(split["train"]), np.asarray(split["test"])
    if len(test) == 0:
        raise ValueError(f"{data_path}: too few trials per class for a test split")
    y_train, y_test = data.labels[train], data.labels[test]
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
    if run.results_path.is_file():
        old = run.read_results()
        results["model_keys"] = [k for k in old.get("model_keys", []) if k not in keys]
        for k in results["model_keys"]:
            results[k] = old[k]

    # each model takes its own from these (from_data)
    model_settings = {"hidden": hidden, "lstm_hidden": settings["lstm_hidden"], "weight_norm": bool(weight_norm),
                      "hold_balance": hold_balance, "input_gain": input_gain, "window_ms": int(window_ms),
                      "stride_ms": int(stride_ms or window_ms)}
    learning_rates = {"lr": float(lr), "lstm_lr": settings["lstm_lr"]}
    for key in keys:
        cls = MODEL_CLASSES[key]
        x = data.spikes if cls.input_kind == "spikes" else data.raw
        lengths_test = None if cls.input_kind == "spikes" else data.lengths[test]
        repeat_evals = []
        for k in range(repeats):
            rdir = run.repeat_dir(key, k)
            rseed = int(seed) + k
            done = run.eval_path(key, k)
            # what eval.json records (None for the kNNs, which have no epochs or schedule)
            trained_epochs, schedule = (epochs, lr_schedule) if cls.trains_by_epochs else (None, None)
            # a finished repeat is kept only if it was trained the same way (files from
            # before lr_schedule was recorded were constant-rate runs)
            kept = read_json(done) if resume and done.is_file() else None
            other_schedule = kept is not None and kept.get("lr_schedule", "constant" if schedule else None) != schedule
            if kept is not None and not other_schedule and kept.get("epochs") == trained_epochs:
                log(f"{key} repeat {k}: already done, kept")
                repeat_evals.append(kept)
                continue
            torch.manual_seed(rseed)
            np.random.seed(rseed % (2**32))
            model = cls.from_data(data, seed=rseed, **model_settings)
            t0 = time.perf_counter()
            if cls.trains_by_epochs:
                model.fit(
                    x[train], y_train, epochs=epochs, lr=learning_rates[cls.lr_setting],
                    batch_size=batch_size, eval_data=(x[test], y_test), device=dev, seed=rseed,
                    checkpoint_dir=rdir, resume=resume and not other_schedule, progress=progress,
                    desc=f"{key} #{k}", accel=accel, eval_every=eval_every, lr_schedule=lr_schedule,
                )
                history = model.history
            else:
                model.fit(x[train], y_train)
                history = []
            fit_s = time.perf_counter() - t0
            config = {
                "model_key": key, "model_class": cls.__name__, "kwargs": model.config(),
                "input_kind": cls.input_kind, "channel_names": list(data.channel_names),
                "label_names": list(data.label_names), "dataset": data_path,
                "sample_rate_hz": float(data.sample_rate_hz), "repeat": k, "seed": rseed,
                "n_steps": int(x.shape[-1]),
            }
            model.save(run.model_path(key, k), metadata=config)
            write_json(run.config_path(key, k), config)
            write_json(run.history_path(key, k), history)
            ev = evaluate_model(model, x[test], y_test, step_ms=step_ms, lengths=lengths_test,
                                n_classes=data.n_classes)
            ev.update({"epochs": trained_epochs, "lr_schedule": schedule, "fit_seconds": fit_s,
                       "seed": rseed, "test_indices": [int(i) for i in test]})
            ev.update(model.fit_record())
            write_json(done, ev)
            log(f"{key} repeat {k}: test accuracy {ev['accuracy']:.3f} ({fit_s:.1f} s)")
            repeat_evals.append(ev)
        results[key] = summarize(repeat_evals)
        if key not in results["model_keys"]:
            results["model_keys"].append(key)
        run.write_results(results)
    if report:
        write_report(run.path)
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
