"""The paper's experiment protocol (Table III and Fig. 7).

One stratified 80/20 split per run, shared by every model (``split.json``);
``repeats`` trainings of each model with different seeds (seed + repeat);
accuracy on the test split, its mean and standard deviation over repeats,
and accuracy over time every 100 ms.

Each (model, repeat) is one :func:`train_repeat` call on a
:class:`RepeatSpec`: one after another in this process, or as Ray tasks
(``executor="ray"``, :mod:`lava_proprio.training.executor`), with the same
results. The sweep (:mod:`lava_proprio.training.sweep`) trains its points
with it too.

The run directory's layout is :class:`~lava_proprio.training.run_dir.RunDir`'s.
"""

from __future__ import annotations

import math
import os
import socket
import tempfile
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from lava_proprio.atomic import write_json
from lava_proprio.errors import did_you_mean
from lava_proprio.data.fingerprint import spikes_fingerprint
from lava_proprio.models.snn import CPU_NETWORK, PAPER_NETWORK, SNN_KEYS, network_parameters
from lava_proprio.models.utils import json_like
from lava_proprio.training.report import summarize, write_report
from lava_proprio.training.run_dir import RunDir, read_json

#: Epochs of the ``cpu`` preset (docs/training.md, "The default network").
CPU_EPOCHS = 40
#: Encoder draws the ``cpu`` preset's SNNs train on: epoch e on draw e % 10 (docs/training.md).
CPU_SPIKE_DRAWS = 10
#: The ``cpu`` preset evaluates the test split during training every 5 epochs (and after the last).
CPU_EVAL_EVERY = 5
#: Trials per optimiser step of the ``cpu`` preset: twice the steps of batch 8 at about the same
#: cost per epoch (docs/training.md, "The default network and why").
CPU_BATCH_SIZE = 4

# LSTM defaults (docs/training.md): 64-64 runs 2100 samples x 160 trials an
# epoch in ~3 s on 2 cores and learns at lr 0.01 (with gradient clipping);
# the paper's 400-400 at the SNN's lr took ~50 s for 24 trials and stayed at chance.
LSTM_HIDDEN = (64, 64)
LSTM_LR = 0.01
#: The ``cpu`` preset's LSTM batch: the batch its size and rate were chosen at (the SNNs' batch
#: 4 cost it 3 of 40 demo test trials; docs/benchmarks.md, "Accuracy").
LSTM_BATCH_SIZE = 8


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
                raise ValueError(f"unknown model {key!r}{did_you_mean(key, [*MODEL_KEYS, 'all'])}; "
                                 f"choose from {', '.join(MODEL_KEYS)} or all")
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


def _prepare_split(run: RunDir, data_path: str, data, subset, seed, train_fraction, resume) -> dict:
    from lava_proprio.data import stratified_split
    from lava_proprio.data.fingerprint import dataset_fingerprint

    tr, te = stratified_split(data.labels[subset], train_fraction=train_fraction, seed=seed)
    split = {
        "seed": int(seed),
        "train": [int(i) for i in subset[tr]],
        "test": [int(i) for i in subset[te]],
        "train_fraction": float(train_fraction),
        "dataset": str(data_path),
        # verify, run --source file:DATA.h5:test and a resumed run know the dataset again by it
        "dataset_fingerprint": dataset_fingerprint(data),
    }
    path = run.split_path
    if path.is_file():
        # the run's models and kept results were trained on the recorded dataset: never mix in another
        run.check_dataset(data, hint="; use a new --out for another dataset")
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


#: Named protocol configurations (``run_protocol(preset=...)``, ``lava-proprio train --preset``).
#: ``snn`` holds SNN constructor parameters; those not named are the models' defaults.
PRESETS = {
    # the seed paper: its network (Table II), loss and schedule, on lava-dl's plain init
    "paper": {"epochs": 1000, "repeats": 5, "batch_size": 32, "lstm_batch_size": 32, "lr": 1e-3,
              "lr_schedule": "constant",
              "spike_draws": 1, "eval_every": 1, "snn": dict(PAPER_NETWORK)},
    # the library's default network (time cells; docs/training.md), trained in minutes on a 2-core CPU
    # (the test split is evaluated every 5 epochs, for the curves only: the last epoch's model is
    # the result either way, and an evaluation draws no random numbers, so the model is the same)
    "cpu": {"epochs": CPU_EPOCHS, "repeats": 1, "batch_size": CPU_BATCH_SIZE, "lstm_batch_size": LSTM_BATCH_SIZE,
            "lr": 0.01, "lr_schedule": "cosine",
            "spike_draws": CPU_SPIKE_DRAWS, "eval_every": CPU_EVAL_EVERY, "snn": dict(CPU_NETWORK)},
}


#: The protocol settings that a preset and :func:`_model_settings` fold into the SNNs' constructor parameters.
SNN_SETTINGS = ("hidden", "weight_norm", "hold_balance", "input_gain")


def snn_parameter_names() -> frozenset:
    """The SNN constructor parameters a run may set: all but the input and output sizes."""
    from lava_proprio.models import HybridSNN

    return frozenset(HybridSNN._param_names()) - {"n_inputs", "n_classes"}


def unknown_snn_names(names) -> list[str]:
    """The names among ``names`` that are neither an SNN parameter (:func:`snn_parameter_names`)
    nor one prefixed with a network's key (``cuba.balance``, :data:`~lava_proprio.models.snn.SNN_KEYS`)."""
    from lava_proprio.models.snn import SNN_KEYS, split_network_name

    allowed = snn_parameter_names()
    bad = []
    for name in map(str, names):
        net, base = split_network_name(name)
        if base not in allowed or (net is not None and net not in SNN_KEYS):
            bad.append(name)
    return sorted(bad)


def snn_names_hint() -> str:
    """What an error about an SNN parameter's name lists: the names the SNNs take."""
    from lava_proprio.models.snn import SNN_KEYS

    return (f"the SNNs take {', '.join(sorted(snn_parameter_names()))}, each also as "
            f"{' or '.join(k + '.NAME' for k in SNN_KEYS)} for one network alone")


def closest_snn_name(name) -> str:
    """:func:`~lava_proprio.errors.did_you_mean`'s tail for an unknown SNN parameter (its
    ``cuba.`` / ``hybrid.`` prefix set aside), or ``""``."""
    from lava_proprio.models.snn import split_network_name

    return did_you_mean(split_network_name(name)[1], snn_parameter_names())


def check_snn_names(names) -> None:
    """A ValueError naming every unknown SNN parameter among ``names`` (see :func:`unknown_snn_names`)."""
    bad = unknown_snn_names(names)
    if bad:
        named = [f"{b}{closest_snn_name(b)}" for b in bad]
        raise ValueError(f"unknown SNN parameter(s): {', '.join(named)}; {snn_names_hint()}")


def snn_parameters(snn: dict | None = None) -> dict:
    """Every SNN constructor parameter (but the sizes of input and output): the
    models' defaults updated with ``snn``; JSON-like."""
    import inspect

    from lava_proprio.models import HybridSNN

    params = {n: p.default for n, p in inspect.signature(HybridSNN.__init__).parameters.items()
              if p.default is not inspect.Parameter.empty}
    params.update(snn or {})
    return json_like(params)


def snn_loss_line(params: dict) -> str:
    """The SNN loss that the parameters ``params`` build, in words (``results.json``)."""
    from lava_proprio.models.loss import check_onset

    onset = check_onset(params.get("rate_onset", 0))  # as the loss reads it (2000.0 is step 2000)
    onset = ("" if not onset else f", the class named from {onset:.4g} of each trial on"
             if isinstance(onset, float) else f", the class named from step {onset} on")
    return (f"slayer.loss.SpikeRate(true_rate={params['true_rate']}, false_rate={params['false_rate']}, "
            f"moving_window={params['rate_window']}, reduction='sum') on each trial's valid steps{onset}")


def resolve_preset(preset: str = "cpu", **overrides) -> dict:
    """The protocol settings of ``preset`` with the given (non-None) ``overrides``.

    ``overrides`` are :func:`run_protocol`'s settings (``epochs``, ``lr``, ...);
    ``hidden``, ``weight_norm``, ``hold_balance`` and ``input_gain`` go into the
    SNN parameters, and ``snn`` (a dict) updates them. Returns the settings with
    ``"snn"``: the SNNs' constructor parameters this run passes (the others are
    the models' defaults).
    """
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}{did_you_mean(preset, PRESETS)}; choose from {', '.join(PRESETS)}")
    settings = {k: (dict(v) if isinstance(v, dict) else v) for k, v in PRESETS[preset].items()}
    snn = settings.pop("snn")
    for name in SNN_SETTINGS:
        value = overrides.pop(name, None)
        if value is not None:
            snn[name] = [int(h) for h in value] if name == "hidden" else value
    snn.update(overrides.pop("snn", None) or {})
    unknown = set(overrides) - set(settings)
    if unknown:
        raise ValueError(f"unknown protocol setting(s): {', '.join(sorted(unknown))}")
    settings.update({k: v for k, v in overrides.items() if v is not None})
    check_snn_names(snn)
    settings["snn"] = snn
    return {"preset": preset, **settings}


def check_settings(epochs=1, repeats=1, batch_size=1, lr=1.0, lr_schedule="constant", eval_every=1,
                   spike_draws=1, lstm_batch_size=None, **_) -> None:
    """A ValueError for a training setting out of range (before any work starts)."""
    from lava_proprio.models.fitting import check_training_settings, whole_number

    check_training_settings(epochs, batch_size, lr, lr_schedule, eval_every)  # the fit's own checks
    if lstm_batch_size is not None:
        whole_number(lstm_batch_size, "lstm_batch_size")
    whole_number(repeats, "repeats")
    whole_number(spike_draws, "spike_draws")


def format_duration(seconds: float) -> str:
    """``45 s``, ``12 min``, ``3.4 h``, ``2.1 days``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    if seconds < 48 * 3600:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


#: A last epoch's training accuracy below this is reported as a low fit (the ``cpu`` preset's SNNs
#: reach 0.95 on the simulator's default trials; docs/training.md, "Budget").
LOW_FIT = 0.9


def low_fit_note(ev: dict, key: str) -> str:
    """``"; ..."`` naming a low fit of model ``key``'s training trials (eval.json's
    ``last_epoch_train_accuracy`` below :data:`LOW_FIT`), else ``""``: a model that has not fitted
    its training trials may gain from more optimiser steps before any other change. The note names
    the model's own batch option (the LSTM's ``--lstm-batch-size``)."""
    fit = ev.get("last_epoch_train_accuracy")
    if fit is None or fit >= LOW_FIT:
        return ""  # a model without epochs records None
    from lava_proprio.models import MODEL_CLASSES

    batch_flag = "--" + MODEL_CLASSES[key].batch_setting.replace("_", "-")
    return (f"; it fitted only {fit:.3f} of its training trials in its last epoch: more --epochs or a "
            f"smaller {batch_flag} may lift it (docs/training.md, \"Budget\")")


def estimate_fit_seconds(batch_seconds: float, n_train: int, n_test: int, batch_size: int, epochs: int,
                         eval_every: int = 1) -> float:
    """One training's seconds from one timed batch: the epochs' batches plus the evaluations.

    An evaluation batch runs the forward pass only, about a third of a
    training step (the backward pass costs about twice the forward).
    """
    train_batches = math.ceil(n_train / batch_size)
    eval_batches = math.ceil(n_test / batch_size)
    evaluations = math.ceil(epochs / eval_every) + 1  # the periodic ones and the final one
    return batch_seconds * (epochs * train_batches + evaluations * eval_batches / 3.0)


def run_protocol(
    data_path,
    out,
    models: str | Sequence[str] = "all",
    preset: str = "cpu",
    epochs: int | None = None,
    repeats: int | None = None,
    seed: int = 0,
    limit_per_class: int | None = None,
    batch_size: int | None = None,
    lr: float | None = None,
    hidden: Sequence[int] | None = None,
    lstm_hidden: Sequence[int] | None = None,
    lstm_lr: float | None = None,
    lstm_batch_size: int | None = None,
    window_ms: int = 100,
    stride_ms: int | None = None,
    step_ms: int = 100,
    train_fraction: float = 0.8,
    device=None,
    resume: bool = True,
    progress: bool = True,
    accel: bool = True,
    report: bool = True,
    eval_every: int | None = None,
    weight_norm: bool | None = None,
    lr_schedule: str | None = None,
    hold_balance: bool | str | None = None,
    input_gain: float | str | None = None,
    snn: dict | None = None,
    spike_draws: int | None = None,
    executor: str = "local",
    ray_address: str | None = None,
    cpus_per_task: float | None = None,
    gpus_per_task: float = 0,
    ray_cpus: int | None = None,
    estimate: bool = True,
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
    preset : ``"cpu"`` (the library's default network, trained in minutes on
        a 2-core CPU; what ``make demo`` runs) or ``"paper"`` (the seed
        paper's network, loss and schedule: 400-400, 1000 epochs x 5
        repeats); see :data:`PRESETS`. Every setting below that is not None
        overrides the preset's.
    epochs, repeats : training epochs of the torch models and trainings per model
    seed : seed of the split; repeat k trains with seed + k
    limit_per_class : use only the first K trials of every class
    batch_size, lr, lr_schedule : Adam's batches, learning rate and its schedule
        (``"constant"`` or ``"cosine"``, see :func:`lava_proprio.training.train_torch`);
        ``lstm_lr`` and ``lstm_batch_size`` for the LSTM (the ``cpu`` preset's LSTM
        trains at batch 8, its SNNs at 4)
    hidden, weight_norm, hold_balance, input_gain : the SNNs' parameters of
        those names; ``snn`` : any other SNN constructor parameters
        (:class:`lava_proprio.models.HybridSNN`), e.g. ``{"rf_period": 50}``
    spike_draws : the SNNs train on this many draws of the training trials'
        spikes, epoch e on draw e % spike_draws: the stored ones and the file's
        readings encoded again with its encoder's seed + 1, + 2, ...
        (:func:`lava_proprio.data.encoder_draws`); 1: the stored spikes only.
        Spikes the encoder did not make (a board's, a synthetic file's) cannot
        be drawn again: asking for draws then is an error, the preset's draws
        fall back to 1 with a logged line
    lstm_hidden : the LSTM's sizes
    window_ms, stride_ms : knn-spike's count windows
    step_ms : spacing of accuracy over time
    eval_every : evaluate the test split during training every this many epochs
        (for the curves and best.pt; the final evaluation always runs; the
        preset's: 5 for ``cpu``, 1 for ``paper``). It does not change the
        trained model: the result is the last epoch's either way
    executor : ``"local"`` (one repeat after another in this process) or
        ``"ray"`` (every (model, repeat) a Ray task; see
        :mod:`lava_proprio.training.executor`): the same results either way
    ray_address : Ray cluster to join (default ``RAY_ADDRESS``, else an
        embedded Ray on this machine with ``ray_cpus`` CPUs, default all)
    cpus_per_task : CPUs and torch threads of each training (Ray's default 1;
        locally torch's own count unless given). Torch's CPU sums depend on
        the thread count, so two runs give the same results bit for bit when
        their trainings use the same count (eval.json records it)
    gpus_per_task : GPUs of each Ray task
    estimate : before training, time one batch of each torch model still to
        train and log the estimated duration (:func:`estimate_training`)
    log : where the protocol's lines go (``print``)

    ``results.json`` records the preset and every resolved setting; each
    model's ``config.json`` all of its constructor parameters.
    """
    from lava_proprio.data import read_dataset
    from lava_proprio.models import MODEL_CLASSES
    from lava_proprio.models.fitting import enable_accel, pick_device
    from lava_proprio.training.executor import Task, check_executor, run_tasks

    keys = resolve_models(models)
    asked_draws = spike_draws
    resolved = resolve_preset(preset, epochs=epochs, repeats=repeats, batch_size=batch_size, lr=lr,
                              lr_schedule=lr_schedule, hidden=hidden, weight_norm=weight_norm,
                              hold_balance=hold_balance, input_gain=input_gain, snn=snn,
                              spike_draws=spike_draws, eval_every=eval_every, lstm_batch_size=lstm_batch_size)
    check_settings(**resolved)  # as given: int() below would truncate 2.5 or take True for 1
    eval_every = int(resolved["eval_every"])
    epochs, repeats, batch_size = int(resolved["epochs"]), int(resolved["repeats"]), int(resolved["batch_size"])
    lr, lr_schedule, snn = float(resolved["lr"]), resolved["lr_schedule"], resolved["snn"]
    spike_draws = int(resolved["spike_draws"])
    lstm_batch_size = int(resolved["lstm_batch_size"])
    check_executor(executor, cpus_per_task, gpus_per_task)
    data_path = str(data_path)
    needs_spikes = [k for k in keys if MODEL_CLASSES[k].input_kind == "spikes"]
    data = read_dataset(data_path, spikes=bool(needs_spikes))
    if needs_spikes and data.spikes is None:
        raise ValueError(
            f"{data_path} has no encoded spikes, which {' and '.join(needs_spikes)} "
            f"{'needs' if len(needs_spikes) == 1 else 'need'}; encode it first (`lava-proprio encode {data_path}`, "
            f"or lava_proprio.data.encode_dataset in Python) or train only lstm/knn-raw"
        )
    if data.n_classes < 2:
        raise ValueError(f"{data_path} has {data.n_classes} class(es); classification needs at least 2")
    spike_draws = usable_spike_draws(data, data_path, keys, spike_draws, asked=asked_draws is not None, log=log)
    run = RunDir(out)
    run.path.mkdir(parents=True, exist_ok=True)
    subset = limit_indices(data.labels, limit_per_class)
    split = _prepare_split(run, data_path, data, subset, seed, train_fraction, resume)
    train, test = np.asarray(split["train"]), np.asarray(split["test"])
    if len(test) == 0:
        raise ValueError(f"{data_path}: too few trials per class for a test split")
    dev = pick_device(device)
    accel_on = enable_accel() if accel else False
    snn_params = snn_parameters(snn)
    settings = {
        "preset": resolved["preset"], "models": keys, "epochs": epochs, "repeats": repeats, "seed": int(seed),
        "limit_per_class": limit_per_class, "batch_size": batch_size, "lstm_batch_size": lstm_batch_size,
        "lr": float(lr),
        "lstm_lr": float(lstm_lr or LSTM_LR), "lr_schedule": lr_schedule,
        "lstm_hidden": [int(h) for h in (lstm_hidden or LSTM_HIDDEN)], "window_ms": int(window_ms),
        "stride_ms": int(stride_ms or window_ms), "step_ms": int(step_ms),
        "train_fraction": float(train_fraction), "device": str(dev), "accel": bool(accel_on),
        "eval_every": int(eval_every), "spike_draws": spike_draws,
        # what the spike-reading models trained on (lava_proprio.data.fingerprint.spikes_fingerprint)
        "spikes_fingerprint": spikes_fingerprint(data),
        # every SNN parameter this run's SNNs were built with (the given ones and the defaults)
        "snn": snn_params,
        # each SNN's loss from its own parameters (a "cuba.true_rate" reaches CUBA's alone)
        "loss": {**{key: snn_loss_line(network_parameters(snn_params, key)) for key in SNN_KEYS},
                 "lstm": "cross-entropy at every valid time step"},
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
            # a model kept from an earlier call: say when this call's settings would train it otherwise
            recorded = old[k].get("recipe")
            if recorded is not None:
                probe = RepeatSpec(run_dir=str(run.path), key=k, repeat=0, seed=int(seed), train=(), test=(),
                                   dataset=data_path, settings=settings)
                changed = recipe_changes(recorded, {n: v for n, v in training_recipe(probe).items() if n != "seed"})
                if changed:
                    results.setdefault("other_settings", {})[k] = changed  # results.md names them
                    log(f"{k}: kept from an earlier run in {run.path}, trained with other settings than this "
                        f"run's ({'; '.join(changed)}); results.json keeps its own recipe, and --model {k} "
                        f"trains it with these")

    # what a task needs: the requested device (a worker picks its own GPU) and accel
    task_settings = {**settings, "device": device, "accel": bool(accel)}
    evals, pending = {}, []
    for key in keys:
        for k in range(repeats):
            spec = RepeatSpec(run_dir=str(run.path), key=key, repeat=k, seed=int(seed) + k,
                              train=tuple(int(i) for i in train), test=tuple(int(i) for i in test),
                              dataset=data_path, settings=task_settings, resume=resume,
                              progress=progress and executor == "local")
            on_disk = repeat_on_disk(spec)
            if on_disk.kept is None:
                if on_disk.changes:
                    log(f"{spec.label}: trained with other settings ({'; '.join(on_disk.changes)}), "
                        + ("goes on from its checkpoint" if on_disk.goes_on else "trained again from scratch"))
                pending.append(spec)
            else:
                log(f"{key} repeat {k}: already done, kept")
                evals[key, k] = on_disk.kept
    kept_keys = list(results["model_keys"])

    def write_finished():
        # every model whose repeats are all in, in the order asked for
        done = [key for key in keys if all((key, k) in evals for k in range(repeats))]
        for key in done:
            results[key] = summarize([evals[key, k] for k in range(repeats)])
        results["model_keys"] = kept_keys + done
        run.write_results(results)

    def landed(task, ev):
        spec = task.args[0]
        evals[spec.key, spec.repeat] = ev
        if all((spec.key, k) in evals for k in range(repeats)):
            write_finished()
        return (f"{spec.label}: test accuracy {ev['accuracy']:.3f} ({ev['fit_seconds']:.1f} s)"
                + low_fit_note(ev, spec.key))

    if estimate:
        estimate_training(data, pending, log=log, executor=executor)
    write_finished()
    try:
        run_tasks(train_repeat, [Task(spec.label, (spec,)) for spec in pending], shared=data, executor=executor,
                  address=ray_address, cpus_per_task=cpus_per_task, gpus_per_task=gpus_per_task,
                  num_cpus=ray_cpus, progress=progress, desc="repeats", on_result=landed, log=log)
    finally:
        release_training_draws()
    write_finished()
    if report:
        write_report(run.path)
    return results


@dataclass(frozen=True)
class RepeatSpec:
    """One (model, repeat) training, all but the data.

    ``train``/``test`` are trial indices into the dataset (the protocol's test
    split, or a sweep's validation trials); the repeat's files go to
    ``RunDir(run_dir).repeat_dir(key, repeat)``. ``settings`` holds
    run_protocol's settings (``epochs``, ``lr``, ``lstm_lr``, ``batch_size``, ``lstm_batch_size``,
    ``snn`` (the SNNs' constructor parameters), ``lstm_hidden``, ``window_ms``,
    ``stride_ms``, ``step_ms``, ``eval_every``, ``lr_schedule``; ``device`` as
    requested, None for the worker's choice; ``accel``).
    """

    run_dir: str
    key: str
    repeat: int
    seed: int
    train: tuple
    test: tuple
    dataset: str
    settings: dict = field(hash=False)
    resume: bool = True
    progress: bool = False

    @property
    def label(self) -> str:
        return f"{self.key} repeat {self.repeat}"

    def recorded(self) -> tuple:
        """The (epochs, lr_schedule) eval.json records: None, None for models that don't train by epochs."""
        from lava_proprio.models import MODEL_CLASSES

        if MODEL_CLASSES[self.key].trains_by_epochs:
            return int(self.settings["epochs"]), self.settings["lr_schedule"]
        return None, None

    def batch_size(self) -> int | None:
        """The batch this repeat trains at (eval.json records it): None for models that don't train by epochs.

        That is the setting the model class names (``batch_setting``: ``batch_size`` or
        ``lstm_batch_size``); settings without an LSTM batch (a run directory written
        before the setting existed) train every model at ``batch_size``.
        """
        from lava_proprio.models import MODEL_CLASSES

        cls = MODEL_CLASSES[self.key]
        if not cls.trains_by_epochs:
            return None
        return int(self.settings.get(cls.batch_setting) or self.settings["batch_size"])


def _other_batch(ev: dict, spec: "RepeatSpec") -> bool:
    # files from before the batch was recorded are kept (their batch is unknown)
    return ev.get("batch_size") is not None and ev["batch_size"] != spec.batch_size()


def _recorded_schedule(ev: dict, schedule):
    # files from before lr_schedule was recorded were constant-rate runs
    return ev.get("lr_schedule", "constant" if schedule else None)


#: The repeat's file that names the recipe its checkpoints were trained from (:func:`training_recipe`).
RECIPE_FILE = "recipe.json"
#: The settings whose change alone continues an interrupted or finished repeat from its checkpoint
#: (``train_torch`` resumes it: more epochs of the same run); any other change trains it from scratch.
RESUMABLE_SETTINGS = ("epochs",)


def training_recipe(spec: RepeatSpec) -> dict:
    """Every setting that makes the repeat's model what it is, JSON-like.

    What reaches its class (:func:`settings_read`: for an SNN its own network
    parameters, :func:`~lava_proprio.models.snn.network_parameters`, so a
    ``cuba.NAME`` setting is CUBA's alone, less those it is built without,
    ``unused_params``; its learning rate and batch; the
    epochs, schedule and encoder draws), its weight seed and, for a model
    that reads spikes, the spikes' fingerprint (``encode`` run again with
    other settings leaves the dataset's fingerprint as it is). Not in it: what
    leaves the trained weights as they are (the device, ``accel``, how often
    the test split is evaluated). A finished or interrupted repeat whose
    recorded recipe differs is trained again from scratch (a change of the
    :data:`RESUMABLE_SETTINGS` alone continues it from its checkpoint).
    """
    from lava_proprio.models import MODEL_CLASSES

    cls = MODEL_CLASSES[spec.key]
    model_settings, learning_rates = _model_settings(spec.settings)
    recipe = {"seed": int(spec.seed)}
    for name in sorted(settings_read(cls)):
        if name == "snn":
            unused = getattr(cls, "unused_params", ())
            recipe["snn"] = {name: value for name, value in network_parameters(model_settings["snn"], spec.key).items()
                             if name not in unused}
        elif name in SNN_SETTINGS:
            continue  # folded into snn by _model_settings
        elif name in learning_rates:
            recipe[name] = learning_rates[name]
        elif name == getattr(cls, "batch_setting", None):
            recipe[name] = spec.batch_size()
        elif name in model_settings:
            recipe[name] = model_settings[name]
        else:
            recipe[name] = spec.settings.get(name)
    if cls.input_kind == "spikes":
        recipe["spikes_fingerprint"] = spec.settings.get("spikes_fingerprint")
    return json_like(recipe)


def recipe_changes(old: dict, new: dict, ignore=()) -> list[str]:
    """``"NAME: OLD -> NEW"`` for every setting in which two recipes differ (SNN parameters as
    ``snn.NAME``), leaving out the names in ``ignore``.

    An SNN parameter that ``old`` lacks and ``new`` holds at the constructor's default is no
    change: ``old`` was recorded before the parameter existed, and the default is what the
    network was built with then (so a library upgrade does not retrain finished repeats)."""
    def flat(recipe):
        out = {}
        for name, value in recipe.items():
            if name == "snn" and isinstance(value, dict):
                out.update({f"snn.{k}": v for k, v in value.items()})
            else:
                out[name] = value
        return out

    a, b = flat(old), flat(new)
    if "snn" in old:
        defaults = snn_parameters()
        a.update({name: b[name] for name in b if name.startswith("snn.") and name not in a
                  and defaults.get(name[4:], object()) == b[name]})
    missing = object()
    return [f"{name}: {a.get(name, 'unset')} -> {b.get(name, 'unset')}" for name in sorted(set(a) | set(b))
            if name not in ignore and a.get(name, missing) != b.get(name, missing)]


def _checkpoint_recipe(spec: RepeatSpec) -> dict | None:
    """The recipe the repeat's checkpoints were trained from (its ``recipe.json``); None for a
    repeat not started or written before recipes were recorded."""
    path = RunDir(spec.run_dir).repeat_dir(spec.key, spec.repeat) / RECIPE_FILE
    return read_json(path) if path.is_file() else None


@dataclass(frozen=True)
class RepeatOnDisk:
    """What a repeat's files hold against the recipe a :class:`RepeatSpec` asks for.

    ``kept``: the finished repeat's eval.json when it was trained as asked, else None.
    ``changes``: the settings in which the files a training would go on from differ
    (``recipe_changes``: the checkpoints' recipe, else a finished repeat's eval.json).
    ``goes_on``: the changes are :data:`RESUMABLE_SETTINGS` alone and a checkpoint is there,
    so the repeat continues from it (``train_torch``). ``fresh``: its checkpoints are of
    another recipe, so it is trained from scratch.
    """

    kept: dict | None = None
    changes: tuple = ()
    goes_on: bool = False
    fresh: bool = False


def repeat_on_disk(spec: RepeatSpec) -> RepeatOnDisk:
    """The repeat's files against ``spec`` (:class:`RepeatOnDisk`); nothing without ``spec.resume``.

    A finished repeat is kept by its eval.json's recipe. Whether a training goes on is decided
    by the recipe of the checkpoints it would go on from (``recipe.json``): after an
    interruption that is not always the finished repeat's. Files written before recipes were
    recorded are compared by the schedule and the batch they name, and never list changes."""
    if not spec.resume:
        return RepeatOnDisk()
    rdir = RunDir(spec.run_dir)
    done = rdir.eval_path(spec.key, spec.repeat)
    finished = read_json(done) if done.is_file() else None
    recipe = training_recipe(spec)
    if finished is not None and finished.get("recipe") is None:
        epochs, schedule = spec.recorded()
        other = _recorded_schedule(finished, schedule) != schedule or _other_batch(finished, spec)
        return RepeatOnDisk(kept=finished if not other and finished.get("epochs") == epochs else None, fresh=other)
    if finished is not None and not recipe_changes(finished["recipe"], recipe):
        return RepeatOnDisk(kept=finished)
    recorded = _checkpoint_recipe(spec) or (finished or {}).get("recipe")
    if recorded is None:
        return RepeatOnDisk()
    changes = tuple(recipe_changes(recorded, recipe))
    resumable = all(c.split(":", 1)[0] in RESUMABLE_SETTINGS for c in changes)
    checkpoint = (rdir.repeat_dir(spec.key, spec.repeat) / "last.pt").is_file()
    return RepeatOnDisk(changes=changes, goes_on=bool(changes) and resumable and checkpoint,
                        fresh=not resumable)


def finished_eval(spec: RepeatSpec) -> dict | None:
    """The repeat's eval.json when resuming and it was trained as ``spec`` asks; else None."""
    return repeat_on_disk(spec).kept


def check_writable(directory) -> None:
    """An OSError naming ``directory`` and this host when this process cannot write there."""
    try:
        os.makedirs(directory, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-probe.", dir=directory)
        os.close(fd)
        os.remove(probe)
    except OSError as exc:
        raise OSError(
            f"cannot write the run directory {directory} on host {socket.gethostname()}: "
            f"{exc.strerror or exc}; every worker must reach RUN_DIR at the same path "
            f"(a shared filesystem on a cluster, see docs/scale.md)"
        ) from None


def settings_read(cls) -> frozenset:
    """The protocol settings that reach a model of class ``cls`` (a sweep over any other would train
    the same model at every point).

    What its ``from_data`` takes of :func:`_model_settings` (``snn`` standing for the SNN
    parameters and :data:`SNN_SETTINGS`) and, for a model trained by epochs, its schedule: the
    epochs, the learning-rate schedule, its own learning rate and batch (``lr_setting``,
    ``batch_setting``) and, on spikes, the encoder draws.
    """
    import inspect

    taken = {name for name, p in inspect.signature(cls.from_data).parameters.items()
             if name not in ("data", "seed") and p.kind is not inspect.Parameter.VAR_KEYWORD}
    if "snn" in taken:
        taken |= set(SNN_SETTINGS)
    if cls.trains_by_epochs:
        taken |= {"epochs", "lr_schedule", cls.lr_setting, cls.batch_setting}
    if _trains_on_draws(cls):
        taken.add("spike_draws")
    return frozenset(taken)


def _model_settings(s: dict) -> tuple[dict, dict]:
    """From run_protocol's settings: what each model's from_data takes, and the learning rates by setting."""
    # the SNNs' constructor parameters: ``snn``, and the ones a sweep may set by name
    snn = {**(s.get("snn") or {}),
           **{k: s[k] for k in SNN_SETTINGS if s.get(k) is not None}}
    model_settings = {"snn": snn, "lstm_hidden": s["lstm_hidden"] or LSTM_HIDDEN,
                      "window_ms": int(s["window_ms"]), "stride_ms": int(s["stride_ms"] or s["window_ms"])}
    learning_rates = {"lr": float(s["lr"]), "lstm_lr": float(s["lstm_lr"] or LSTM_LR)}
    return model_settings, learning_rates


def estimate_training(data, specs, log=print, executor: str = "local") -> float:
    """Time a batch of each torch model among ``specs`` (``time_one_batch``: the faster of two
    steps) and log how long training them all will take.

    Returns the estimate in seconds. A model built for this only is thrown
    away after its steps (each repeat seeds torch and numpy afresh). Over an
    hour on a CPU, the line points at the CPU preset. The estimate is for one
    training after another; with ``executor="ray"`` the line says that the
    tasks run side by side.
    """
    from lava_proprio.models import MODEL_CLASSES
    from lava_proprio.models.fitting import pick_device, time_one_batch

    fits, total, device = [], 0.0, None
    for key in dict.fromkeys(spec.key for spec in specs):
        cls = MODEL_CLASSES[key]
        todo = [spec for spec in specs if spec.key == key]
        if not cls.trains_by_epochs:
            continue
        spec, s = todo[0], todo[0].settings
        model_settings, learning_rates = _model_settings(s)
        device, batch_size = pick_device(s["device"]), spec.batch_size()
        x = data.spikes if cls.input_kind == "spikes" else data.raw
        train = np.asarray(spec.train, dtype=int)
        probe = cls.from_data(data, seed=spec.seed, **model_settings)
        seconds = time_one_batch(probe, x[train], data.labels[train], batch_size=batch_size,
                                 lr=learning_rates[cls.lr_setting], device=device, accel=s["accel"])
        fit = len(todo) * estimate_fit_seconds(seconds, len(spec.train), len(spec.test), batch_size,
                                               int(s["epochs"]), int(s["eval_every"]))
        fits.append((key, fit, batch_size))
        total += fit
    if fits:
        batches = {b for _, _, b in fits}
        parts = [f"{key} {format_duration(fit)}" + (f" at batch {b}" if len(batches) > 1 else "") for key, fit, b in fits]
        of = f"of {fits[0][2]}" if len(batches) == 1 else "of each"
        line = (f"estimated training time: {format_duration(total)} ({', '.join(parts)}; from a timed batch "
                f"{of} on {device}, one training after another"
                + ("; Ray runs them side by side, each on fewer threads" if executor == "ray" else "") + ")")
        if device.type == "cpu" and total > 3600:
            line += ("; on a CPU, `lava-proprio train --preset cpu` trains smaller networks for fewer "
                     "epochs (docs/training.md)")
        log(line)
    return total


def usable_spike_draws(data, data_path, keys, spike_draws: int, asked: bool, log=print) -> int:
    """``spike_draws`` if the SNNs among ``keys`` can train on that many draws of ``data``'s spikes.

    Spikes the encoder did not make from the file's readings cannot be drawn
    again: draws that were ``asked`` for are then a ValueError naming the file
    (before any training), the preset's fall back to 1 with one logged line.
    """
    from lava_proprio.data.encode import check_redrawable
    from lava_proprio.models import MODEL_CLASSES

    spike_draws = int(spike_draws)
    redraws = [k for k in keys if _trains_on_draws(MODEL_CLASSES[k])]
    if spike_draws <= 1 or not redraws:
        return spike_draws
    try:
        check_redrawable(data, f"spike_draws={spike_draws} ({', '.join(redraws)})")
    except ValueError:
        if asked:
            raise
        log(f"{data_path}: its spikes were not made from its readings by lava_proprio.encoding.encode, so "
            f"the SNNs train on the stored spikes alone (the preset's spike_draws={spike_draws} falls back to 1)")
        return 1
    return spike_draws


def _trains_on_draws(cls) -> bool:
    """Whether a model class trains epoch by epoch on spikes (so on fresh encoder draws)."""
    return bool(cls.trains_by_epochs and cls.input_kind == "spikes")


_DRAWS: list = []  # [(data, (n_draws, rows), draws)]: the last training split's draws


def release_training_draws() -> None:
    """Drop the cached draws (hundreds of MB at 4 spindles per sensor) once a run's trainings are done."""
    _DRAWS.clear()


def _training_draws(data, n_draws: int, rows: np.ndarray) -> list:
    """:func:`lava_proprio.data.encoder_draws` of the training trials, kept for the next model and
    repeat of the same split (both SNNs and every repeat train on the same draws)."""
    from lava_proprio.data import encoder_draws

    key = (n_draws, tuple(int(r) for r in rows))
    if not (_DRAWS and _DRAWS[0][0] is data and _DRAWS[0][1] == key):
        _DRAWS[:] = [(data, key, encoder_draws(data, n_draws, rows=rows))]
    return _DRAWS[0][2]


def train_repeat(data, spec: RepeatSpec) -> dict:
    """Train, save and evaluate one (model, repeat); returns what its eval.json holds.

    ``data`` is the dataset (:class:`lava_proprio.data.ProprioData`, with its
    spikes when the model reads them). Writes the repeat's model.pt,
    config.json, history.json and eval.json (and the torch models'
    checkpoints, from which an interrupted repeat resumes).
    """
    import torch

    from lava_proprio.models import MODEL_CLASSES
    from lava_proprio.models.fitting import pick_device

    run, key, k, rseed, s = RunDir(spec.run_dir), spec.key, int(spec.repeat), int(spec.seed), spec.settings
    rdir = run.repeat_dir(key, k)
    check_writable(rdir)
    train, test = np.asarray(spec.train, dtype=int), np.asarray(spec.test, dtype=int)
    cls = MODEL_CLASSES[key]
    x = data.spikes if cls.input_kind == "spikes" else data.raw
    # valid steps (spikes) or samples (raw) per trial: losses and decisions skip the padding
    lengths = data.spike_lengths if cls.input_kind == "spikes" else data.lengths
    y_train, y_test = data.labels[train], data.labels[test]
    trained_epochs, schedule = spec.recorded()
    done = run.eval_path(key, k)
    recipe = training_recipe(spec)
    # a repeat whose checkpoints are of another recipe (or, before recipes were recorded, another
    # schedule or batch) is trained again from scratch, not resumed
    fresh = not spec.resume or repeat_on_disk(spec).fresh
    if fresh:
        for name in ("last.pt", "best.pt"):  # never resumed as this recipe's after an interruption
            (rdir / name).unlink(missing_ok=True)
    write_json(rdir / RECIPE_FILE, recipe)  # before the fit: the checkpoints it writes are this recipe's
    model_settings, learning_rates = _model_settings(s)
    device = pick_device(s["device"])
    torch.manual_seed(rseed)
    np.random.seed(rseed % (2**32))
    model = cls.from_data(data, seed=rseed, **model_settings)
    x_draws = None
    if _trains_on_draws(cls) and int(s.get("spike_draws", 1)) > 1:
        x_draws = _training_draws(data, int(s["spike_draws"]), train)
    t0 = time.perf_counter()
    if cls.trains_by_epochs:
        model.fit(
            x[train], y_train, epochs=int(s["epochs"]), lr=learning_rates[cls.lr_setting],
            batch_size=spec.batch_size(), eval_data=(x[test], y_test, lengths[test]), device=device, seed=rseed,
            checkpoint_dir=rdir, resume=not fresh, progress=spec.progress,
            desc=f"{key} #{k}", accel=s["accel"], eval_every=int(s["eval_every"]), lr_schedule=s["lr_schedule"],
            lengths=lengths[train], **({"x_draws": x_draws} if x_draws else {}),
        )
        history = model.history_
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
    model.save(run.model_path(key, k), metadata=config)
    write_json(run.config_path(key, k), config)
    write_json(run.history_path(key, k), history)
    ev = evaluate_model(model, x[test], y_test, step_ms=int(s["step_ms"]), lengths=lengths[test],
                        n_classes=data.n_classes)
    ev.update({"epochs": trained_epochs, "lr_schedule": schedule, "fit_seconds": fit_s,
               "last_epoch_train_accuracy": float(history[-1]["train_accuracy"]) if history else None,
               "batch_size": spec.batch_size(), "recipe": recipe,
               "seed": rseed, "device": str(device), "torch_threads": torch.get_num_threads(),
               "test_indices": [int(i) for i in test]})
    ev.update(model.fit_record())
    write_json(done, ev)
    return ev


def evaluate_model(model, x, y, step_ms=100, lengths=None, n_classes=None) -> dict:
    """Test accuracy, accuracy over time and confusion matrix of a fitted model.

    ``confusion[i][j]`` counts the trials of class i decided as j; ``undecided[i]``
    those of class i left without a decision (-1: an SNN whose output stayed
    silent), so that each row of the two together counts every test trial of its class.
    """
    from sklearn.metrics import confusion_matrix

    t_ms, preds = model.predictions_over_time(x, step_ms=step_ms, lengths=lengths)
    final = preds[-1]
    n_classes = n_classes or model.n_classes
    y = np.asarray(y)
    return {
        "accuracy": float((final == y).mean()),
        "t_ms": [int(t) for t in t_ms],
        "accuracy_over_time": [float(a) for a in (preds == y[None, :]).mean(axis=1)],
        "predictions": [int(p) for p in final],  # -1: no class (an SNN whose output stayed silent)
        "labels": [int(v) for v in y],
        "confusion": confusion_matrix(y, final, labels=list(range(n_classes))).tolist(),
        "undecided": [int(((y == c) & (final < 0)).sum()) for c in range(n_classes)],
    }
