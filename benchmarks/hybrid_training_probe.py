"""Train an SNN on the demo dataset with one start/optimiser variant and show each layer's state.

Not a speed benchmark: it reproduces the training runs of docs/training.md ("Why the hybrid
stays at chance on simulated data"). After training it prints, on 24 test trials, each layer's
mean rate, the trial-to-trial std of a neuron's rate, the fraction of silent neurons, and the
output rates of the first trials, so a collapse (a silent hidden layer, outputs that no longer
depend on the trial) is visible.

Usage (defaults reproduce the demo's SNN setting; ``make demo`` writes the dataset and split)::

    python benchmarks/hybrid_training_probe.py [--dataset D] [--run-dir R] [--model hybrid|cuba]
        [--balance L:G[,L:G]|none] [--input-gain G] [--hold-balance default|on|off] [--seed S]
        [--lr LR] [--lr-schedule constant|cosine] [--epochs E] [--batch-size B] [--hidden H0,H1]
        [--cuba-grad TAU,SCALE] [--freeze-first]

``--balance``, ``--input-gain`` and ``--hold-balance`` set the model's ``balance``, ``input_gain``
and ``hold_balance`` (defaults: the library's); ``--input-gain 1 --hold-balance off`` gives the
hybrid start that stayed at chance (docs/training.md).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch
# the sibling script holds the demo-data loader; a script's own
# directory is on sys.path, so this works from any working directory
from hybrid_information import load_demo


def main(argv) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dataset", default="datasets/ycb10-demo.h5")
    p.add_argument("--run-dir", default="runs/demo")
    p.add_argument("--model", choices=("hybrid", "cuba"), default="hybrid")
    p.add_argument("--input-gain", default="default", help="the model's input_gain (first-layer weight scale)")
    p.add_argument("--hold-balance", choices=("default", "on", "off"), default="default",
                   help="the model's hold_balance (default: the library's, on for the hybrid, off for CUBA)")
    p.add_argument("--balance", default="default", help="the model's balance, LAYER:GAIN[,LAYER:GAIN]; 'none' for {}")
    p.add_argument("--seed", type=int, default=0, help="torch seed of the initial weights")
    p.add_argument("--lr", type=float, default=0.01)
    p.add_argument("--epochs", type=int, default=12)
    p.add_argument("--lr-schedule", choices=("constant", "cosine"), default="constant")
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument("--hidden", default="128,128")
    p.add_argument("--cuba-grad", default="", help="TAU,SCALE surrogate for the CUBA layers")
    p.add_argument("--freeze-first", action="store_true", help="do not train the first layer")
    a = p.parse_args(argv)
    demo = load_demo(a.dataset, a.run_dir)
    if demo is None:
        return 0
    x, y, train, test = demo

    import lava_proprio.models.snn as snn
    from lava_proprio.models import CubaSNN, HybridSNN

    if a.cuba_grad:
        tau, scale = (float(v) for v in a.cuba_grad.split(","))
        snn.CUBA_GRAD.update(tau_grad=tau, scale_grad=scale)  # read by the constructor
    torch.manual_seed(a.seed)
    cls = HybridSNN if a.model == "hybrid" else CubaSNN
    gain = a.input_gain if a.input_gain == "default" else float(a.input_gain)
    balance = a.balance if a.balance == "default" else (
        {} if a.balance == "none" else {int(k): float(v) for k, v in (kv.split(":") for kv in a.balance.split(","))})
    hold = a.hold_balance if a.hold_balance == "default" else a.hold_balance == "on"
    model = cls(x.shape[1], int(y.max()) + 1, hidden=tuple(int(h) for h in a.hidden.split(",")),
                balance=balance, input_gain=gain, hold_balance=hold)
    if a.freeze_first:
        for w in model.blocks[0].parameters():
            w.requires_grad_(False)
    t0 = time.perf_counter()
    model.fit(x[train], y[train], epochs=a.epochs, lr=a.lr, batch_size=a.batch_size,
              eval_data=(x[test], y[test]), progress=False, lr_schedule=a.lr_schedule)
    print(f"settings: {vars(a)}; trained in {time.perf_counter() - t0:.1f} s")
    print("| epoch | train loss/trial | train accuracy | test accuracy |")
    print("|---|---|---|---|")
    for r in model.history_:
        print(f"| {r['epoch']} | {r['train_loss']:.3f} | {r['train_accuracy']:.3f} | {r['eval_accuracy']:.3f} |")
    model.eval()
    with torch.no_grad():
        h = torch.as_tensor(x[test][:24])
        print("| layer | mean rate | trial std of a neuron's rate | silent neurons |")
        print("|---|---|---|---|")
        for i, block in enumerate(model.blocks):
            h = block(h)
            rate = h.mean(-1).numpy()  # (trials, neurons)
            print(f"| {i} | {rate.mean():.3f} | {rate.std(0).mean():.4f} | {(rate.sum(0) == 0).mean():.2f} |")
        np.set_printoptions(precision=3, suppress=True, linewidth=150)
        print("output rates, first 4 test trials (rows) x classes:")
        print(h.mean(-1).numpy()[:4])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
