"""benchmarks/population.py: the information each population size keeps, the file left alone."""

import hashlib
import importlib.util
import sys
from pathlib import Path

import numpy as np

from lava_proprio.data import encode_dataset, read_dataset
from lava_proprio.encoding.population import Population
from lava_proprio.training.synthetic import write_synthetic_dataset

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _population_module():
    sys.path.insert(0, str(BENCHMARKS))  # it imports accuracy.py's read-out, as when run as a script
    try:
        spec = importlib.util.spec_from_file_location("population_benchmark", BENCHMARKS / "population.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(str(BENCHMARKS))


def test_pooled_counts_sum_each_sensors_spindles_of_one_afferent_type():
    pop = _population_module()
    sensors, n = 3, 4
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 9, size=(5, 2 * sensors * n, 7)).astype(np.float32)
    summed = pop.pooled(counts, sensors)
    layout = Population(n)
    for c in range(sensors):
        for f, afferent in enumerate(("Ia", "II")):
            expected = sum(counts[:, layout.channel(c, j, afferent)] for j in range(n))
            assert np.array_equal(summed[:, 2 * c + f], expected)
    spikes = rng.random((2, 4, 250)) < 0.3
    assert np.array_equal(pop.window_counts(spikes), spikes[..., :200].reshape(2, 4, 2, 100).sum(-1))


def test_population_benchmark_reports_every_size_and_leaves_the_file_alone(tmp_path, capsys):
    pop = _population_module()
    path = Path(write_synthetic_dataset(tmp_path / "grasps.h5", n_per_class=6, n_classes=2, n_sensors=2,
                                        steps=700, raw_kind="grasp"))
    encode_dataset(path, afferents_per_sensor=2, gamma_spread=10.0, progress=False)
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    assert pop.main([str(path), "--spindles", "1,3", "--draws", "3"]) == 0
    out = capsys.readouterr().out
    assert hashlib.sha256(path.read_bytes()).hexdigest() == before  # encoded in a temporary copy
    assert read_dataset(path).spikes.shape[1] == 2 * 2 * 2
    lines = out.splitlines()
    assert any(line.strip().startswith("1 spindles per sensor (4 afferents)") for line in lines)
    assert any(line.strip().startswith("3 spindles per sensor (12 afferents)") for line in lines)
    assert any("the file's encoding (2 spindles per sensor)" in line and "of 3" in line for line in lines)
    accuracies = [float(w.rstrip(",")) for line in lines for w in line.split() if w.rstrip(",").startswith("0.")
                  or w.rstrip(",") == "1.000"]
    assert len(accuracies) >= 8 and all(0.0 <= a <= 1.0 for a in accuracies)
