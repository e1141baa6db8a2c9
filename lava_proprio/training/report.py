"""results.md and figures of a run directory, rebuilt from what the run saved.

``write_report(run_dir)`` re-summarises every ``<model>/repeat_<k>/eval.json``
(so results.json always agrees with the per-repeat files), then writes
``results.md`` (laid out like the paper's Table III, with the paper's own
numbers in a separate column) and the PNGs:

- ``accuracy_over_time.png``: every model's mean accuracy (and spread over
  repeats) every 100 ms, like the paper's Fig. 7;
- ``confusion_<model>.png``: confusion matrix summed over repeats;
- ``training_curves.png``: loss and accuracy per epoch of the torch models.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lava_proprio.atomic import save_figure, write_text
from lava_proprio.training.run_dir import RunDir, read_json

#: Table III of the paper (its own recorded dataset): mean accuracy and std.
PAPER_TABLE_III = {
    "hybrid": ("Proposed SNN (hybrid)", 0.793, 0.002),
    "cuba": ("SNN (CUBA)", 0.702, 0.006),
    "lstm": ("LSTM (Raw)", 0.585, 0.056),
    "knn-raw": ("kNN (Raw)", 0.4175, 0.047),
    "knn-spike": ("kNN (Spike)", 0.6765, 0.028),
}
ORDER = tuple(PAPER_TABLE_III)
COLOURS = {"hybrid": "tab:green", "cuba": "tab:blue", "lstm": "tab:orange",
           "knn-raw": "tab:red", "knn-spike": "tab:purple"}


def collect(run_dir) -> dict:
    """results.json's dict, re-summarised from the per-repeat eval.json files."""
    run = RunDir(run_dir)
    results = run.read_results()
    keys = [k for k in results.get("model_keys", []) if k in PAPER_TABLE_III]
    for key in keys:
        evals = [read_json(run.eval_path(key, k)) for k in run.evaluated_repeats(key)]
        if evals:
            results[key] = summarize(evals)
    results["model_keys"] = [k for k in ORDER if k in keys]
    return results


def _pct(v: float) -> str:
    return f"{100 * v:.1f}%"


def _schedule_note(settings: dict) -> str:
    schedule = settings.get("lr_schedule", "constant")
    return "" if schedule == "constant" else f" ({schedule} decay)"


def _preset_note(settings: dict) -> str:
    return f", preset {settings['preset']}" if settings.get("preset") else ""


def _lstm_batch_note(results: dict) -> str:
    s = results.get("settings", {})
    lstm_batch = s.get("lstm_batch_size")
    if "lstm" not in results.get("model_keys", []) or lstm_batch in (None, s.get("batch_size")):
        return ""
    return f" (the LSTM's {lstm_batch})"


def results_markdown(results: dict) -> str:
    s = results.get("settings", {})
    lines = [
        "# Object classification accuracy (Table III layout)",
        "",
        f"Dataset `{results.get('dataset')}`: {results.get('n_train')} training and "
        f"{results.get('n_test')} test trials (one stratified split, seed {results.get('split_seed')}), "
        f"{len(results.get('label_names', []))} classes, {len(results.get('channel_names', []))} sensors. "
        f"{s.get('epochs')} epochs, {s.get('repeats')} repeats, batch {s.get('batch_size')}{_lstm_batch_note(results)}, "
        f"lr {s.get('lr')}{_schedule_note(s)}, SNN hidden {(s.get('snn') or {}).get('hidden', s.get('hidden'))}"
        f"{_preset_note(s)}, device {s.get('device')}.",
        "",
        "| Model | This run: accuracy (std) | Repeats | Paper, on its own recorded data: accuracy (std) |",
        "|---|---|---|---|",
    ]
    for key in ORDER:
        name, p_mean, p_std = PAPER_TABLE_III[key]
        if key in results.get("model_keys", []):
            r = results[key]
            ours = f"{_pct(r['accuracy_mean'])} ({r['accuracy_std']:.3f})"
            reps = str(len(r["accuracies"]))
        else:
            ours, reps = "not run", "-"
        lines.append(f"| {name} | {ours} | {reps} | {100 * p_mean:.4g}% ({p_std:.3f}) |")
    other = results.get("other_settings") or {}
    if other:
        lines += ["", "Kept from an earlier run of this directory, trained with other settings than the line above "
                  "(its recipe -> this run's): " + "; ".join(
                      f"{PAPER_TABLE_III[k][0]} ({', '.join(v)})" for k, v in other.items() if k in PAPER_TABLE_III)
                  + "."]
    lines += [
        "",
        "The paper's column is copied from its Table III (its QB SoftHand recordings, 10 YCB objects, "
        "100 trials each); it is not comparable trial for trial with this run's dataset.",
        "",
        "## Accuracy over time (early-stage classification, mean over repeats)",
        "",
    ]
    keys = results.get("model_keys", [])
    if keys:
        grid = sorted({t for k in keys for t in results[k]["accuracy_over_time"]["t_ms"]})
        show = [t for t in grid if t % 1000 == 0 or t == grid[-1]] or grid
        lines.append("| t (ms) | " + " | ".join(PAPER_TABLE_III[k][0] for k in keys) + " |")
        lines.append("|---" * (len(keys) + 1) + "|")
        for t in show:
            row = []
            for k in keys:
                a = results[k]["accuracy_over_time"]
                row.append(_pct(a["mean"][a["t_ms"].index(t)]) if t in a["t_ms"] else "")
            lines.append(f"| {t} | " + " | ".join(row) + " |")
        lines += ["", "Figures: `accuracy_over_time.png`, `training_curves.png`, "
                  + ", ".join(f"`confusion_{k}.png`" for k in keys) + "."]
    return "\n".join(lines) + "\n"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_accuracy_over_time(results: dict, path) -> Path:
    return save_figure(accuracy_over_time_figure(results), path, dpi=120)


def accuracy_over_time_figure(results: dict):
    """Mean test accuracy (band: std over repeats) against time, per model, and the chance level."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.5, 4))
    for key in results["model_keys"]:
        a = results[key]["accuracy_over_time"]
        t = np.asarray(a["t_ms"]) / 1000.0
        m, sd = np.asarray(a["mean"]), np.asarray(a.get("std", np.zeros_like(a["mean"])))
        ax.plot(t, m, label=PAPER_TABLE_III[key][0], color=COLOURS[key])
        ax.fill_between(t, m - sd, m + sd, color=COLOURS[key], alpha=0.2, linewidth=0)
    n = len(results.get("label_names", [])) or 1
    # drawn over the models' lines and bands: a model at chance must not hide it
    ax.axhline(1.0 / n, color="black", linestyle="--", linewidth=1.0, zorder=5, label="chance")
    ax.set_xlabel("time since trial start (s)")
    ax.set_ylabel("test accuracy")
    ax.set_ylim(-0.02, 1.02)  # a model at 0 or 1 stays in sight
    ax.set_title("Accuracy over time")
    # beside the axes: inside, it hid the early seconds, where the models differ most
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig


def plot_confusion(results: dict, key: str, path) -> Path:
    return save_figure(confusion_figure(results, key), path, dpi=120)


def confusion_figure(results: dict, key: str):
    """A model's confusion matrix over its repeats, rows normalised; a column for undecided trials."""
    plt = _plt()
    conf = np.asarray(results[key]["confusion"], dtype=float)
    names = results.get("label_names") or [str(i) for i in range(len(conf))]
    predicted = list(names)
    undecided = np.asarray(results[key].get("undecided") or np.zeros(len(conf)), dtype=float)
    if undecided.any():  # trials without a decision get a column of their own (rows stay whole)
        conf = np.column_stack([conf, undecided])
        predicted.append("no decision")
    norm = conf / np.maximum(conf.sum(axis=1, keepdims=True), 1)
    # wide enough for the title, whatever the number of classes
    fig, ax = plt.subplots(figsize=(max(3.4, 1.2 + 0.5 * len(predicted)), 1.3 + 0.5 * len(names)))
    im = ax.imshow(norm, vmin=0, vmax=1, cmap="Blues")
    ax.set_xticks(range(len(predicted)), predicted, rotation=60, ha="right", fontsize=7)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(f"{PAPER_TABLE_III[key][0]}\n(sum over repeats)", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    return fig


def plot_training_curves(run_dir, results: dict, path) -> Path | None:
    fig = training_curves_figure(run_dir, results)
    return None if fig is None else save_figure(fig, path, dpi=120)


def training_curves_figure(run_dir, results: dict):
    """Training loss and train/test accuracy per epoch of every torch model's repeats (None: no histories)."""
    from matplotlib.ticker import MaxNLocator

    run = RunDir(run_dir)
    curves = {}
    for key in results["model_keys"]:
        hs = [read_json(run.history_path(key, k)) for k in run.evaluated_repeats(key)
              if run.history_path(key, k).is_file()]
        hs = [h for h in hs if h]
        if hs:
            curves[key] = hs
    if not curves:
        return None
    plt = _plt()
    fig, (ax_l, ax_a) = plt.subplots(1, 2, figsize=(10, 4))
    for key, hs in curves.items():
        for i, h in enumerate(hs):
            ep = [r["epoch"] + 1 for r in h]
            lab = PAPER_TABLE_III[key][0] if i == 0 else None
            ax_l.plot(ep, [r["train_loss"] for r in h], color=COLOURS[key], alpha=0.7, label=lab)
            ax_a.plot(ep, [r["train_accuracy"] for r in h], color=COLOURS[key], alpha=0.7,
                      linestyle="--")
            ev = [(r["epoch"] + 1, r["eval_accuracy"]) for r in h if "eval_accuracy" in r]
            if ev:
                # markers: an evaluation every few epochs may leave a single point
                ax_a.plot(*zip(*ev), color=COLOURS[key], alpha=0.9, label=lab, marker="o", markersize=3)
    ax_l.set_xlabel("epoch")
    ax_l.set_ylabel("training loss per trial")
    ax_l.set_yscale("log")
    ax_l.legend(fontsize=8)
    ax_a.set_xlabel("epoch")
    ax_a.set_ylabel("accuracy (dashed: train, solid: test)")
    ax_a.set_ylim(0, 1)
    for ax in (ax_l, ax_a):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # epochs are whole
    fig.tight_layout()
    return fig


def write_report(run_dir) -> list[Path]:
    """Rebuild results.json's summaries, results.md and the PNGs; returns the files written."""
    run = RunDir(run_dir)
    results = collect(run)
    run.write_results(results)
    md = run.results_md_path
    write_text(md, results_markdown(results))
    written = [run.results_path, md]
    if results["model_keys"]:
        written.append(plot_accuracy_over_time(results, run.figure_path("accuracy_over_time")))
        for key in results["model_keys"]:
            written.append(plot_confusion(results, key, run.figure_path(f"confusion_{key}")))
        curves = plot_training_curves(run, results, run.figure_path("training_curves"))
        if curves is not None:
            written.append(curves)
    return written


def summarize(evals: list[dict]) -> dict:
    """Mean/std over repeats (population std, ddof=0)."""
    acc = np.array([e["accuracy"] for e in evals], dtype=float)
    aot = np.array([e["accuracy_over_time"] for e in evals], dtype=float)
    conf = np.sum([np.asarray(e["confusion"]) for e in evals], axis=0)
    # eval.json files written before "undecided" was recorded count as none undecided
    undecided = np.sum([np.asarray(e.get("undecided") or np.zeros(len(conf), int)) for e in evals], axis=0)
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
        "undecided": [int(v) for v in undecided],
        "repeats": len(evals),
        # the settings the repeats were trained from (training_recipe, less the per-repeat seed);
        # None when they were written before recipes or differ
        "recipe": _shared_recipe(evals),
    }


def _shared_recipe(evals: list[dict]) -> dict | None:
    recipes = [{k: v for k, v in (e.get("recipe") or {}).items() if k != "seed"} for e in evals]
    if not all(e.get("recipe") for e in evals) or any(r != recipes[0] for r in recipes):
        return None
    return recipes[0]
