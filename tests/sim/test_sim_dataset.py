"""Simulated datasets: file contents, worker independence, separability, CLI, object table."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lava_proprio.data import read_dataset
from lava_proprio.sim import load_object_table, simulate_dataset

TRIALS = 4


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    path = tmp_path_factory.mktemp("sim") / "small.h5"
    simulate_dataset(path, trials_per_object=TRIALS, seed=7, workers=2, progress=False)
    return read_dataset(path)


def test_dataset_has_the_format_and_provenance(small):
    names = list(load_object_table())
    assert small.label_names == names
    assert small.raw.shape == (len(names) * TRIALS, 4, 2100)
    assert small.sample_rate_hz == 350.0
    assert small.channel_names == ["thumb", "index", "middle", "ring"]
    assert np.bincount(small.labels).tolist() == [TRIALS] * len(names)
    assert small.attrs["kind"] == "simulated"
    settings = small.attrs["settings"]
    settings = json.loads(settings) if isinstance(settings, str) else settings
    assert settings["seed"] == 7 and settings["trials_per_object"] == TRIALS
    assert set(settings["objects"]) == set(names) and "mujoco_version" in settings
    # calibration spans the readings of every channel
    np.testing.assert_allclose(small.calibration[:, 0], small.raw.min(axis=(0, 2)), rtol=1e-6)
    np.testing.assert_allclose(small.calibration[:, 1], small.raw.max(axis=(0, 2)), rtol=1e-6)


def test_trials_do_not_depend_on_workers_or_on_the_other_objects(small, tmp_path):
    path = simulate_dataset(tmp_path / "one.h5", trials_per_object=2, seed=7, workers=1,
                            objects=["baseball", "orange"], progress=False)
    one = read_dataset(path)
    for row, (label, trial) in enumerate([(0, 0), (0, 1), (1, 0), (1, 1)]):
        name = one.label_names[label]
        big_row = small.label_names.index(name) * TRIALS + trial
        np.testing.assert_array_equal(one.raw[row], small.raw[big_row])


def test_small_dataset_is_separable_by_nearest_centroid(small):
    # raw features: the four channels averaged in 100 ms bins
    x = small.raw[:, :, :2100].reshape(len(small.raw), 4, 60, 35).mean(-1).reshape(len(small.raw), -1)
    y = small.labels
    correct = 0
    for i in range(len(y)):  # leave-one-out nearest centroid
        keep = np.arange(len(y)) != i
        cents = np.stack([x[keep & (y == c)].mean(0) for c in range(small.n_classes)])
        correct += int(np.argmin(((cents - x[i]) ** 2).sum(1)) == y[i])
    accuracy = correct / len(y)
    assert accuracy > 3.0 / small.n_classes  # chance is 1 / n_classes


def test_cli_writes_a_dataset(tmp_path, capsys):
    from lava_proprio.cli import main

    out = tmp_path / "cli.h5"
    rc = main(["simulate", "--out", str(out), "--trials-per-object", "1", "--objects", "tennis_ball",
               "--workers", "1", "--quiet"])
    assert rc == 0 and out.exists()
    d = read_dataset(out)
    assert d.label_names == ["tennis_ball"] and d.raw.shape == (1, 4, 2100)


def test_cli_takes_object_names_with_commas_as_well_as_spaces():
    from lava_proprio.cli.simulate import object_names

    assert object_names(["orange,sugar_box", "tennis_ball"]) == ["orange", "sugar_box", "tennis_ball"]
    assert object_names(["orange, sugar_box,"]) == ["orange", "sugar_box"]
    assert object_names(None) is None


def test_bad_object_table_and_names_are_reported(tmp_path):
    bad = tmp_path / "objects.json"
    bad.write_text(json.dumps({"contact_classes": {"rigid": {"solref": [0.005, 1], "solimp": [0.9, 0.95, 0.001]}},
                               "objects": [{"name": "cube", "mass": -1, "contact": "rigid",
                                            "geoms": [{"type": "box", "size": [0.01, 0.01, 0.01]}]}]}))
    with pytest.raises(ValueError, match=r"objects\.json.*cube.*mass"):
        load_object_table(bad)
    with pytest.raises(ValueError, match="unknown object"):
        simulate_dataset(tmp_path / "x.h5", trials_per_object=1, objects=["teapot"], progress=False)
    assert not (tmp_path / "x.h5").exists()
    # a file the user already had survives a failed run unchanged
    kept = tmp_path / "kept.h5"
    kept.write_bytes(b"the user's data")
    with pytest.raises(ValueError, match="trials_per_object"):
        simulate_dataset(kept, trials_per_object=0, progress=False)
    with pytest.raises(ValueError, match="empty"):
        simulate_dataset(kept, trials_per_object=1, objects=[], progress=False)
    assert kept.read_bytes() == b"the user's data"


def test_a_variation_paces_the_trials_and_is_recorded(tmp_path, capsys):
    from lava_proprio.cli import main

    plain = read_dataset(simulate_dataset(tmp_path / "plain.h5", trials_per_object=1, seed=3, workers=1,
                                          objects=["orange"], progress=False))
    out = tmp_path / "paced.h5"
    rc = main(["simulate", "--out", str(out), "--trials-per-object", "1", "--objects", "orange", "--seed", "3",
               "--workers", "1", "--quiet", "--variation", "timing=0.1", "--variation", "timing_max=0.3",
               "--variation", "delay_s=0.5"])
    assert rc == 0
    paced = read_dataset(out)
    settings = paced.attrs["settings"]
    settings = json.loads(settings) if isinstance(settings, str) else settings
    assert settings["variation"]["timing"] == 0.1 and settings["variation"]["delay_s"] == 0.5
    assert settings["variation"]["timing_max"] == 0.3
    plain_settings = plain.attrs["settings"]
    plain_settings = json.loads(plain_settings) if isinstance(plain_settings, str) else plain_settings
    assert plain_settings["variation"]["timing"] == 0.02
    # the same trial generator, another pace: the grasp starts at another time
    def grasp_onset(raw):  # first sample where the index channel leaves its rest reading by 10 % of its span
        x = raw[0, 1]
        return int(np.argmax(np.abs(x - x[0]) > 0.1 * np.ptp(x)))
    assert grasp_onset(paced.raw) != grasp_onset(plain.raw)


def test_a_bad_variation_stops_the_cli_before_any_trial(tmp_path, capsys):
    from lava_proprio.cli import main

    out = tmp_path / "bad.h5"
    for item, says in [("timing", "expected NAME=VALUE"), ("timing=fast", "'fast' is not a number"),
                       ("pace=0.1", "unknown variation field(s) 'pace'")]:
        rc = main(["simulate", "--out", str(out), "--trials-per-object", "1", "--objects", "orange",
                   "--workers", "1", "--quiet", "--variation", item])
        assert rc != 0 and says in capsys.readouterr().err
    assert not out.exists()
