"""Fixtures of the deploy tests: exported small networks and a tiny trained run."""

import pytest

# Lava sets multiprocessing's start method when its runtime is first imported,
# which fails once anything else has used the default context (training does):
# import it while collecting, before any test runs.
import lava.magma.runtime.message_infrastructure.multiprocessing  # noqa: F401,E402

from deploy_nets import make_blocks  # noqa: E402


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
