"""``lava-proprio train``: the paper's protocol on a dataset file."""

from __future__ import annotations

import argparse

MODEL_CHOICES = ("hybrid", "cuba", "lstm", "knn-raw", "knn-spike", "all")
PRESET_CHOICES = ("cpu", "paper")  # lava_proprio.training.protocol.PRESETS (checked by the tests)


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two comma-separated sizes like 400,400, got {text!r}")
    if len(sizes) != 2 or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"expected two positive sizes like 400,400, got {text!r}")
    return sizes


def _gain(text: str):
    if text == "default":
        return text
    try:
        gain = float(text)
    except ValueError:
        gain = None
    if gain is None or not gain > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number or 'default', got {text!r}")
    return gain


def snn_param(text: str) -> tuple:
    """``(name, value)`` of an SNN parameter given as NAME=VALUE on a command line.

    VALUE is a number, a comma list of numbers, true/false, none (the
    parameter's "off": ``rate_window=none``), a word, or a Python literal in
    brackets or braces (``rf_period=(250,4000)``, ``balance={0: 3}``); dashes in
    NAME become underscores (``lava_proprio.training.params.parse_value``). An
    argparse ``type`` (``--snn`` here, in ``benchmarks/accuracy.py`` and
    ``benchmarks/snn_settings.py``).
    """
    from lava_proprio.training.params import parse_value

    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        return name.strip().replace("-", "_"), parse_value(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None


def add_training_options(p) -> None:
    """The protocol's training settings (shared by ``train`` and ``sweep``)."""
    p.add_argument("--preset", choices=PRESET_CHOICES, default="cpu",
                   help="cpu: the library's default network, trained in minutes on a 2-core CPU (what "
                        "make demo runs); paper: the seed paper's network, loss and schedule (400-400, 1000 "
                        "epochs x 5 repeats). The options below override the preset's (default: cpu)")
    p.add_argument("--epochs", type=int, default=None, help="training epochs (cpu: 40, paper: 1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the split; repeat k uses seed+k (default: 0)")
    p.add_argument("--limit-per-class", type=int, default=None, metavar="K",
                   help="use only the first K trials of each class")
    p.add_argument("--batch-size", type=int, default=None, help="batch size of the SNNs (cpu: 4, paper: 32)")
    p.add_argument("--lr", type=float, default=None, help="Adam learning rate (cpu: 0.01, paper: 0.001)")
    p.add_argument("--lr-schedule", choices=("constant", "cosine"), default=None,
                   help="learning rate per epoch: constant, or cosine decay to ~0 at the last epoch "
                        "(cpu: cosine, paper: constant)")
    p.add_argument("--lstm-lr", type=float, default=None, help="learning rate of the LSTM (default: 0.01)")
    p.add_argument("--lstm-batch-size", type=int, default=None, help="batch size of the LSTM (cpu: 8, paper: 32)")
    p.add_argument("--hidden", type=_sizes, default=None, help="SNN hidden sizes (cpu: 128,128, paper: 400,400)")
    p.add_argument("--weight-norm", action="store_true", default=None,
                   help="lava-dl weight normalisation in the SNN blocks (export writes the effective weights)")
    p.add_argument("--snn", action="append", type=snn_param, default=[], metavar="NAME=VALUE",
                   help="any other SNN parameter (lava_proprio.models.HybridSNN), e.g. --snn rf_period=50 "
                        "--snn cuba_voltage_decay=0.03,0.01,0.01 (one value, or one per CUBA layer); hybrid.NAME=VALUE "
                        "or cuba.NAME=VALUE sets it for one network alone (--snn 'cuba.balance={0: 6}'); "
                        "repeatable")
    p.add_argument("--hold-balance", choices=("default", "on", "off"), default=None,
                   help="keep the SNNs' balanced layer balanced during training (default: on for the hybrid, "
                        "off for cuba; docs/training.md)")
    p.add_argument("--input-gain", type=_gain, default=None, metavar="G",
                   help="scale of the SNNs' first-layer initial weights (default: 3 for the hybrid, 1 for cuba)")
    p.add_argument("--spike-draws", type=int, default=None, metavar="K",
                   help="the SNNs train on K Poisson draws of the training spikes, a fresh one each epoch: the "
                        "stored ones and the readings encoded again with other seeds (cpu: 10, paper: 1)")
    p.add_argument("--lstm-hidden", type=_sizes, default=None, help="LSTM sizes (default: 64,64)")
    p.add_argument("--window-ms", type=int, default=100, help="knn-spike count window (default: 100)")
    p.add_argument("--stride-ms", type=int, default=None, help="knn-spike window stride (default: window)")
    p.add_argument("--step-ms", type=int, default=100, help="accuracy-over-time spacing (default: 100)")
    p.add_argument("--eval-every", type=int, default=None, metavar="N",
                   help="evaluate the test split during training every N epochs and after the last "
                        "(default: the preset's, cpu 5, paper 1); the trained model is the same")
    p.add_argument("--device", default=None, help="torch device (default: cuda if available, else cpu)")
    p.add_argument("--no-resume", action="store_true",
                   help="retrain every repeat instead of continuing from RUN_DIR's checkpoints")
    p.add_argument("--no-accel", action="store_true", help="do not enable lava_proprio.accel's CPU kernels")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def add_executor_options(p) -> None:
    """Where the trainings run: this process or Ray (shared by ``train`` and ``sweep``)."""
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local: one training after another in this process; ray: every training a Ray task, "
                        "on an embedded Ray or the cluster of --ray-address (default: local; docs/scale.md)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="Ray cluster to join: HOST:PORT of its head, or auto for the cluster of this node "
                        "(default: $RAY_ADDRESS, else an embedded Ray)")
    p.add_argument("--cpus-per-task", type=float, default=None, metavar="C",
                   help="CPUs and torch threads of each training (default: 1 on Ray, torch's own count "
                        "locally); runs with the same count give the same results bit for bit")
    p.add_argument("--gpus-per-task", type=float, default=0, metavar="G",
                   help="GPUs of each Ray task, e.g. 1 or 0.5 (default: 0)")


def training_kwargs(args) -> dict:
    """run_protocol's keyword arguments of the options :func:`add_training_options` and
    :func:`add_executor_options` added."""
    return dict(
        preset=args.preset, snn=dict(args.snn), epochs=args.epochs, seed=args.seed, limit_per_class=args.limit_per_class, batch_size=args.batch_size,
        lr=args.lr, lstm_lr=args.lstm_lr, lstm_batch_size=args.lstm_batch_size, hidden=args.hidden, lstm_hidden=args.lstm_hidden,
        window_ms=args.window_ms, stride_ms=args.stride_ms, step_ms=args.step_ms, device=args.device,
        resume=not args.no_resume, progress=not args.quiet, accel=not args.no_accel,
        eval_every=args.eval_every, weight_norm=args.weight_norm, lr_schedule=args.lr_schedule,
        hold_balance=args.hold_balance if args.hold_balance in (None, "default") else args.hold_balance == "on",
        input_gain=args.input_gain, spike_draws=args.spike_draws, executor=args.executor, ray_address=args.ray_address,
        cpus_per_task=args.cpus_per_task, gpus_per_task=args.gpus_per_task,
    )


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "train",
        help="train and compare the classifiers (the paper's Table III protocol)",
        description=(
            "Train the hybrid SNN, its CUBA ablation and the LSTM/kNN baselines on one stratified "
            "80/20 split of DATA, repeated with different seeds; writes checkpoints, results.json, "
            "results.md and figures to RUN_DIR. An interrupted run resumes when started again "
            "with the same arguments."
        ),
    )
    p.add_argument("data", metavar="DATA.h5", help="dataset file (the SNNs and knn-spike need its encoded spikes)")
    p.add_argument("--model", default="all",
                   help="hybrid, cuba, lstm, knn-raw, knn-spike, all, or a comma list (default: all)")
    p.add_argument("--repeats", type=int, default=None,
                   help="trainings per model with seeds S..S+R-1 (cpu: 1, paper: 5)")
    p.add_argument("--out", required=True, metavar="RUN_DIR", help="run directory")
    add_training_options(p)
    add_executor_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from lava_proprio.training import run_protocol
    from lava_proprio.training.protocol import resolve_models

    keys = resolve_models(args.model)  # fails early, before the data are read
    results = run_protocol(args.data, args.out, models=keys, repeats=args.repeats, **training_kwargs(args))
    for key in keys:
        r = results[key]
        print(f"{key:10s} accuracy {100 * r['accuracy_mean']:.1f}% (std {r['accuracy_std']:.3f}, "
              f"{len(r['accuracies'])} repeats)")
    print(f"results written to {args.out}/results.md")
    return 0
