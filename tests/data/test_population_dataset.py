"""A population-coded dataset file: the spike layout is recorded, read back and checked."""

import json

import h5py
import numpy as np
import pytest

from lava_proprio.data import DatasetFile, ProprioData, encode_dataset, read_dataset, write_data
from lava_proprio.data.channels import spike_layout
from lava_proprio.encoding import Population, encode
from lava_proprio.training.synthetic import write_synthetic_dataset


@pytest.fixture
def raw_file(tmp_path):
    return write_synthetic_dataset(tmp_path / "raw.h5", n_per_class=2, n_classes=2, n_sensors=3, steps=200,
                                   with_spikes=False, raw_kind="grasp", seed=1)


def test_layout_round_trips_through_the_file(raw_file, tmp_path):
    out = encode_dataset(raw_file, out=tmp_path / "pop.h5", seed=3, gamma_static=60.0,
                         afferents_per_sensor=4, gamma_spread=(20.0, 10.0), progress=False)
    data = read_dataset(out)
    assert data.spikes.shape == (4, 3 * 4 * 2, 200)
    layout = data.encoder["layout"]
    assert layout == json.loads(json.dumps(Population(4, (20.0, 10.0)).layout(3, 70.0, 60.0)))
    assert spike_layout(data.encoder, data.n_channels, data.spikes.shape[1]) == layout
    assert layout["spindle_gamma_static"][0] == [50.0, 50.0, 70.0, 70.0]
    pop = Population.from_layout(layout)
    assert pop == Population(4, (20.0, 10.0))
    # the stored spikes are what encode gives with the recorded settings
    again = encode(data.raw, data.sample_rate_hz, calibration=data.calibration, seed=3, gamma_static=60.0,
                   lengths=data.lengths, afferents_per_sensor=pop.n, gamma_spread=pop.gamma_spread)
    np.testing.assert_array_equal(data.spikes, again)
    with DatasetFile(out) as f:
        assert f.spike_trial(1).shape == (24, 200)
        assert f.spike_layout == layout
    from lava_proprio.data import ProprioDataset
    x, _ = ProprioDataset(out, kind="spikes")[0]
    assert tuple(x.shape) == (24, 200)


def test_a_file_whose_spikes_disagree_with_the_recorded_layout_is_refused(raw_file, tmp_path):
    out = encode_dataset(raw_file, out=tmp_path / "pop.h5", afferents_per_sensor=2, progress=False)
    data = read_dataset(out)
    bad = ProprioData(**{**data.__dict__, "spikes": data.spikes[:, :6]})
    with pytest.raises(ValueError, match=r"6 spike channels, but the layout \(3 sensors x 2 spindles"):
        write_data(tmp_path / "bad.h5", bad)
    # a layout edited behind the reader's back
    with h5py.File(out, "r+") as h:
        enc = json.loads(h["spikes"].attrs["encoder"])
        enc["layout"]["afferents_per_sensor"] = 3
        h["spikes"].attrs["encoder"] = json.dumps(enc)
    with pytest.raises(ValueError, match=str(out)):
        read_dataset(out)


def test_files_without_a_layout_have_one_spindle_per_sensor(tmp_path):
    path = write_synthetic_dataset(tmp_path / "old.h5", n_per_class=2, n_classes=2, n_sensors=4, steps=100)
    data = read_dataset(path)
    layout = spike_layout(data.encoder, 4, data.spikes.shape[1])
    assert layout["afferents_per_sensor"] == 1 and layout["channels"] == 8


def test_cli_encode_and_info_show_the_layout(raw_file, tmp_path, capsys):
    from lava_proprio.cli import main

    out = tmp_path / "pop.h5"
    assert main(["encode", str(raw_file), "--out", str(out), "--afferents-per-sensor", "4",
                 "--gamma-spread", "20,10", "--quiet"]) == 0
    assert "24 afferent channels x 200 steps (3 sensors x 4 spindles x Ia, II)" in capsys.readouterr().out
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "spike layout: 3 sensors x 4 spindles x (Ia, II), order sensor, spindle, afferent" in text
    assert "gamma_spread 20/10 pps" in text
    assert "0=sensor0/s0/Ia, 1=sensor0/s0/II, 2=sensor0/s1/Ia" in text
    info = json.loads(main(["info", str(out), "--json"]) == 0 and capsys.readouterr().out)
    assert info["spikes"]["layout"]["channels"] == 24


def test_bad_population_values_fail_before_the_file_is_touched(raw_file, tmp_path, capsys):
    from lava_proprio.cli import main

    before = open(raw_file, "rb").read()
    assert main(["encode", str(raw_file), "--afferents-per-sensor", "0"]) == 1
    assert "afferents_per_sensor must be an int >= 1" in capsys.readouterr().err
    assert main(["encode", str(raw_file), "--afferents-per-sensor", "4", "--gamma-spread", "80"]) == 1
    err = capsys.readouterr().err
    assert str(raw_file) in err and "gamma_spread 80 pps would make the gamma_dynamic of sensor 0 negative" in err
    with pytest.raises(ValueError, match="gamma_spread must be a finite number"):
        encode_dataset(raw_file, afferents_per_sensor=2, gamma_spread=float("nan"), progress=False)
    assert open(raw_file, "rb").read() == before
