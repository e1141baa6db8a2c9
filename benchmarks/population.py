"""How much of a dataset's information its spike encoding keeps, by spindles per sensor.

For a dataset (default: the demo's, simulated first when it is missing) and each population
size N (``--spindles``, default 1,4,8,16) the dataset's readings are
encoded again (``lava_proprio.data.encode_dataset`` into a temporary copy, spread
``--gamma-spread`` pps, the encoder's seed 0) and a 5-fold logistic regression is fitted on
all trials (``accuracy.py``'s ceilings) to

* the spike counts of every afferent in 100 ms windows (what the SNNs read), and
* the same counts summed over each sensor's N spindles of one afferent type (Ia, II):
  2 channels per sensor at any N, a pooled population.

Then, for the file's own encoding, the counts averaged over ``--draws`` Poisson draws
(``lava_proprio.data.encoder_draws``): what a noise-free population of the same spindles
would carry. Last the raw readings, the ceiling of every encoding. Nothing is trained
and the file is not changed.

Usage::

    python benchmarks/population.py [DATA.h5] [--spindles 1,4,8,16] [--gamma-spread 20] [--draws 10]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from accuracy import DEMO, linear_probe, simulate_demo, window_counts


def pooled(counts: np.ndarray, n_sensors: int) -> np.ndarray:
    """Counts summed over each sensor's spindles of one afferent type (channel ``2 * (c * N + j) + f``)."""
    n, c, w = counts.shape
    spindles = c // (2 * n_sensors)
    return counts.reshape(n, n_sensors, spindles, 2, w).sum(2).reshape(n, 2 * n_sensors, w)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dataset", nargs="?", default=None,
                   help=f"dataset file, encoded again in a temporary copy (default: {DEMO}, simulated if missing)")
    p.add_argument("--spindles", default="1,4,8,16", help="spindles per sensor to compare (default: 1,4,8,16)")
    p.add_argument("--gamma-spread", type=float, default=20.0, help="fusimotor spread, pps (default: 20)")
    p.add_argument("--draws", type=int, default=10, help="Poisson draws averaged for the file's encoding")
    a = p.parse_args(argv)

    import lava_proprio  # noqa: F401  (sets up the compiled kernels before numba is imported elsewhere)
    from lava_proprio.data import encode_dataset, read_dataset
    from lava_proprio.data.encode import check_redrawable, encoder_draws

    sizes = [int(v) for v in a.spindles.split(",")]
    if not sizes or min(sizes) < 1:
        p.error(f"--spindles needs positive whole numbers, got {a.spindles!r}")
    if a.draws < 2:
        p.error("--draws needs at least 2")
    path = Path(a.dataset) if a.dataset else DEMO
    if a.dataset is None and not path.is_file():
        simulate_demo(path)
    data = read_dataset(path)  # fails here, naming the file, on a bad one
    labels, sensors = data.labels, data.n_channels
    print(f"{path}: {data.n_trials} trials, {sensors} sensors; 5-fold logistic regression on all trials")
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            copy = Path(tmp) / f"n{n}.h5"
            shutil.copyfile(path, copy)
            encode_dataset(copy, afferents_per_sensor=n, gamma_spread=a.gamma_spread if n > 1 else 0.0,
                           progress=False)
            counts = window_counts(read_dataset(copy).spikes)
            print(f"{n:3d} spindles per sensor ({counts.shape[1]} afferents): 100 ms windows "
                  f"{linear_probe(counts, labels):.3f}, summed per sensor and afferent type "
                  f"{linear_probe(pooled(counts, sensors), labels):.3f}", flush=True)
    try:
        check_redrawable(data)
    except ValueError as e:
        print(f"no draws of the file's own encoding: {e}")
    else:
        own = data.spike_layout["afferents_per_sensor"]
        draws = [window_counts(np.asarray(data.spikes))] + [window_counts(np.asarray(x))
                                                            for x in encoder_draws(data, a.draws)]
        print(f"the file's encoding ({own} spindles per sensor): one draw {linear_probe(draws[0], labels):.3f}, "
              f"the mean of 2 draws {linear_probe(np.mean(draws[:2], 0), labels):.3f}, "
              f"of {a.draws} {linear_probe(np.mean(draws, 0), labels):.3f}")
    print(f"raw readings: {linear_probe(np.asarray(data.raw, dtype=np.float32), labels):.3f}")
    print(f"({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
