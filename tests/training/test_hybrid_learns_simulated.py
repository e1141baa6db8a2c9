"""The SNNs on the MuJoCo simulator's encoded trials (slow: simulates and trains)."""

import pytest
import torch

pytestmark = pytest.mark.slow

OBJECTS = ["chips_can", "tennis_ball", "power_drill"]


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    from lava_proprio.data import encode_dataset, read_dataset
    from lava_proprio.sim import simulate_dataset

    path = tmp_path_factory.mktemp("sim") / "sim.h5"
    simulate_dataset(path, trials_per_object=20, seed=0, objects=OBJECTS, progress=False)
    encode_dataset(path, progress=False)
    return read_dataset(path)


@pytest.mark.parametrize("name", ["HybridSNN", "CubaSNN"])
def test_snn_beats_chance_on_simulated_grasps(simulated, name):
    from lava_proprio import models
    from lava_proprio.data import stratified_split

    d = simulated
    train, test = stratified_split(d.labels, 0.75, seed=0)
    torch.manual_seed(0)
    model = getattr(models, name)(d.spikes.shape[1], d.n_classes, hidden=(64, 64))
    model.fit(d.spikes[train], d.labels[train], epochs=30, lr=0.01, batch_size=8, progress=False, seed=0,
              lr_schedule="cosine")
    acc = model.score(d.spikes[test], d.labels[test])
    # 15 test trials, chance 1/3: P(>= 60 % by luck) < 2 %. The library's default networks
    # (docs/training.md, "The default network and why") at 64-64 with the cpu preset's schedule
    assert acc >= 0.6, f"{name} test accuracy {acc:.2f} on {len(test)} simulated trials (chance 0.33)"
