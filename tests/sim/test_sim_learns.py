"""Learning on simulated data in the default run: MuJoCo grasps -> spindle spikes -> a classifier.

Small and quick (about 15 s): three objects, ten grasps each, the spike k-NN of the paper's
Table III. Measured over simulator seeds 0-2 and four splits each (6-9 test trials): 0.83-1.0
test accuracy; chance is 1/3. The threshold, a mean of 0.7 over three splits, leaves that margin.
The slower SNN checks are in tests/training/test_hybrid_learns_simulated.py.
"""

import numpy as np


def test_spike_knn_learns_simulated_grasps(tmp_path):
    from lava_proprio import models
    from lava_proprio.data import encode_dataset, read_dataset, stratified_split
    from lava_proprio.sim import simulate_dataset

    path = tmp_path / "sim.h5"
    simulate_dataset(path, trials_per_object=10, seed=0,
                     objects=["chips_can", "tennis_ball", "power_drill"], progress=False)
    encode_dataset(path, progress=False)
    d = read_dataset(path)
    assert d.spikes.shape[:2] == (30, 8)
    accuracies = []
    for seed in range(3):
        train, test = stratified_split(d.labels, 0.7, seed=seed)
        knn = models.KNNSpike(d.spikes.shape[1], d.n_classes)
        knn.fit(d.spikes[train], d.labels[train])
        accuracies.append(knn.score(d.spikes[test], d.labels[test]))
    assert np.mean(accuracies) >= 0.7, accuracies
