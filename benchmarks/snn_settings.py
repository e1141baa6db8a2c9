"""Measure one SNN configuration on validation splits carved from a dataset's training trials.

Not a speed benchmark: the measurements that chose the library's default SNN
(docs/snn-validation.md). The dataset's
protocol split (``stratified_split(labels, 0.8, seed=0)``, what ``lava-proprio
train`` uses) gives the training trials; each ``--folds`` seed splits those again
75/25 (stratified) and the network is trained on the 75 % and scored on the 25 %.
The test split is never read. Prints one line per fold (with each layer's count of
neurons that stay silent on every validation trial) and a summary line::

    val: MEAN +- STD  train: MEAN +- STD  (N folds, S s per fold)

Usage::

    python benchmarks/snn_settings.py [DATA.h5] [--model hybrid|cuba] [--preset none|cpu]
        [--folds 2] [--seeds 1] [--epochs E] [--lr LR] [--lr-schedule S] [--batch-size B]
        [--draws K] [--hidden 128,128] [--set NAME=VALUE ...] [--over-time MS]

``--over-time MS`` adds, for every run, the validation accuracy of the decision available
every MS ms of the trial (the output count up to then), and last their mean over the runs:
how early each network knows, and whether the end of the trial helps or hurts the decision.
A model with a decision horizon (``--set decision_horizon=calibrate``) also prints the horizon
in use and its validation accuracy over the whole trial, the paper's decision of the same
network.

``--preset cpu`` trains as ``lava-proprio train --preset cpu`` does: its network and its
schedule (epochs, batch size, learning rate and schedule, encoder draws); a flag given
overrides the preset's value, as in ``lava-proprio train``. ``--preset none`` starts from the
constructor's defaults and this script's own schedule (30 epochs, batch 8, lr 0.01 cosine,
the stored draw). The summary line names every resolved setting, so a row can be read
without the command that made it.

The initial weights move a 40-trial fold's accuracy by a few trials, so one run per fold
resolves only large effects: ``--seeds K`` trains every fold from K weight seeds and reports
the mean and spread over all the runs (fold k, run j: weight seed ``seed + j + k``).

``--set`` passes model parameters (e.g. ``--set rf_period=100 --set rf_decay=0.005``),
parsed as ``lava-proprio train --snn`` parses them (``lava_proprio.cli.train.snn_param``).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch


#: This script's own schedule, used without a preset (``--preset none``).
OWN = {"epochs": 30, "batch_size": 8, "lr": 0.01, "lr_schedule": "cosine", "spike_draws": 1}


def resolve_schedule(a) -> dict:
    """Epochs, batch size, learning rate and schedule, and encoder draws: each flag given,
    else the preset's (``resolve_preset``, as ``lava-proprio train --preset`` resolves it),
    else this script's own."""
    from lava_proprio.training.protocol import resolve_preset

    given = {"epochs": a.epochs, "batch_size": a.batch_size, "lr": a.lr, "lr_schedule": a.lr_schedule,
             "spike_draws": a.draws}
    if a.preset == "none":
        base = {**OWN, **{k: v for k, v in given.items() if v is not None}}
    else:
        base = resolve_preset(a.preset, **given)
    return {("draws" if k == "spike_draws" else k): base[k] for k in given}


def protocol_train_rows(labels: np.ndarray) -> np.ndarray:
    """The protocol's training trials (``lava-proprio train``'s split), sorted."""
    from lava_proprio.data import stratified_split

    return np.sort(np.asarray(stratified_split(labels, train_fraction=0.8, seed=0)[0]))


def folds(labels: np.ndarray, n: int, first: int = 0):
    """``(train, validation)`` index pairs inside the protocol's training split (folds
    ``first`` .. ``first + n - 1``)."""
    from lava_proprio.data import stratified_split

    train = protocol_train_rows(labels)
    for k in range(first, first + n):
        tr, va = stratified_split(labels[train], train_fraction=0.75, seed=100 + k)
        yield train[np.asarray(tr)], train[np.asarray(va)]


def with_rf_bank(cls):
    """``cls`` whose ``rf_period``/``rf_decay`` may also be ``(lo, hi)``: a bank over the
    first layer's neurons (periods log-spaced, decays linearly spaced), set on lava-dl's
    RF-IZ neuron as per-neuron ``sin_decay``/``cos_decay``. For measurements only:
    export and the Lava graph take one period and decay per layer."""

    class WithBank(cls):
        @classmethod
        def _param_names(klass):  # the wrapped model's parameters, not this signature's
            return cls._param_names()

        def __init__(self, n_inputs, n_classes, rf_period=None, rf_decay=None, **kwargs):
            bank = not (np.isscalar(rf_period) and np.isscalar(rf_decay))
            scalar = {k: (float(np.mean(v)) if not np.isscalar(v) else v)
                      for k, v in (("rf_period", rf_period), ("rf_decay", rf_decay)) if v is not None}
            super().__init__(n_inputs, n_classes, **scalar, **kwargs)
            if bank and self.first_layer == "rf_iz":
                n, size = self.blocks[0].neuron, self.hidden[0]
                period = (np.full(size, float(rf_period)) if np.isscalar(rf_period) else
                          np.logspace(np.log10(rf_period[0]), np.log10(rf_period[1]), size))
                decay = (np.full(size, float(rf_decay)) if np.isscalar(rf_decay)
                         else np.linspace(rf_decay[0], rf_decay[1], size))
                for name, f in (("sin_decay", np.sin), ("cos_decay", np.cos)):
                    getattr(n, name).data = torch.as_tensor(n.p_scale * f(2 * np.pi / period) * (1 - decay),
                                                            dtype=torch.float32)

    WithBank.__name__ = cls.__name__
    return WithBank


def probe(cls, x, y, a, params) -> int:
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import cross_val_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    from lava_proprio.data import stratified_split
    from lava_proprio.models.fitting import enable_accel

    enable_accel()
    train = np.asarray(stratified_split(y, train_fraction=0.8, seed=0)[0])
    torch.manual_seed(a.seed)
    model = cls(x.shape[1], int(y.max()) + 1, hidden=tuple(int(h) for h in a.hidden.split(",")), **params)
    model.start_from(x[train])  # fit()'s start
    model.eval()
    counts, counts1 = [], []
    with torch.no_grad():
        for s in range(0, len(train), 40):
            # the first layer's input as in forward: the afferents, then the time cells (if any)
            h0 = model.blocks[0](model.with_clock(torch.as_tensor(x[train[s:s + 40]], dtype=torch.float32)))
            h1 = model.blocks[1](h0)
            counts.append(h0.sum(-1).numpy())
            counts1.append(h1.sum(-1).numpy())
    clf = make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=3000))
    res = []
    for c in (np.concatenate(counts), np.concatenate(counts1)):
        res.append((float(cross_val_score(clf, c, y[train], cv=5).mean()), c.mean() / x.shape[-1],
                    float((c.sum(0) == 0).mean())))
    print(f"probe {a.model} {' '.join(f'{k}={v}' for k, v in a.set)}: layer0 LR {res[0][0]:.3f} rate {res[0][1]:.3f} silent "
          f"{res[0][2]:.2f} | layer1 LR {res[1][0]:.3f} rate {res[1][1]:.3f} silent {res[1][2]:.2f}", flush=True)
    return 0


def training_draws(data, k: int) -> tuple[np.ndarray, list]:
    """The protocol's training rows and ``k - 1`` other encoder draws of them
    (:func:`lava_proprio.data.encoder_draws`: draw r is the file encoded with seed S + r)."""
    from lava_proprio.data import encoder_draws

    train = protocol_train_rows(np.asarray(data.labels))
    return train, encoder_draws(data, k, rows=train)  # bool, as stored: a model converts each batch


def silent_neurons(model, x: np.ndarray, batch: int = 20) -> list[tuple[int, int]]:
    """``(silent, size)`` per layer: the neurons that fire no spike on any trial of ``x``.

    Such a neuron passes nothing to the layers after it on these trials: width the
    trained network does not use."""
    totals = [0.0] * len(model.blocks)
    hooks = [block.register_forward_hook(lambda mod, inp, out, i=i: totals.__setitem__(
        i, totals[i] + out.detach().float().sum(dim=(0, 2)))) for i, block in enumerate(model.blocks)]
    try:
        for _ in model.outputs(x, batch_size=batch):  # batched, in eval mode, training mode restored
            pass
    finally:
        for hook in hooks:
            hook.remove()
    return [(int((t == 0).sum()), int(t.numel())) for t in totals]


def whole_trial_score(model, x: np.ndarray, y: np.ndarray) -> float:
    """``model.score`` with the paper's decision, the whole trial's counts, whatever its horizon."""
    horizon = int(model.decision_horizon_)
    model.decision_horizon_.fill_(0)
    try:
        return model.score(x, y)
    finally:
        model.decision_horizon_.fill_(horizon)


def over_time_line(t_ms, accuracy) -> str:
    """``"500 ms 0.225, 1000 ms 0.175, ..."``: accuracy at each decision time."""
    return ", ".join(f"{int(t)} ms {float(v):.3f}" for t, v in zip(t_ms, accuracy))


def learned_dynamics(model) -> str:
    """The resonators' period and decay after training (``rf_dynamics_lr_scale``); a bank by its range."""
    neuron = model.blocks[0].neuron
    period, decay = np.ravel(neuron.period), np.ravel(neuron.decay)
    if period.size == 1:
        return f"; learned period {period[0]:.0f} ms, decay {decay[0]:.4f}"
    return (f"; learned periods {period.min():.0f}-{period.max():.0f} ms, "
            f"decays {decay.min():.4f}-{decay.max():.4f}")


def main(argv) -> int:
    from lava_proprio.cli.train import snn_param

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dataset", nargs="?", default="datasets/ycb10-demo.h5",
                   help="encoded dataset (default: the demo's, written by make demo)")
    p.add_argument("--model", choices=("hybrid", "cuba"), default="hybrid")
    p.add_argument("--folds", type=int, default=2)
    p.add_argument("--seeds", type=int, default=1,
                   help="weight seeds per fold (fold k, run j: weight seed --seed + j + k)")
    p.add_argument("--epochs", type=int, default=None, help=f"default: the preset's ({OWN['epochs']} without one)")
    p.add_argument("--lr", type=float, default=None, help=f"default: the preset's ({OWN['lr']} without one)")
    p.add_argument("--lr-schedule", default=None, help=f"default: the preset's ({OWN['lr_schedule']} without one)")
    p.add_argument("--batch-size", type=int, default=None,
                   help=f"default: the preset's ({OWN['batch_size']} without one)")
    p.add_argument("--hidden", default="128,128")
    p.add_argument("--set", action="append", default=[], type=snn_param, metavar="NAME=VALUE",
                   help="model parameter, as lava-proprio train --snn takes it")
    p.add_argument("--preset", choices=("none", "cpu"), default="none",
                   help="start from the cpu preset's network and schedule (--set and the schedule flags "
                        "override them)")
    p.add_argument("--draws", type=int, default=None,
                   help="encoder draws of the training trials: epoch e trains on draw e %% K (draw 0: the file's); "
                        "default: the preset's (1 without one)")
    p.add_argument("--first-fold", type=int, default=0, help="index of the first fold (fold k: seed 100 + k)")
    p.add_argument("--seed", type=int, default=0, help="torch seed of the weights (fold k, run j: seed + j + k)")
    p.add_argument("--over-time", type=int, default=None, metavar="MS",
                   help="also print each run's validation accuracy of the decision available every MS ms "
                        "(the count up to then; the last is the whole-trial decision) and their mean")
    p.add_argument("--probe", action="store_true",
                   help="no training: 5-fold logistic regression on the first layer's whole-trial spike "
                        "counts at the start (training split only), a cheap screen for first layers")
    a = p.parse_args(argv)
    schedule = resolve_schedule(a)
    for name in ("folds", "seeds"):
        if getattr(a, name) < 1:
            p.error(f"--{name} must be at least 1, got {getattr(a, name)}")
    if a.over_time is not None and a.over_time < 1:
        p.error(f"--over-time must be at least 1 ms, got {a.over_time}")

    from lava_proprio.data import read_dataset
    from lava_proprio.models import CubaSNN, HybridSNN
    from lava_proprio.models.snn import CPU_NETWORK, network_parameters

    from pathlib import Path

    if not Path(a.dataset).is_file():
        print(f"skipped: no dataset at {a.dataset} (run `make demo` first or give one)")
        return 0
    data = read_dataset(a.dataset)
    x = np.asarray(data.spikes)  # bool: a quarter of float32's memory, and the same batches
    y = np.asarray(data.labels)
    cls = HybridSNN if a.model == "hybrid" else CubaSNN
    # --set cuba.NAME=V sets NAME for that network alone, as lava-proprio train --snn does
    params = network_parameters({**(CPU_NETWORK if a.preset == "cpu" else {}), **dict(a.set)}, cls.key)
    if not all(np.isscalar(params.get(k, 0)) for k in ("rf_period", "rf_decay")):
        cls = with_rf_bank(cls)
    if a.probe:
        return probe(cls, x, y, a, params)
    train_rows, draws = training_draws(data, schedule["draws"])
    row_of = {int(r): i for i, r in enumerate(train_rows)}
    vals, trains, secs, curves = [], [], [], []
    for k, (tr, va) in enumerate(folds(y, a.folds, a.first_fold), a.first_fold):
        rows = [row_of[int(r)] for r in tr]
        for j in range(a.seeds):
            seed = a.seed + j + k
            torch.manual_seed(seed)
            model = cls(x.shape[1], int(y.max()) + 1, hidden=tuple(int(h) for h in a.hidden.split(",")),
                        **params)
            t0 = time.perf_counter()
            model.fit(x[tr], y[tr], epochs=schedule["epochs"], lr=schedule["lr"],
                      batch_size=schedule["batch_size"], progress=False, lr_schedule=schedule["lr_schedule"],
                      seed=seed, x_draws=[d[rows] for d in draws])
            secs.append(time.perf_counter() - t0)
            trains.append(model.score(x[tr], y[tr]))
            vals.append(model.score(x[va], y[va]))
            silent = ", ".join(f"{n}/{size}" for n, size in silent_neurons(model, x[va]))
            print(f"fold {k} seed {seed}: val {vals[-1]:.3f} train {trains[-1]:.3f} last-epoch train "
                  f"{model.history_[-1]['train_accuracy']:.3f} loss {model.history_[-1]['train_loss']:.3f} "
                  f"({secs[-1]:.0f} s); silent neurons per layer on the validation trials: {silent}"
                  + (f"; decision horizon {model.horizon or 'whole trial'} (val over the whole trial "
                     f"{whole_trial_score(model, x[va], y[va]):.3f})" if model.decision_horizon else "")
                  + (learned_dynamics(model) if params.get("rf_dynamics_lr_scale") else ""),
                  flush=True)
            if a.over_time:
                t_ms, acc = model.accuracy_over_time(x[va], y[va], step_ms=a.over_time)
                curves.append(acc)
                print(f"fold {k} seed {seed} over time: {over_time_line(t_ms, acc)}", flush=True)
    if curves:
        print(f"mean over time: {over_time_line(t_ms, np.mean(curves, axis=0))}")
    settings = " ".join(f"{k}={v}" for k, v in schedule.items())
    print(f"{a.model} {' '.join(f'{k}={v}' for k, v in a.set)} preset={a.preset} {settings} hidden={a.hidden} | "
          f"val: {np.mean(vals):.3f} +- {np.std(vals):.3f}  train: {np.mean(trains):.3f} +- "
          f"{np.std(trains):.3f}  ({a.folds} folds x {a.seeds} seeds, {np.mean(secs):.0f} s per run)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
