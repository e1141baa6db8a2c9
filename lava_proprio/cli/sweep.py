"""``lava-proprio sweep``: a hyperparameter grid search scored on a validation split."""

from __future__ import annotations

from lava_proprio.cli.train import add_executor_options, add_training_options, training_kwargs


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="grid search of training settings, scored on a validation split of the training trials",
        description=(
            "Train one model at every point of a grid of settings on the protocol's training trials less a "
            "stratified validation split, and rank the points by validation accuracy (the test split is "
            "never used). Writes sweep.json, sweep.md and sweep.png to SWEEP_DIR and prints the best "
            "setting as a 'lava-proprio train' command. With --executor ray the points are Ray Tune trials."
        ),
    )
    p.add_argument("data", metavar="DATA.h5", help="dataset file (the SNNs and knn-spike need its encoded spikes)")
    p.add_argument("--grid", required=True,
                   help='settings and their values, e.g. "lr=0.01,0.003 hidden=128,128;400,400" (values '
                        "separated by commas, by semicolons for hidden and lstm_hidden); sweepable: lr, lstm_lr, "
                        "batch_size, lstm_batch_size, epochs, hidden, lstm_hidden, lr_schedule, input_gain, "
                        "hold_balance, weight_norm, window_ms, stride_ms, spike_draws, and snn.NAME for any SNN "
                        "parameter, its values separated by the commas outside brackets, e.g. "
                        '"snn.rf_decay=0.01,0.02 snn.cuba_voltage_decay=0.03,(0.03,0.01,0.01)"')
    p.add_argument("--model", default="hybrid", help="the model to tune (default: hybrid)")
    p.add_argument("--repeats", type=int, default=1,
                   help="seeds per point; a point scores its mean validation accuracy (default: 1)")
    p.add_argument("--val-fraction", type=float, default=0.25,
                   help="share of each class's training trials held out for validation (default: 0.25)")
    p.add_argument("--out", required=True, metavar="SWEEP_DIR", help="sweep directory")
    add_training_options(p)
    add_executor_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from lava_proprio.training.sweep import parse_grid, run_sweep

    grid = parse_grid(args.grid)  # fails early, before the data are read
    result = run_sweep(args.data, args.out, grid, model=args.model, repeats=args.repeats,
                       val_fraction=args.val_fraction, **training_kwargs(args))
    best = result["best"]
    print(f"best of {len(result['points'])} points: validation accuracy {100 * best['val_accuracy']:.1f}%")
    print(best["command"])
    print(f"sweep written to {args.out}/sweep.md")
    return 0
