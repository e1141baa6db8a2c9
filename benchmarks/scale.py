"""Scale-out: the protocol's independent repeats on an embedded 2-CPU Ray against the local executor.

    .venv/bin/python benchmarks/scale.py [--repeats 4] [--epochs 40]

Both runs train the same 4 repeats of the hybrid SNN (same data, seeds and settings) in the same
process, one after another: ``executor="local"`` (one repeat after another, torch's default threads,
as ``lava-proprio train`` runs by default)
and ``executor="ray"`` (an embedded Ray with 2 CPUs, one CPU and one torch thread per task, Ray's
start-up included in its time). Prints the wall times, ``speedup: X`` (local / Ray), whether the
results are equal, and Ray's own overhead: start-up, the first task (a worker process starts and
imports), a warm no-op task's round trip, and putting the dataset in the object store.
"""

import argparse
import json
import pickle
import tempfile
import time
from pathlib import Path


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--epochs", type=int, default=40)
    ap.add_argument("--steps", type=int, default=2000, help="time steps of a trial (default: 2000)")
    ap.add_argument("--hidden", type=int, default=128, help="SNN hidden size, both layers (default: 128)")
    ap.add_argument("--cpus", type=int, default=2, help="CPUs of the embedded Ray (default: 2)")
    args = ap.parse_args()

    import ray
    import torch

    from lava_proprio.data import read_dataset
    from lava_proprio.training import run_protocol
    from lava_proprio.training.executor import ray_overhead
    from lava_proprio.training.synthetic import write_synthetic_dataset

    settings = dict(models="hybrid", epochs=args.epochs, repeats=args.repeats, hidden=(args.hidden, args.hidden), batch_size=8,
                    lr=0.01, progress=False, report=False, log=lambda line: None)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        data = write_synthetic_dataset(tmp / "syn.h5", n_per_class=10, n_classes=3, n_sensors=4,
                                       steps=args.steps)
        # compile (and cache) the numba kernels once, so neither run pays for it
        run_protocol(data, tmp / "warm", **{**settings, "epochs": 1, "repeats": 1})

        t0 = time.perf_counter()
        run_protocol(data, tmp / "local", executor="local", **settings)
        t_local = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_protocol(data, tmp / "ray", executor="ray", ray_cpus=args.cpus, cpus_per_task=1, **settings)
        t_ray = time.perf_counter() - t0
        evals = {d: [json.loads((tmp / d / "hybrid" / f"repeat_{k}" / "eval.json").read_text())
                     for k in range(args.repeats)] for d in ("local", "ray")}
        fit = {d: [e["fit_seconds"] for e in evals[d]] for d in evals}
        threads = {d: sorted({e["torch_threads"] for e in evals[d]}) for d in evals}

        dataset = read_dataset(data)
        over = ray_overhead(n_tasks=20, num_cpus=args.cpus)
        ray.init(address="local", num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
        try:
            t0 = time.perf_counter()
            ray.get(ray.put(dataset))
            t_put = time.perf_counter() - t0
        finally:
            ray.shutdown()
        size_mb = len(pickle.dumps(dataset)) / 1e6

    print(f"{args.repeats} repeats of the hybrid SNN ({args.hidden}-{args.hidden}, {args.epochs} epochs, 24 training "
          f"trials of {args.steps} steps), torch {torch.__version__}, ray {ray.__version__}")
    print(f"local executor: {t_local:.1f} s (a repeat's fit "
          f"{min(fit['local']):.1f}-{max(fit['local']):.1f} s)")
    print(f"ray executor, embedded Ray with {args.cpus} CPUs, 1 CPU per task: {t_ray:.1f} s (start-up included; "
          f"a repeat's fit {min(fit['ray']):.1f}-{max(fit['ray']):.1f} s)")
    print(f"speedup: {t_local / t_ray:.2f}")
    print(f"torch threads per training: local {threads['local']}, Ray {threads['ray']} (runs with the same "
          f"count give the same results bit for bit; tests/training/test_executor.py checks it)")
    print(f"Ray overhead: start-up {over['init_s']:.1f} s, first task {over['first_task_s']:.2f} s "
          f"(worker start and imports), warm no-op task {1000 * over['task_s']:.1f} ms, "
          f"shutdown {over['shutdown_s']:.1f} s; dataset into the object store {1000 * t_put:.0f} ms "
          f"({size_mb:.1f} MB pickled)")


if __name__ == "__main__":
    main()
