"""How much class information survives the first SNN layer (docs/training.md).

Not a speed benchmark: it prints the figures behind "Why the hybrid stays at chance on
simulated data". For the demo dataset (``make demo`` writes it) and its split, it builds the
first layer of ``CubaSNN`` and of ``HybridSNN`` (with the RF-IZ input weights scaled by 1, 3
and 10) at lava-dl's random init and reports, for that layer's spikes:

* the mean rate (spikes/step);
* the cross-validated accuracy of a logistic regression on whole-trial spike counts (what an
  SNN decided by its output counts can read without learning phase-specific features) and on
  500 ms window counts (the information that is there at all);
* the test accuracy of a "bag of local features" net: an MLP on 30 ms bins whose outputs are
  averaged over the trial (the ceiling for a network whose memory is ~30 ms and whose
  decision is a trial-long count).

Usage: ``python benchmarks/hybrid_information.py [DATASET [RUN_DIR]]``
(defaults: datasets/ycb10-demo.h5 and runs/demo, both written by ``make demo``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch


def window_counts(spikes: np.ndarray, window: int) -> np.ndarray:
    n, c, t = spikes.shape
    t = t // window * window
    return spikes[:, :, :t].reshape(n, c, t // window, window).sum(-1).reshape(n, -1)


def linear_probe(features: np.ndarray, labels: np.ndarray) -> float:
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import cross_val_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    clf = make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=3000))
    return float(cross_val_score(clf, features, labels, cv=5).mean())


def bag_of_local_features(spikes, labels, train, test, bin_ms=30, epochs=300) -> float:
    n, c, t = spikes.shape
    xb = torch.as_tensor(spikes[:, :, : t // bin_ms * bin_ms].reshape(n, c, -1, bin_ms).sum(-1))
    xb = (xb - xb.mean((0, 2), keepdim=True)) / (xb.std((0, 2), keepdim=True) + 1e-6)
    y = torch.as_tensor(labels)
    torch.manual_seed(0)
    net = torch.nn.Sequential(
        torch.nn.Conv1d(c, 128, 1), torch.nn.ReLU(), torch.nn.Conv1d(128, 128, 1), torch.nn.ReLU(),
        torch.nn.Conv1d(128, int(labels.max()) + 1, 1),
    )
    opt = torch.optim.Adam(net.parameters(), 1e-3, weight_decay=1e-4)
    for _ in range(epochs):
        loss = torch.nn.functional.cross_entropy(net(xb[train]).mean(-1), y[train])
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return float((net(xb[test]).mean(-1).argmax(1) == y[test]).float().mean())


def load_demo(dataset, run_dir):
    """``(spikes float32, labels, train indices, test indices)`` of a demo run, or None
    (after saying so) when ``make demo`` has not written the dataset and split yet."""
    import json

    from lava_proprio.data import read_dataset

    dataset, run_dir = Path(dataset), Path(run_dir)
    if not dataset.is_file() or not (run_dir / "split.json").is_file():
        print(f"skipped: needs {dataset} and {run_dir / 'split.json'} (run `make demo` first)")
        return None
    data = read_dataset(dataset)
    split = json.loads((run_dir / "split.json").read_text())
    return (np.asarray(data.spikes, dtype=np.float32), np.asarray(data.labels),
            np.asarray(split["train"]), np.asarray(split["test"]))


def first_layer_spikes(cls, x, input_scale=1.0, chunk=40) -> np.ndarray:
    torch.manual_seed(0)
    # lava-dl's init with the first layer's weights x input_scale (the model's input_gain)
    model = cls(x.shape[1], 10, hidden=(128, 128), balance={}, input_gain=input_scale)
    with torch.no_grad():
        return np.concatenate(
            [model.blocks[0](torch.as_tensor(x[i : i + chunk])).numpy() for i in range(0, len(x), chunk)]
        )


def main(argv) -> int:
    dataset = Path(argv[0] if argv else "datasets/ycb10-demo.h5")
    run_dir = Path(argv[1] if len(argv) > 1 else "runs/demo")
    demo = load_demo(dataset, run_dir)
    if demo is None:
        return 0
    x, y, train, test = demo
    from lava_proprio.models import CubaSNN, HybridSNN
    from lava_proprio.models.fitting import enable_accel

    enable_accel()
    rows = [("input spikes", x)]
    rows.append(("CUBA layer 0", first_layer_spikes(CubaSNN, x)))
    for scale in (1.0, 3.0, 10.0):
        rows.append((f"RF-IZ layer 0, input x{scale:g}", first_layer_spikes(HybridSNN, x, scale)))
    print(f"{dataset}: {len(y)} trials, {x.shape[1]} inputs, {x.shape[2]} steps")
    print("| features | rate (spikes/step) | LR whole trial | LR 500 ms windows | bag of 30 ms features |")
    print("|---|---|---|---|---|")
    for name, spikes in rows:
        print(
            f"| {name} | {spikes.mean():.3f} | {linear_probe(spikes.sum(-1), y):.3f} | "
            f"{linear_probe(window_counts(spikes, 500), y):.3f} | "
            f"{bag_of_local_features(spikes, y, train, test):.3f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
