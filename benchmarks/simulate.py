"""Simulator speed: time per trial, simulated physics steps per second, and the time the
full 10 x 100 dataset would take on this machine (extrapolated unless --trials is given).

    python benchmarks/simulate.py                 # 3 trials per object, extrapolated
    python benchmarks/simulate.py --trials 100    # the full dataset, timed
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from lava_proprio.sim import Protocol, TrialRunner, build_scene, load_object_table, simulate_dataset, simulation_rng


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=3, help="trials per object")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    table = load_object_table()
    # single process: wall and CPU time per trial (compiling excluded), physics steps per second;
    # full=True as simulate_dataset runs them (the whole exploration, put-down and release included)
    runners = {name: TrialRunner(build_scene(obj)) for name, obj in table.items()}
    steps = simulated = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for name, runner in runners.items():
        res = runner.run(simulation_rng(0, name, 0), full=True)
        steps += len(res.t)
        simulated += res.t[-1]
    single, cpu = time.perf_counter() - t0, time.process_time() - c0
    dt = build_scene(None).model.opt.timestep
    print(f"one trial per object, 1 process: {single / len(table):.3f} s/trial wall, "
          f"{cpu / len(table):.3f} s/trial CPU, {steps / cpu:,.0f} steps per CPU second "
          f"(timestep {dt * 1e3:.1f} ms, {simulated / len(table):.1f} s simulated and "
          f"{Protocol().record_s:.0f} s recorded per trial)")
    print(f"CPU-time estimate of 10 x 100 on {args.workers} idle cores: "
          f"{1000 * cpu / len(table) / args.workers:.0f} s (wall time depends on the machine's load)")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        simulate_dataset(Path(tmp) / "bench.h5", trials_per_object=args.trials, seed=0,
                         workers=args.workers, progress=False)
        wall = time.perf_counter() - t0
    n = args.trials * len(table)
    print(f"simulate_dataset {len(table)} x {args.trials} with {args.workers} workers: {wall:.1f} s "
          f"({n / wall:.2f} trials/s)")
    if args.trials < 100:
        print(f"extrapolated 10 x 100: {wall / n * 1000:.0f} s (target <= 600 s)")


if __name__ == "__main__":
    main()
