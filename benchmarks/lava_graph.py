"""Steps per second of the deployment graph in Lava on the CPU, and its real-time factor.

Graph: FileSource -> SpindleEncoder -> network -> Decision under
SimConfig(select_tag='fixed_pt'), with the paper's 8-400-400-10 hybrid SNN
(random weights unless --model names an exported file), for

* the fused network (one process for all layers; the default graph), and
* netx's own per-layer processes (the path to Loihi 2), for comparison,

and the network alone (RingBuffer input) both ways. Compilation and process
start-up are excluded: a short warm-up run precedes the timed one. The last
line is ``realtime_factor: X`` (whole fused graph, steps/s / 1000).

``--axon-delay D`` also times the same network (same weights) with learned-style
axonal delays on both hidden layers, drawn in ``[0, D)`` steps, and prints
``delay_cost: X``: its default graph's rate over the undelayed one's, measured
in the same run.

    .venv/bin/python benchmarks/lava_graph.py [--steps 5000] [--model model.net] [--plot PNG] [--axon-delay 60]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

WARMUP = 100
#: The configuration `lava-proprio run` uses by default (its rate is the last line).
DEFAULT = "whole graph: fused with Decision (3 procs)"


def paper_network(path: Path, n_sensors: int = 4, n_classes: int = 10, hidden=(400, 400),
                  axon_delay: float = 0.0) -> Path:
    """The paper's hybrid SNN, random weights (the same for any ``axon_delay``), exported with metadata."""
    import torch

    from lava_proprio.deploy import export_blocks
    from lava_proprio.models import HybridSNN

    torch.manual_seed(0)
    model = HybridSNN(2 * n_sensors, n_classes, hidden=hidden, weight_scale=2.0, axon_delay=axon_delay)
    return export_blocks(model.blocks, path, class_names=[f"object{k}" for k in range(n_classes)],
                         channel_names=[f"sensor{c}" for c in range(n_sensors)],
                         model_class="HybridSNN")


def bench_dataset(path: Path, n_sensors: int, seconds: float, n_trials: int = 3) -> Path:
    """Raw trials (smooth random readings at 350 Hz) long enough for the timed run."""
    from lava_proprio.data import write_dataset

    fs = 350.0
    samples = int(seconds * fs / n_trials) + 10
    rng = np.random.default_rng(0)
    t = np.arange(samples) / fs
    raw = np.stack([
        np.stack([0.5 + 0.4 * np.sin(2 * np.pi * (0.3 + 0.2 * c) * t + rng.uniform(0, 6))
                  for c in range(n_sensors)]) for _ in range(n_trials)]).astype(np.float32)
    write_dataset(path, raw, np.arange(n_trials) % 2, fs, ["object0", "object1"],
                  calibration=np.tile([0.0, 1.0], (n_sensors, 1)))
    return path


def timed(run_warm, run_timed, n: int) -> float:
    run_warm()
    t0 = time.perf_counter()
    run_timed()
    return n / (time.perf_counter() - t0)


def graph_rate(model: Path, data: Path, network: str, steps: int, merge: bool = False) -> float:
    from lava.magma.core.run_conditions import RunSteps
    from lava_proprio.run_config import SimConfig

    from lava_proprio.deploy.graph import build_graph

    g = build_graph(model, f"file:{data}", network=network, pause_ms=0, merge_decision=merge)
    cfg = SimConfig(select_tag="fixed_pt")
    g._started = True  # stop() even if the first run fails
    try:
        return timed(lambda: g.decision.run(condition=RunSteps(num_steps=WARMUP), run_cfg=cfg),
                     lambda: g.decision.run(condition=RunSteps(num_steps=steps), run_cfg=cfg), steps)
    finally:
        g.stop()


def network_rate(model: Path, network: str, steps: int) -> float:
    from lava.magma.core.run_conditions import RunSteps
    from lava_proprio.run_config import SimConfig
    from lava.proc.io.sink import RingBuffer as Sink
    from lava.proc.io.source import RingBuffer as Source

    from lava_proprio.deploy import load_layers
    from lava_proprio.deploy.netx import load_network
    from lava_proprio.deploy.fused_network import FusedNetwork
    from lava_proprio.sensors.graph import stop_graph

    layers = load_layers(model)
    net = FusedNetwork(layers) if network == "fused" else load_network(model)
    x = np.random.default_rng(0).random((layers[0].n_in, WARMUP + steps)) < 0.05
    src = Source(data=x.astype(np.int8))
    sink = Sink(shape=net.out.shape, buffer=WARMUP + steps)
    src.s_out.connect(net.inp)
    net.out.connect(sink.a_in)
    cfg = SimConfig(select_tag="fixed_pt")
    try:
        return timed(lambda: src.run(condition=RunSteps(num_steps=WARMUP), run_cfg=cfg),
                     lambda: src.run(condition=RunSteps(num_steps=steps), run_cfg=cfg), steps)
    finally:
        stop_graph(src)


def numpy_rate(model: Path, steps: int) -> float:
    from lava_proprio.deploy import FixedPointNetwork, load_layers

    net = FixedPointNetwork(load_layers(model))
    x = np.random.default_rng(0).random((net.n_inputs, steps)) < 0.05
    net.run(x[:, :WARMUP])  # numba compiles (or loads its cache) here
    t0 = time.perf_counter()
    net.run(x)
    return steps / (time.perf_counter() - t0)


def plot(rates: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.2))
    names = list(rates)
    ax.barh(names, [rates[k] for k in names], color=["C0" if "fused" in k else "C1" for k in names])
    ax.axvline(1000, color="k", ls="--", lw=1)
    ax.text(1000, -0.6, " 1 kHz (real time)", va="bottom", fontsize=8)
    ax.set_xlabel("Lava steps per second (fixed_pt, CPU)")
    ax.invert_yaxis()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=5000, help="timed steps per configuration")
    ap.add_argument("--model", default=None, help="exported model (default: random paper network)")
    ap.add_argument("--plot", default=None, help="write a bar chart PNG here")
    ap.add_argument("--skip-netx", action="store_true", help="only the fused network")
    ap.add_argument("--axon-delay", type=float, default=0.0,
                    help="also time the random paper network with axonal delays drawn in [0, D) steps")
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs per configuration, interleaved; the best is reported (the machine "
                         "is shared: the best run is the one least disturbed)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        model = Path(args.model) if args.model else paper_network(tmp / "paper.net")
        from lava_proprio.deploy import load_layers, read_model_info

        info = read_model_info(model)
        shape = "-".join([str(info.n_inputs)] + [str(L.n_out) for L in load_layers(model)])
        data = bench_dataset(tmp / "bench.h5", info.n_sensors, (WARMUP + args.steps) / 1000 + 1)
        print(f"network {shape} ({'/'.join(info.layer_kinds)}), {args.steps} timed steps "
              f"after {WARMUP} warm-up steps", flush=True)
        configs = {
            "numpy FixedPointNetwork (no Lava)": lambda: numpy_rate(model, min(args.steps, 2000)),
            "network alone: fused": lambda: network_rate(model, "fused", args.steps),
        }
        if not args.skip_netx:
            configs["network alone: netx processes"] = lambda: network_rate(model, "netx", args.steps)
            configs["whole graph: netx processes"] = lambda: graph_rate(model, data, "netx", args.steps)
        configs["whole graph: fused + Decision (4 procs)"] = lambda: graph_rate(
            model, data, "fused", args.steps, merge=False)
        configs[DEFAULT] = lambda: graph_rate(model, data, "fused", args.steps, merge=True)
        delayed_key = None
        if args.axon_delay > 0:
            if args.model:
                ap.error("--axon-delay times the random paper network: leave out --model")
            delayed = paper_network(tmp / "delayed.net", axon_delay=args.axon_delay)
            configs[f"numpy FixedPointNetwork, delays < {args.axon_delay:g}"] = lambda: numpy_rate(
                delayed, min(args.steps, 2000))
            delayed_key = f"{DEFAULT}, delays < {args.axon_delay:g}"
            configs[delayed_key] = lambda: graph_rate(delayed, data, "fused", args.steps, merge=True)
        runs = {k: [] for k in configs}
        for r in range(max(1, args.repeats)):
            for k, f in configs.items():
                runs[k].append(f())
        rates = {k: max(v) for k, v in runs.items()}
        spread = {k: (min(v), float(np.median(v))) for k, v in runs.items()}
        for k, v in rates.items():
            print(f"{k:44s} {v:6.0f} steps/s best (x{v / 1000:.2f} real time); "
                  f"median {spread[k][1]:.0f}, worst {spread[k][0]:.0f}", flush=True)
        if args.plot:
            plot({k: v for k, v in rates.items() if not k.startswith("numpy")}, Path(args.plot))
            print(f"plot: {args.plot}")
    if delayed_key:
        print(f"delay_cost: {rates[delayed_key] / rates[DEFAULT]:.3f}")
    print(f"realtime_factor: {rates[DEFAULT] / 1000:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
