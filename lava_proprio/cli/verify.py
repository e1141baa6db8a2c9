"""``lava-proprio verify model.net RUN_DIR DATA.h5 [--trials K]``."""

from __future__ import annotations

from lava_proprio.atomic import save_figure


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "verify", help="check the Lava graph against the torch model on the test split",
        description="Encode the run's test trials, run them through the torch model and through "
                    "the Lava graph (FileSource -> SpindleEncoder -> network -> Decision), and "
                    "print per-trial class agreement and output spike-count correlation. The last "
                    "line is `agreement: X`.")
    p.add_argument("model", help="model file from `lava-proprio export`")
    p.add_argument("run_dir", metavar="RUN_DIR", help="training run (split.json, torch model)")
    p.add_argument("data", metavar="DATA.h5", help="dataset with the raw trials")
    p.add_argument("--trials", type=int, default=None, help="first K test trials (default: all)")
    p.add_argument("--network", choices=["fused", "netx"], default="fused",
                   help="Lava network implementation to check (default fused)")
    p.add_argument("--repeat", type=int, default=None,
                   help="torch model repeat (default: the exported one)")
    p.add_argument("--pause-ms", type=int, default=None,
                   help="pause between trials (default 50 fused; netx: as long as every state of the "
                        "network takes to decay to 0, since netx's neurons cannot be reset)")
    p.add_argument("--plot", default=None,
                   help="write a PNG: torch vs Lava output spike counts per trial and class")
    p.add_argument("--separate-decision", action="store_true",
                   help="fused network: run the Decision as its own Lava process instead of inside "
                        "the network's (slower on a CPU, same results)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def plot_counts(rep, path) -> None:
    """Scatter of per-class output counts, torch vs Lava, one dot per (trial, class)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = rep.torch_counts.ravel(), rep.lava_counts.ravel()
    fig, ax = plt.subplots(figsize=(4.2, 4.0))
    hi = max(1, int(max(a.max(initial=0), b.max(initial=0))))
    ax.plot([0, hi], [0, hi], color="0.7", lw=1)
    ax.scatter(a, b, s=10, alpha=0.6)
    ax.set_xlabel("torch (SLAYER) output spikes per trial and class")
    ax.set_ylabel("Lava graph output spikes")
    ax.set_title(f"{len(rep.trials)} test trials: agreement {rep.agreement:.3f}, "
                 f"r = {rep.count_correlation:.4f}", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


def run(args) -> int:
    import numpy as np

    from lava_proprio.deploy.verify import verify

    rep = verify(args.model, args.run_dir, args.data, trials=args.trials, network=args.network,
                 repeat=args.repeat, progress=not args.quiet, pause_ms=args.pause_ms,
                 merge_decision=None if args.network == "netx" else not args.separate_decision)
    names = rep.info.class_names

    def nm(k):  # "-": no output spike, no class (as run's table)
        return names[k] if 0 <= k < len(names) else "-"

    for j, i in enumerate(rep.trials):
        same = rep.torch_class[j] == rep.lava_class[j]
        r = rep.correlation[j]
        print(f"trial {i:5d}  label {nm(int(rep.labels[j])):<12s} torch {nm(int(rep.torch_class[j])):<12s} "
              f"lava {nm(int(rep.lava_class[j])):<12s} {'agree' if same else 'DIFFER'}  "
              f"count r={r:.4f}  spikes {int(rep.torch_counts[j].sum())}/{int(rep.lava_counts[j].sum())}")
    for note in rep.notes:
        print(f"note: {note}")
    if rep.encoder_match is not None:
        print(f"batch encoder reproduces the dataset's spikes on {int(rep.encoder_match.sum())}/"
              f"{len(rep.encoder_match)} trials")
    if not np.array_equal(rep.steps_torch, rep.steps_lava):
        print("note: trial lengths differ between torch and Lava on "
              f"{int(np.sum(rep.steps_torch != rep.steps_lava))} trials")
    print(f"torch accuracy {np.mean(rep.torch_class == rep.labels):.3f}, "
          f"lava accuracy {np.mean(rep.lava_class == rep.labels):.3f}")
    print(f"identical output counts on {rep.exact_counts:.3f} of trials; "
          f"count correlation {rep.count_correlation:.4f}")
    if args.plot:
        plot_counts(rep, args.plot)
        print(f"plot: {args.plot}")
    print(f"agreement: {rep.agreement:.4f}")
    return 0
