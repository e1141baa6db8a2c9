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
    # encoded as make demo encodes: four spindles per sensor, the population the preset's start is for
    encode_dataset(path, afferents_per_sensor=4, gamma_spread=20.0, progress=False)
    return read_dataset(path)


@pytest.mark.parametrize("name", ["hybrid", "cuba"])
def test_snn_beats_chance_on_simulated_grasps(simulated, name):
    from lava_proprio.data import stratified_split
    from lava_proprio.models import MODEL_CLASSES
    from lava_proprio.training.protocol import PRESETS

    d = simulated
    train, test = stratified_split(d.labels, 0.75, seed=0)
    cpu = PRESETS["cpu"]
    torch.manual_seed(0)
    # the library's default network (the cpu preset's: time cells, its neurons and start) at 64-64
    model = MODEL_CLASSES[name].from_data(d, seed=0, snn={**cpu["snn"], "hidden": [64, 64]})
    model.fit(d.spikes[train], d.labels[train], epochs=cpu["epochs"], lr=cpu["lr"], batch_size=cpu["batch_size"],
              lr_schedule=cpu["lr_schedule"], progress=False, seed=0)
    acc = model.score(d.spikes[test], d.labels[test])
    # 15 test trials, chance 1/3: P(>= 12 right by luck) < 1e-3; both scored 15 of 15 on the 2-core CPU
    assert acc >= 0.8, f"{name} test accuracy {acc:.2f} on {len(test)} simulated trials (chance 0.33)"
