"""A network trained on a population-coded dataset (4 spindles per sensor): train, export, run, verify."""

import re

import pytest
from deploy_nets import run_from_a_pty_board


@pytest.fixture(scope="module")
def population_run(tmp_path_factory):
    """`lava-proprio encode --afferents-per-sensor 4` then `lava-proprio train` on it: (data, run_dir)."""
    from lava_proprio.cli import main
    from lava_proprio.training.synthetic import write_synthetic_dataset

    tmp = tmp_path_factory.mktemp("pop")
    data = write_synthetic_dataset(tmp / "data.h5", n_per_class=5, n_classes=3, n_sensors=4, steps=300,
                                   with_spikes=False, raw_kind="grasp", seed=0)
    assert main(["encode", str(data), "--afferents-per-sensor", "4", "--gamma-spread", "20", "--quiet"]) == 0
    run_dir = tmp / "run"
    assert main(["train", str(data), "--model", "hybrid", "--epochs", "3", "--repeats", "1",
                 "--hidden", "24,24", "--out", str(run_dir), "--quiet"]) == 0
    return data, run_dir


def test_train_export_run_and_verify_with_four_spindles_per_sensor(population_run, tmp_path, capfd):
    from lava_proprio.cli import main
    from lava_proprio.deploy import read_model_info

    data, run_dir = population_run
    model = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(model)]) == 0
    info = read_model_info(model)
    assert info.n_afferents == 32 and info.n_sensors == 4
    assert info.n_inputs == 32 + info.time_cells["n_cells"]  # the cpu preset's time cells follow the spindles
    assert info.layout["afferents_per_sensor"] == 4 and info.layout["gamma_spread"] == [20.0, 20.0]
    capfd.readouterr()

    # FileSource -> SpindleEncoder(4 x 4) -> network -> Decision
    assert main(["run", str(model), "--source", f"file:{data}:0-2", "--every", "0", "--pause-ms", "10"]) == 0
    out = capfd.readouterr().out
    done = re.findall(r"trial +(\d+) +done after (\d+) ms", out)
    assert [(int(t), int(ms)) for t, ms in done] == [(0, 300), (1, 300), (2, 300)]

    assert main(["verify", str(model), str(run_dir), str(data)]) == 0
    lines = capfd.readouterr().out.strip().splitlines()
    agreement = float(re.match(r"agreement: ([0-9.]+)", lines[-1]).group(1))
    assert agreement >= 0.99
    text = "\n".join(lines)
    # the batch encoder (verify's reference) reproduces the file's 32-channel spikes, and the
    # network is not silent (agreement on silent outputs would be trivial)
    n = len([l for l in lines if l.startswith("trial ")])
    assert f"batch encoder reproduces the dataset's spikes on {n}/{n} trials" in text
    assert all(int(m) > 10 for m in re.findall(r"spikes (\d+)/\d+", text))
    assert all(" agree " in l for l in lines if l.startswith("trial "))


def test_serial_source_feeds_a_population_encoder(population_run, tmp_path, capfd):
    _, run_dir = population_run
    assert run_from_a_pty_board(run_dir, tmp_path, seconds=0.5) == 0
    windows = re.findall(r"trial +(\d+) +done after (\d+) ms", capfd.readouterr().out)
    assert [(int(k), int(ms)) for k, ms in windows][:2] == [(0, 200), (1, 200)]


def test_a_model_and_a_dataset_of_other_layouts_are_refused(population_run, tmp_path):
    from lava_proprio.cli import main
    from lava_proprio.data import encode_dataset
    from lava_proprio.deploy.verify import verify

    data, run_dir = population_run
    model = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(model)]) == 0
    other = encode_dataset(data, out=tmp_path / "n2.h5", afferents_per_sensor=2, progress=False)
    with pytest.raises(ValueError, match=r"n2.h5: spikes of 4 sensors x 2 spindles .* trained on 4 sensors x 4 spindles"):
        verify(model, run_dir, other, trials=1)
