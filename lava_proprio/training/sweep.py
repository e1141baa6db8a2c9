"""Hyperparameter grid search, scored on a validation split carved from the training trials.

``run_sweep`` takes the protocol's split (same data, ``seed``,
``train_fraction`` and ``limit_per_class`` as ``lava-proprio train``), carves
a stratified validation split out of its *training* trials and trains one
model per grid point (``repeats`` seeds each) on the rest; a point's score is
its mean validation accuracy. The test split is never read, so the best
point can then be trained and tested once by the protocol.

Points run one after another in this process (``executor="local"``) or as
Ray Tune trials of a grid search (``executor="ray"``, an embedded Ray or a
cluster); both train every point with
:func:`lava_proprio.training.protocol.train_repeat`.

SWEEP_DIR layout::

    split.json                       protocol split + the fit/val carve-out, dataset fingerprint
    point_<i>/<model>/repeat_<k>/... a protocol RunDir's repeats (eval.json: validation)
    sweep.json, sweep.md, sweep.png
    tune/                            Ray Tune's own experiment state (ray only)
"""

from __future__ import annotations

import inspect
import itertools
import shlex
from pathlib import Path

import numpy as np

from lava_proprio.atomic import save_figure, write_json, write_text
from lava_proprio.training.executor import Task, TaskError, check_executor, prepare_worker, ray_task_cpus, run_tasks
from lava_proprio.training.params import format_value, parse_value, split_values
from lava_proprio.training.protocol import (PRESETS, SNN_SETTINGS, RepeatSpec, _model_settings, check_settings,
                                            closest_snn_name, finished_eval, limit_indices, release_training_draws,
                                            resolve_preset, settings_read, snn_names_hint, train_repeat,
                                            unknown_snn_names, usable_spike_draws)
from lava_proprio.training.run_dir import RunDir, read_json


def _sizes(text: str) -> list[int]:
    sizes = [int(v) for v in text.split(",")]
    if len(sizes) != 2 or min(sizes) < 1:
        raise ValueError("expected two positive sizes like 400,400")
    return sizes


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise ValueError("expected a positive number")
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise ValueError("expected a positive integer")
    return value


def _choice(*options):
    def parse(text: str) -> str:
        if text not in options:
            raise ValueError(f"expected one of {', '.join(options)}")
        return text
    return parse


def _gain(text: str):
    return text if text == "default" else _positive_float(text)


def _on_off_default(text: str):
    return {"default": "default", "on": True, "off": False}[_choice("default", "on", "off")(text)]


def _on_off(text: str) -> bool:
    return _choice("on", "off")(text) == "on"


#: Sweepable settings: run_protocol's keyword, how a grid value is read, whether
#: the grid separates its values with ';' (values that hold commas themselves).
SWEEP_PARAMS = {
    "lr": (_positive_float, False),
    "lstm_lr": (_positive_float, False),
    "batch_size": (_positive_int, False),
    "lstm_batch_size": (_positive_int, False),
    "epochs": (_positive_int, False),
    "hidden": (_sizes, True),
    "lstm_hidden": (_sizes, True),
    "lr_schedule": (_choice("constant", "cosine"), False),
    "input_gain": (_gain, False),
    "hold_balance": (_on_off_default, False),
    "weight_norm": (_on_off, False),
    "window_ms": (_positive_int, False),
    "stride_ms": (_positive_int, False),
    "spike_draws": (_positive_int, False),
}

#: Grid names ``snn.NAME`` sweep any SNN constructor parameter NAME (``snn.rf_decay=0.01,0.02``).
SNN_PREFIX = "snn."


def setting_of(name: str) -> str:
    """The protocol setting a grid name sets: ``snn`` for ``snn.NAME``, else the name itself."""
    return "snn" if name.startswith(SNN_PREFIX) else name


#: The protocol settings a preset sets besides the SNN parameters (the sweep's base takes them from it).
PRESET_SETTINGS = ("epochs", "batch_size", "lstm_batch_size", "lr", "lr_schedule", "spike_draws", "eval_every")

#: ``lava-proprio train`` options of run_protocol's keywords (the best point's command line).
TRAIN_FLAGS = {
    "preset": "--preset", "epochs": "--epochs", "seed": "--seed", "limit_per_class": "--limit-per-class",
    "batch_size": "--batch-size", "lr": "--lr", "lr_schedule": "--lr-schedule", "lstm_lr": "--lstm-lr",
    "lstm_batch_size": "--lstm-batch-size",
    "hidden": "--hidden", "weight_norm": "--weight-norm", "hold_balance": "--hold-balance",
    "input_gain": "--input-gain", "lstm_hidden": "--lstm-hidden", "window_ms": "--window-ms",
    "stride_ms": "--stride-ms", "step_ms": "--step-ms", "eval_every": "--eval-every",
    "spike_draws": "--spike-draws",
    "train_fraction": None, "device": "--device", "accel": "--no-accel",
}


def parse_grid(text: str) -> dict[str, list]:
    """``"lr=0.01,0.003 hidden=128,128;400,400"`` -> ``{"lr": [0.01, 0.003], "hidden": [[128, 128], [400, 400]]}``.

    Space-separated ``NAME=VALUES``; values are separated by commas, or by
    semicolons for settings whose values hold commas (``hidden``,
    ``lstm_hidden``). Names may use dashes (``batch-size``). ``snn.NAME`` sweeps
    the SNN constructor parameter NAME; its values are separated by the commas
    outside brackets, each read as ``--snn NAME=VALUE`` reads it
    (``snn.cuba_voltage_decay=0.03,(0.03,0.01,0.01)``: one value for every layer,
    then one per layer).
    """
    grid: dict[str, list] = {}
    items = str(text).split()
    if not items:
        raise ValueError("empty grid; give NAME=V1,V2 ... (e.g. \"lr=0.01,0.003 hidden=128,128;400,400\")")
    for item in items:
        name, sep, values = item.partition("=")
        key = name.strip().replace("-", "_")
        if not sep or not values:
            raise ValueError(f"grid item {item!r} is not NAME=V1,V2,...")
        if key in grid:
            raise ValueError(f"grid item {item!r}: {name!r} given twice")
        if key.startswith(SNN_PREFIX):
            grid[key] = _snn_values(item, key[len(SNN_PREFIX):], values)
            continue
        if key not in SWEEP_PARAMS:
            raise ValueError(f"grid item {item!r}: cannot sweep {name!r}; choose from {', '.join(SWEEP_PARAMS)} "
                             f"or {SNN_PREFIX}NAME (an SNN parameter)")
        parse, semicolons = SWEEP_PARAMS[key]
        parsed = []
        for value in values.split(";" if semicolons else ","):
            try:
                parsed.append(parse(value))
            except (ValueError, KeyError) as exc:
                raise ValueError(f"grid item {item!r}: bad value {value!r} ({exc})") from None
        grid[key] = parsed
    return grid


def _check_snn_param(item: str, param: str) -> None:
    """A ValueError naming the grid item if ``param`` is no SNN constructor parameter."""
    if unknown_snn_names([param]):
        raise ValueError(f"grid item {item!r}: {param!r} is not an SNN parameter{closest_snn_name(param)}; "
                         f"{snn_names_hint()}")


def _for_another_network(name: str, key: str) -> bool:
    """Whether grid item ``name`` is ``snn.NET.NAME`` for a network NET other than model ``key``
    (which would then train the same model at every point)."""
    from lava_proprio.models.snn import split_network_name

    net = split_network_name(name[len(SNN_PREFIX):])[0] if name.startswith(SNN_PREFIX) else None
    return net is not None and net != key


def _snn_values(item: str, param: str, values: str) -> list:
    """The values of a grid item ``snn.PARAM=VALUES``; a ValueError naming the item if PARAM is no
    SNN parameter or a value does not read."""
    _check_snn_param(item, param)
    try:
        return [parse_value(v) for v in split_values(values)]
    except ValueError as exc:
        raise ValueError(f"grid item {item!r}: {exc}") from None


def point_settings(base: dict, point: dict) -> dict:
    """The protocol settings of a grid point: ``base`` with the point's values, its ``snn.NAME``
    values put into the SNN parameters (``snn.hidden`` and the other SNN parameters that are
    protocol settings of their own, ``SNN_SETTINGS``, into those settings, which take precedence)."""
    s = {**base, **{k: v for k, v in point.items() if not k.startswith(SNN_PREFIX)}}
    snn = {k[len(SNN_PREFIX):]: v for k, v in point.items() if k.startswith(SNN_PREFIX)}
    s.update({k: snn.pop(k) for k in list(snn) if k in SNN_SETTINGS})
    if snn:
        s["snn"] = {**(base.get("snn") or {}), **snn}
    return s


def grid_points(grid: dict[str, list]) -> list[dict]:
    """Every combination of the grid's values, the last name varying fastest."""
    return [dict(zip(grid, values)) for values in itertools.product(*grid.values())]


def protocol_defaults() -> dict:
    """run_protocol's training settings and their defaults (one source for train and sweep)."""
    from lava_proprio.training.protocol import run_protocol

    skip = {"data_path", "out", "models", "repeats", "resume", "progress", "report", "estimate", "log",
            "executor", "ray_address", "cpus_per_task", "gpus_per_task", "ray_cpus"}
    return {name: p.default for name, p in inspect.signature(run_protocol).parameters.items()
            if name not in skip}


def train_command(data_path, model: str, settings: dict, out: str = "RUN_DIR", named=()) -> str:
    """The ``lava-proprio train`` command line of ``settings``: options left at their defaults
    omitted, except those ``named`` (grid names, e.g. a sweep's swept ``lr`` or ``snn.rf_decay``),
    which are written whatever their value, so the command says what the sweep chose."""
    named = set(named)
    named_snn = {k[len(SNN_PREFIX):] for k in named if k.startswith(SNN_PREFIX)}
    named |= named_snn & set(SNN_SETTINGS)  # snn.hidden is --hidden
    defaults = protocol_defaults()
    # what `train` resolves with no flag: the preset's values over run_protocol's own defaults
    preset = settings.get("preset") or defaults["preset"]
    baseline = {**defaults, **{k: v for k, v in resolve_preset(preset).items() if k not in ("snn", "preset")}}
    words = ["lava-proprio", "train", str(data_path), "--model", model]
    for key, flag in TRAIN_FLAGS.items():
        value = settings.get(key, baseline.get(key))
        if flag is None or (value == baseline.get(key) and key not in named):
            continue
        if key == "weight_norm":
            words += [flag] if value else []
        elif key == "accel":
            words += [flag] if not value else []
        elif key == "hold_balance":
            words += [flag, "on" if value is True else "off" if value is False else "default"]
        elif isinstance(value, (list, tuple)):
            words += [flag, ",".join(str(v) for v in value)]
        else:
            words += [flag, str(value)]
    # the SNN parameters that differ from the preset's network, as --snn NAME=VALUE
    preset_snn = PRESETS[preset]["snn"]
    for name, value in (settings.get("snn") or {}).items():
        if name not in preset_snn or preset_snn[name] != value or name in named_snn:
            words += ["--snn", f"{name}={format_value(value)}"]
    return " ".join(shlex.quote(w) for w in words + ["--out", out])


def _grid_value(name: str, value) -> str:
    """A point's value as its grid item writes it (sizes as ``8,8``, SNN values as ``--snn`` reads them)."""
    if name.startswith(SNN_PREFIX):
        return format_value(value)
    return ",".join(map(str, value)) if isinstance(value, list) else str(value)


def _point_label(point: dict) -> str:
    return " ".join(f"{k}={_grid_value(k, v)}" for k, v in point.items())


def score_point(data, specs: list[RepeatSpec]) -> dict:
    """Train a point's repeats (keeping finished ones); its validation accuracies and fit time."""
    evals = [finished_eval(spec) or train_repeat(data, spec) for spec in specs]
    acc = [float(e["accuracy"]) for e in evals]
    return {"val_accuracy": float(np.mean(acc)), "val_std": float(np.std(acc)), "val_accuracies": acc,
            "fit_seconds": float(sum(e["fit_seconds"] for e in evals))}


def _tune_trainable(config, data=None, specs=None, cpus=1):
    from ray import tune

    prepare_worker(cpus)
    tune.report(score_point(data, specs[config["point"]]))


def _score_on_tune(data, specs, labels, out, address, cpus_per_task, gpus_per_task, ray_cpus, progress, log):
    """Every point as a Ray Tune trial of a grid search; the scores in point order."""
    from ray import tune
    from tqdm.auto import tqdm

    from lava_proprio.training.executor import ray_session

    bar = tqdm(total=len(specs), desc="sweep", unit="point", disable=not progress)
    emit = bar.write if (not bar.disable and log is print) else log

    class Landed(tune.Callback):
        def on_trial_complete(self, iteration, trials, trial, **info):
            bar.update(1)
            r = trial.last_result
            emit(f"{labels[trial.config['point']]}: validation accuracy {r['val_accuracy']:.3f} "
                 f"({r['fit_seconds']:.1f} s)")

    try:
        cpus = ray_task_cpus(cpus_per_task)
        with ray_session(address, ray_cpus):
            trainable = tune.with_resources(
                tune.with_parameters(_tune_trainable, data=data, specs=specs, cpus=cpus),
                {"cpu": cpus, "gpu": gpus_per_task},
            )
            tuner = tune.Tuner(
                trainable,
                param_space={"point": tune.grid_search(list(range(len(specs))))},
                tune_config=tune.TuneConfig(metric="val_accuracy", mode="max", reuse_actors=True),
                run_config=tune.RunConfig(
                    name="tune", storage_path=str(Path(out).resolve()), verbose=0, callbacks=[Landed()],
                    # Tune cannot tell a dead worker from a trial that raised: any failed trial stops
                    # the sweep (with its reason), and running it again keeps the finished points
                    failure_config=tune.FailureConfig(max_failures=0, fail_fast=True),
                ),
            )
            with _quiet_tune():
                grid = tuner.fit()
            scores: list = [None] * len(specs)
            for result in grid:
                i = result.config["point"]
                if result.error is not None:
                    cause = getattr(result.error, "cause", None) or result.error
                    raise TaskError(labels[i], cause)
                scores[i] = {k: result.metrics[k] for k in ("val_accuracy", "val_std", "val_accuracies",
                                                            "fit_seconds")}
            missing = [labels[i] for i, s in enumerate(scores) if s is None]
            if missing:
                raise TaskError(missing[0], RuntimeError("Ray Tune returned no result"))
            return scores
    finally:
        bar.close()


class _quiet_tune:
    """Tune's terminal reporter prints tables whatever ``verbose`` says; our bar replaces it."""

    def __enter__(self):
        import os

        self.old = os.environ.get("RAY_AIR_NEW_OUTPUT")
        os.environ["RAY_AIR_NEW_OUTPUT"] = "0"

    def __exit__(self, *exc):
        import os

        if self.old is None:
            os.environ.pop("RAY_AIR_NEW_OUTPUT", None)
        else:
            os.environ["RAY_AIR_NEW_OUTPUT"] = self.old
        return False


def run_sweep(
    data_path,
    out,
    grid,
    model: str = "hybrid",
    repeats: int = 1,
    val_fraction: float = 0.25,
    executor: str = "local",
    ray_address: str | None = None,
    cpus_per_task: float | None = None,
    gpus_per_task: float = 0,
    ray_cpus: int | None = None,
    resume: bool = True,
    progress: bool = True,
    log=print,
    **settings,
) -> dict:
    """Grid search on validation accuracy; writes SWEEP_DIR and returns sweep.json's dict.

    Parameters
    ----------
    data_path : dataset file
    out : SWEEP_DIR (an interrupted sweep keeps its finished points)
    grid : a grid string (:func:`parse_grid`) or ``{name: [values]}``
    model : one model key (``hybrid``, ``cuba``, ``lstm``, ``knn-raw``, ``knn-spike``)
    repeats : seeds per point (seed .. seed + repeats - 1); the score is their mean
    val_fraction : share of each class's training trials held out for validation
    executor, ray_address, cpus_per_task, gpus_per_task, ray_cpus : where the
        points run (:func:`lava_proprio.training.executor.run_tasks`)
    **settings : run_protocol's training settings (``epochs``, ``lr``,
        ``hidden``, ``seed``, ``limit_per_class``, ...) for what the grid
        does not set
    """
    from lava_proprio.data import read_dataset, stratified_split
    from lava_proprio.data.fingerprint import dataset_fingerprint, spikes_fingerprint
    from lava_proprio.models import MODEL_CLASSES
    from lava_proprio.training.protocol import resolve_models

    keys = resolve_models(model)
    if len(keys) != 1:
        raise ValueError(f"a sweep tunes one model, got {', '.join(keys)}")
    key = keys[0]
    if isinstance(grid, str):
        grid = parse_grid(grid)
    else:
        grid = {k: list(v) for k, v in grid.items()}
        for name in grid:
            if name.startswith(SNN_PREFIX):
                _check_snn_param(name, name[len(SNN_PREFIX):])
    reads = settings_read(MODEL_CLASSES[key])
    ignored = [name for name in grid if setting_of(name) not in reads or _for_another_network(name, key)]
    if ignored:
        sweepable = sorted(n for n in SWEEP_PARAMS if n in reads) + ([f"{SNN_PREFIX}NAME"] if "snn" in reads else [])
        raise ValueError(f"{key} does not read {', '.join(ignored)}, so every point would train the same "
                         f"{key}; it reads {', '.join(sweepable) or 'none of the sweepable settings'}")
    defaults = protocol_defaults()
    unknown = sorted(set(settings) - set(defaults))
    if unknown:
        raise ValueError(f"unknown setting(s) {', '.join(unknown)}")
    base = {**defaults, **settings}
    # the preset's schedule and SNN parameters for what neither the settings nor the grid set
    preset = resolve_preset(base.get("preset") or "cpu",
                            **{k: base.get(k) for k in PRESET_SETTINGS})
    base.update({k: preset[k] for k in PRESET_SETTINGS},
                snn={**preset["snn"], **(base.get("snn") or {})})
    points = grid_points(grid)
    for point in points:
        check_settings(**{**point_settings(base, point), "repeats": repeats})
    if not 0.0 < float(val_fraction) < 1.0:
        raise ValueError(f"val_fraction must be in (0, 1), got {val_fraction}")
    check_executor(executor, cpus_per_task, gpus_per_task)
    data_path = str(data_path)
    spikes = MODEL_CLASSES[key].input_kind == "spikes"
    data = read_dataset(data_path, spikes=spikes)
    if spikes and data.spikes is None:
        raise ValueError(f"{data_path} has no encoded spikes, which {key} needs; encode it first "
                         f"(`lava-proprio encode {data_path}`)")
    # the points' repeats record the spikes they trained on (a file encoded again trains them again)
    base["spikes_fingerprint"] = spikes_fingerprint(data) if spikes else None
    asked = settings.get("spike_draws") is not None or "spike_draws" in grid
    for point in points or [{}]:
        draws = int(point.get("spike_draws", base["spike_draws"]))
        if usable_spike_draws(data, data_path, [key], draws, asked=asked, log=log) != draws:
            base["spike_draws"] = 1  # the preset's draws on spikes that cannot be drawn again
            break

    seed = int(base["seed"])
    subset = limit_indices(data.labels, base["limit_per_class"])
    tr, te = stratified_split(data.labels[subset], train_fraction=base["train_fraction"], seed=seed)
    train, test = subset[tr], subset[te]
    fi, va = stratified_split(data.labels[train], train_fraction=1.0 - float(val_fraction), seed=seed)
    fit, val = train[fi], train[va]
    if len(val) == 0 or len(fit) == 0:
        raise ValueError(f"{data_path}: too few training trials per class for a validation split")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    split = {"seed": seed, "train_fraction": float(base["train_fraction"]), "val_fraction": float(val_fraction),
             "fit": [int(i) for i in fit], "val": [int(i) for i in val],
             "test_not_used": [int(i) for i in test], "dataset": data_path,
             "dataset_fingerprint": dataset_fingerprint(data)}
    if (out / "split.json").is_file() and resume:
        # the points already trained were trained on the recorded dataset: never mix in another
        RunDir(out).check_dataset(data, hint="; use a new --out for another dataset")
        old = read_json(out / "split.json")
        if old.get("fit") != split["fit"] or old.get("val") != split["val"]:
            raise ValueError(f"{out / 'split.json'} holds another split; use the same data/--seed or a new --out")
    write_json(out / "split.json", split)

    def specs_of(i, point):
        s = point_settings(base, point)
        if s.get("hidden") is not None:
            s["hidden"] = list(s["hidden"])
        return [RepeatSpec(run_dir=str(out / f"point_{i}"), key=key, repeat=r, seed=seed + r,
                           train=tuple(int(v) for v in fit), test=tuple(int(v) for v in val),
                           dataset=data_path, settings=s, resume=resume, progress=False)
                for r in range(int(repeats))]

    specs = [specs_of(i, p) for i, p in enumerate(points)]
    labels = [f"point {i} ({_point_label(p)})" for i, p in enumerate(points)]
    # every point's model is built before any trains: a value its constructor refuses stops the
    # sweep here, naming the point, not after the points before it have trained
    for label, point_specs in zip(labels, specs):
        try:
            MODEL_CLASSES[key].from_data(data, seed=seed, **_model_settings(point_specs[0].settings)[0])
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{label}: {exc}") from None
    try:
        if executor == "ray":
            scores = _score_on_tune(data, specs, labels, out, ray_address, cpus_per_task, gpus_per_task,
                                    ray_cpus, progress, log)
        else:
            scores = run_tasks(
                score_point, [Task(lbl, (sp,)) for lbl, sp in zip(labels, specs)], shared=data,
                cpus_per_task=cpus_per_task, progress=progress, desc="sweep",
                on_result=lambda t, r: f"{t.label}: validation accuracy {r['val_accuracy']:.3f} "
                                       f"({r['fit_seconds']:.1f} s)",
                log=log,
            )
    finally:
        release_training_draws()
    rows = [{"point": i, "params": p, **sc} for i, (p, sc) in enumerate(zip(points, scores))]
    best = max(rows, key=lambda r: (r["val_accuracy"], -r["point"]))
    result = {
        "dataset": data_path, "model": key, "grid": grid, "repeats": int(repeats), "executor": executor,
        "settings": {k: v for k, v in base.items() if k not in grid},
        "n_fit": int(len(fit)), "n_val": int(len(val)), "n_test_not_used": int(len(test)),
        "points": rows,
        "best": {**best, "command": train_command(data_path, key, point_settings(base, best["params"]),
                                                 named=best["params"])},
    }
    write_json(out / "sweep.json", result)
    write_text(out / "sweep.md", sweep_markdown(result))
    plot_sweep(result, out / "sweep.png")
    return result


def _ranked(result: dict) -> list[dict]:
    return sorted(result["points"], key=lambda r: (-r["val_accuracy"], r["point"]))


def sweep_markdown(result: dict) -> str:
    """sweep.md: the points sorted by validation accuracy, and the best one's train command."""
    names = list(result["grid"])
    lines = [
        f"# Sweep: {result['model']} on `{result['dataset']}`",
        "",
        f"Scored on a validation split of the training trials ({result['n_fit']} fit, {result['n_val']} "
        f"validation trials; the {result['n_test_not_used']} test trials were not used), mean over "
        f"{result['repeats']} seed(s) per point.",
        "",
        "| Rank | Point | " + " | ".join(names) + " | Validation accuracy (std) | Fit time (s) |",
        "|---" * (len(names) + 4) + "|",
    ]
    for rank, r in enumerate(_ranked(result), 1):
        values = [_grid_value(k, v) for k, v in r["params"].items()]
        lines.append(f"| {rank} | {r['point']} | " + " | ".join(values)
                     + f" | {100 * r['val_accuracy']:.1f}% ({r['val_std']:.3f}) | {r['fit_seconds']:.1f} |")
    lines += ["", "Best setting, to train and test with the paper's protocol:", "",
              "```", result["best"]["command"], "```", "", "Figure: `sweep.png`."]
    return "\n".join(lines) + "\n"


def plot_sweep(result: dict, path) -> Path:
    """sweep.png: validation accuracy of every point, best first."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ranked = _ranked(result)
    fig, ax = plt.subplots(figsize=(7, 1.2 + 0.35 * len(ranked)))
    ypos = np.arange(len(ranked))[::-1]
    ax.barh(ypos, [r["val_accuracy"] for r in ranked], xerr=[r["val_std"] for r in ranked],
            color=["tab:green"] + ["tab:blue"] * (len(ranked) - 1))
    ax.set_yticks(ypos, [_point_label(r["params"]) for r in ranked], fontsize=7)
    ax.set_xlim(0, 1)
    ax.set_xlabel("validation accuracy (mean over seeds)")
    ax.set_title(f"Sweep of {result['model']} (best in green)", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, Path(path))
