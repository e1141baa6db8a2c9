"""Small SLAYER networks for the deploy tests (8-32-16-4, paper neuron parameters)."""

import numpy as np
import pytest
import torch

# Lava sets multiprocessing's start method when its runtime is first imported,
# which fails once anything else has used the default context (training does):
# import it while collecting, before any test runs.
import lava.magma.runtime.message_infrastructure.multiprocessing  # noqa: F401,E402

CUBA = {"threshold": 1.25, "current_decay": 0.25, "voltage_decay": 0.03}
RF_IZ = {"threshold": 1.0, "period": 10.0, "decay": 0.02}


def make_blocks(first="rf_iz", sizes=(8, 32, 16, 4), seed=0, weight_scale=2.0):
    import lava.lib.dl.slayer as slayer

    torch.manual_seed(seed)
    blocks = []
    for k, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        if k == 0 and first == "rf_iz":
            blocks.append(slayer.block.rf_iz.Dense(dict(RF_IZ), n_in, n_out, weight_scale=weight_scale))
        else:
            blocks.append(slayer.block.cuba.Dense(dict(CUBA), n_in, n_out, weight_scale=weight_scale))
    return torch.nn.ModuleList(blocks)


def slayer_forward(blocks, spikes):
    """Output spikes (bool) of the blocks for (C, T) or (N, C, T) input spikes."""
    x = torch.as_tensor(np.asarray(spikes, np.float32))
    squeeze = x.ndim == 2
    if squeeze:
        x = x[None]
    with torch.no_grad():
        for b in blocks:
            x = b(x)
    y = x.numpy() > 0
    return y[0] if squeeze else y


def random_spikes(n=8, steps=600, rate=0.2, seed=1):
    return np.random.default_rng(seed).random((n, steps)) < rate


@pytest.fixture(scope="session")
def hybrid_net(tmp_path_factory):
    from lava_proprio.deploy import export_blocks

    blocks = make_blocks("rf_iz")
    path = export_blocks(blocks, tmp_path_factory.mktemp("net") / "hybrid.net",
                         class_names=["a", "b", "c", "d"], channel_names=["s0", "s1", "s2", "s3"])
    return blocks, path


@pytest.fixture(scope="session")
def cuba_net(tmp_path_factory):
    from lava_proprio.deploy import export_blocks

    blocks = make_blocks("cuba", seed=3)
    return blocks, export_blocks(blocks, tmp_path_factory.mktemp("net") / "cuba.net")


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory):
    """A tiny hybrid SNN trained by the project's protocol: (dataset, RUN_DIR)."""
    from lava_proprio.training.protocol import run_protocol
    from lava_proprio.training.synthetic import write_synthetic_dataset

    tmp = tmp_path_factory.mktemp("run")
    data = write_synthetic_dataset(tmp / "data.h5", n_per_class=5, n_classes=3, n_sensors=4,
                                   steps=300, seed=0)
    run_dir = tmp / "run"
    run_protocol(data, run_dir, models="hybrid", epochs=3, repeats=1, hidden=(24, 24),
                 progress=False, report=False, log=lambda *a, **k: None)
    return data, run_dir
