"""Spindle encoder benchmark (issue 2).

1. The paper-sized workload: 1000 trials x 4 sensors x 6 s at 350 Hz ->
   1000 x 8 x 6000 spikes with ``encode`` (target: under 20 s).
2. The same equations as a plain per-spindle Python loop (the kernel's own
   source, uncompiled, on Python floats) on a slice of that workload; the
   ratio of spindle-steps per second is printed last as ``speedup: X``
   (target: >= 50).
3. The Lava ``SpindleEncoder`` for 4 sensors in a source -> encoder -> sink
   graph under ``SimConfig(select_tag='fixed_pt')``: steps per second
   (target: >= 2000), next to a source -> sink graph without the encoder.
4. Population coding: the workload of 1 at N = 4 spindles per sensor
   (``--population-spread`` pps; conditioning and fibre units shared by a
   sensor's spindles) against N = 1, timed in the same run, printed as
   ``population_cost: X`` (target: <= 3), and the Lava encoder at 4 sensors x
   N = 4 (target: >= 1000 steps/s).
5. Training draws: ``encode_draws`` of ``--draws`` seeds (one integration,
   one Poisson pass per seed) against one ``encode`` per seed, on the demo's
   training split (``--draws-trials`` trials at N = ``--population``),
   printed as ``draws_speedup: X``; the draws are checked to be identical.

Run: ``.venv/bin/python benchmarks/encoder.py`` (``--help`` for sizes).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

# Lava fixes the multiprocessing start method on first import: import it first.
import lava.magma.runtime.message_infrastructure.multiprocessing  # noqa: F401,E402

from lava_proprio.encoding import SpindleParams, encode, encode_draws, kernel  # noqa: E402
from lava_proprio.encoding.conditioning import calibrate, calibration_from_data, resample  # noqa: E402
from lava_proprio.encoding.demo import grasp_profile  # noqa: E402


def workload(n_trials: int, seconds: float, fs: float) -> np.ndarray:
    return np.stack([grasp_profile(duration_s=seconds, fs=fs, n_sensors=4, seed=s)
                     for s in range(n_trials)])


def bench_encode(raw: np.ndarray, fs: float, **population) -> tuple:
    encode(raw[:1, :, :200], fs, **population)  # compile (or load the numba cache) outside the timing
    t0, c0 = time.perf_counter(), time.process_time()
    spikes = encode(raw, fs, seed=0, **population)
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    spindle_steps = raw.shape[0] * raw.shape[1] * spikes.shape[2]
    return spikes, elapsed, cpu, spindle_steps / elapsed


def bench_python_loop(raw: np.ndarray, fs: float, n_spindles: int, n_steps: int) -> float:
    """Spindle-steps/s of the kernel's source run by the interpreter on Python floats."""
    params = SpindleParams()
    cal = calibration_from_data(raw)
    grid, _ = resample(raw[:1], fs)
    length, _ = calibrate(grid[0, :n_spindles, :n_steps], cal[:n_spindles, 0:1],
                          cal[:n_spindles, 1:2], params.length_range)
    gd = np.full((n_spindles, 1), 70.0)
    gs = np.full((n_spindles, 1), 70.0)
    state = kernel.steady_state(length[:, 0], gd, gs, params)
    args = kernel.kernel_args(params)
    alpha = kernel.filter_alpha(params, 1e-3)

    def as_objects(a):  # element access then yields Python floats, not numpy scalars
        return np.array(a.tolist(), dtype=object)

    state_py = kernel.KernelState(as_objects(state.filt), as_objects(state.act), as_objects(state.fibre))
    args_py = (as_objects(args[0]),) + args[1:]
    ia_py = np.empty((n_spindles, 1, n_steps), dtype=object)
    ii_py = np.empty_like(ia_py)
    t0 = time.perf_counter()
    kernel.run(as_objects(length), as_objects(gd), as_objects(gs), kernel.SINGLE, state_py, args_py, 1e-3,
               alpha, ia_py, ii_py, kernel=kernel.integrate_python)
    elapsed = time.perf_counter() - t0
    # the loop computes what the compiled kernel computes
    ia = np.empty(ia_py.shape)
    ii = np.empty(ia_py.shape)
    kernel.run(length, gd, gs, kernel.SINGLE, state.copy(), args, 1e-3, alpha, ia, ii)
    assert np.allclose(ia_py.astype(float), ia, rtol=1e-9, atol=1e-9)
    return n_spindles * n_steps / elapsed


def bench_lava(n_steps: int, tag: str, repeats: int, **population) -> tuple:
    """Best steps/s of ``repeats`` interleaved runs, with and without the encoder."""
    from lava.magma.core.run_conditions import RunSteps
    from lava_proprio.run_config import SimConfig
    from lava.proc.io.sink import RingBuffer as Sink
    from lava.proc.io.source import RingBuffer as Source

    from lava_proprio.encoding import SpindleEncoder

    fs = 1000.0
    raw = np.round(workload(1, n_steps / 1000.0 + 0.1, fs)[0])
    cal = np.stack([raw.min(axis=1), raw.max(axis=1)], axis=1)
    best = {False: 0.0, True: 0.0}
    fired = None
    for _ in range(repeats):
        for with_encoder in (False, True):
            source = Source(data=raw.astype(np.int32))
            if with_encoder:
                encoder = SpindleEncoder(calibration=cal, **population)
                sink = Sink(shape=encoder.s_out.shape, buffer=n_steps)
                source.s_out.connect(encoder.a_in)
                encoder.s_out.connect(sink.a_in)
            else:
                sink = Sink(shape=(4,), buffer=n_steps)
                source.s_out.connect(sink.a_in)
            cfg = SimConfig(select_tag=tag)
            try:
                sink.run(condition=RunSteps(num_steps=20), run_cfg=cfg)  # start-up, not timed
                t0 = time.perf_counter()
                sink.run(condition=RunSteps(num_steps=n_steps), run_cfg=cfg)
                best[with_encoder] = max(best[with_encoder], n_steps / (time.perf_counter() - t0))
                if with_encoder:
                    fired = int(sink.data.get().sum())
            finally:
                sink.stop()
    return best[True], best[False], fired


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--fs", type=float, default=350.0)
    parser.add_argument("--slice-spindles", type=int, default=4)
    parser.add_argument("--slice-steps", type=int, default=500)
    parser.add_argument("--lava-steps", type=int, default=5000)
    parser.add_argument("--lava-tag", default="fixed_pt")
    parser.add_argument("--lava-repeats", type=int, default=3)
    parser.add_argument("--population", type=int, default=4, help="spindles per sensor of case 4")
    parser.add_argument("--population-spread", type=float, default=20.0, help="gamma_spread (pps) of case 4")
    parser.add_argument("--draws", type=int, default=9, help="seeds of case 5 (the cpu preset draws 9)")
    parser.add_argument("--draws-trials", type=int, default=160, help="trials of case 5 (the demo's training split)")
    parser.add_argument("--skip", nargs="*", default=[], choices=["python", "lava", "population", "draws"],
                        help="cases to leave out")
    args = parser.parse_args()
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"machine: {platform.processor() or platform.machine()}, {cpus} CPUs, "
          f"python {platform.python_version()}, numpy {np.__version__}")

    raw = workload(args.trials, args.seconds, args.fs)
    spikes, elapsed, cpu, rate = bench_encode(raw, args.fs)
    print(f"encode: {args.trials} trials x 4 sensors x {args.seconds:g} s at {args.fs:g} Hz -> "
          f"spikes {spikes.shape} in {elapsed:.2f} s, {cpu:.2f} CPU-s ({rate / 1e6:.2f} M "
          f"spindle-steps/s, mean rate {spikes.mean() * 1000:.1f} Hz; target < 20 s)")
    del spikes

    if "python" not in args.skip:
        py_rate = bench_python_loop(raw, args.fs, args.slice_spindles, args.slice_steps)
        print(f"python loop (same equations, {args.slice_spindles} spindles x {args.slice_steps} steps): "
              f"{py_rate:.0f} spindle-steps/s")

    if "lava" not in args.skip:
        lava_rate, bare_rate, fired = bench_lava(args.lava_steps, args.lava_tag, args.lava_repeats)
        print(f"lava ({args.lava_tag}, best of {args.lava_repeats}): source -> SpindleEncoder(4) -> sink: "
              f"{lava_rate:.0f} steps/s "
              f"(target >= 2000; source -> sink alone: {bare_rate:.0f} steps/s; {fired} spikes)")

    if "population" not in args.skip:
        population = dict(afferents_per_sensor=args.population, gamma_spread=args.population_spread)
        spikes, pop_elapsed, pop_cpu, _ = bench_encode(raw, args.fs, **population)
        print(f"encode N={args.population} (gamma_spread {args.population_spread:g} pps): spikes "
              f"{spikes.shape} in {pop_elapsed:.2f} s, {pop_cpu:.2f} CPU-s (N=1: {elapsed:.2f} s)")
        del spikes
        pop_lava, _, fired = bench_lava(args.lava_steps, args.lava_tag, args.lava_repeats, **population)
        print(f"lava ({args.lava_tag}, best of {args.lava_repeats}): source -> SpindleEncoder(4 x "
              f"{args.population}) -> sink: {pop_lava:.0f} steps/s (target >= 1000; {fired} spikes)")
        print(f"population_cost: {pop_elapsed / elapsed:.2f}")
    if "draws" not in args.skip:
        sub = raw[:args.draws_trials]
        population = dict(afferents_per_sensor=args.population, gamma_spread=args.population_spread)
        seeds = list(range(1, args.draws + 1))
        t0 = time.perf_counter()
        one_by_one = [encode(sub, args.fs, seed=s, **population) for s in seeds]
        each = time.perf_counter() - t0
        t0 = time.perf_counter()
        together = encode_draws(sub, args.fs, seeds, **population)
        shared = time.perf_counter() - t0
        same = all(np.array_equal(a, b) for a, b in zip(one_by_one, together))
        print(f"draws: {args.draws} draws of {len(sub)} trials at N={args.population}: encode per seed "
              f"{each:.2f} s, encode_draws {shared:.2f} s (identical: {same})")
        print(f"draws_speedup: {each / shared:.2f}")
    if "python" not in args.skip:
        print(f"speedup: {rate / py_rate:.1f}")

if __name__ == "__main__":
    main()
