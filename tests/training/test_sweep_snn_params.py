"""Sweeps over SNN constructor parameters (``snn.NAME`` grid items), the settings each model reads,
and the text form of parameter values shared by ``--snn`` and the grid."""

import json
import math
import shlex

import pytest

from lava_proprio.cli import build_parser, main
from lava_proprio.models import MODEL_CLASSES
from lava_proprio.training.params import format_value, parse_value, split_values
from lava_proprio.training.protocol import _model_settings, resolve_preset, settings_read
from lava_proprio.models.utils import json_like
from lava_proprio.training.sweep import SWEEP_PARAMS, parse_grid, run_sweep
from lava_proprio.training.synthetic import write_synthetic_dataset

# tiny and fast: no clock (the synthetic trials are short), 8-8 hidden, one epoch
TINY = dict(epochs=1, batch_size=8, limit_per_class=8, hidden=(8, 8), progress=False, spike_draws=1,
            snn={"time_cells": 0})


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_synthetic_dataset(tmp_path_factory.mktemp("data") / "syn.h5", n_per_class=8, n_classes=3,
                                   n_sensors=2, steps=200)


@pytest.mark.parametrize("value", [3, 0.01, -2.5, 1e-4, True, False, None, "default", [0.03, 0.01, 0.01],
                                   (250, 4000), {0: 3.0}, [7], math.inf])
def test_values_read_back_as_written(value):
    assert parse_value(format_value(value)) == value
    assert type(parse_value(format_value(value))) is type(value)


def test_text_values_and_top_level_commas():
    assert parse_value("0.03,0.01") == [0.03, 0.01]
    assert parse_value("none") is None and parse_value("TRUE") is True and parse_value("12") == 12
    # a fraction of whole numbers is the float it names (rate_onset=1/3); anything else with a slash a word
    assert parse_value("1/3") == 1 / 3 and parse_value("2/4,1") == [0.5, 1]
    assert parse_value("1/0") == "1/0" and parse_value("a/b") == "a/b" and parse_value("-1/3") == "-1/3"
    assert split_values("0.03,(0.03,0.01,0.01),{0:3},[1, 2]") == ["0.03", "(0.03,0.01,0.01)", "{0:3}", "[1, 2]"]
    with pytest.raises(ValueError, match="unclosed"):
        split_values("(1,2")
    with pytest.raises(ValueError, match="unbalanced"):
        split_values("1,2)")
    with pytest.raises(ValueError, match="not a Python literal"):
        parse_value("(1,,2)")


def test_grid_reads_snn_items_and_refuses_unknown_parameters():
    grid = parse_grid("lr=0.01 snn.cuba_voltage_decay=0.03,(0.03,0.01,0.01) snn.time_cell_relay=default,0.5 "
                      "snn.balance={0:2},{0:3}")
    assert grid["snn.cuba_voltage_decay"] == [0.03, (0.03, 0.01, 0.01)]
    assert grid["snn.time_cell_relay"] == ["default", 0.5]
    assert grid["snn.balance"] == [{0: 2}, {0: 3}]
    with pytest.raises(ValueError, match=r"grid item 'snn.rf_decai=0.1': 'rf_decai' is not an SNN parameter"):
        parse_grid("snn.rf_decai=0.1")
    # one network's parameter: snn.cuba.NAME
    assert parse_grid("snn.cuba.balance={0:3},{0:6}")["snn.cuba.balance"] == [{0: 3}, {0: 6}]
    with pytest.raises(ValueError, match=r"'lstm.balance' is not an SNN parameter.*cuba\.NAME"):
        parse_grid("snn.lstm.balance={0:3}")
    with pytest.raises(ValueError, match=r"grid item 'snn.rf_period=\(1,2': unclosed bracket"):
        parse_grid("snn.rf_period=(1,2")
    with pytest.raises(ValueError, match="or snn.NAME"):
        parse_grid("momentum=0.9")


@pytest.mark.parametrize("key", sorted(MODEL_CLASSES))
def test_the_settings_a_model_reads_are_the_ones_that_change_it(key, dataset):
    """settings_read (derived from the classes) against what from_data builds: a construction
    setting is read exactly when two of its values build two different models."""
    from lava_proprio.data import read_dataset

    data = read_dataset(dataset)
    cls = MODEL_CLASSES[key]
    base = {"snn": {"time_cells": 0, "hidden": [8, 8]}, "hidden": None, "weight_norm": None, "hold_balance": None,
            "input_gain": None, "lstm_hidden": [8, 8], "lr": 0.01, "lstm_lr": None, "window_ms": 100,
            "stride_ms": None}
    other = {"hidden": [8, 6], "weight_norm": True, "hold_balance": False, "input_gain": 2.0,
             "lstm_hidden": [8, 6], "window_ms": 50, "stride_ms": 25, "snn": {"time_cells": 0, "rf_decay": 0.2}}

    def built(settings):
        return cls.from_data(data, seed=0, **_model_settings(settings)[0]).config()

    reads = settings_read(cls)
    for name, value in other.items():
        changed = built({**base, name: value}) != built(base)
        assert changed == (name in reads), (key, name)
    schedule = {"epochs", "lr_schedule", "lr", "lstm_lr", "batch_size", "lstm_batch_size", "spike_draws"}
    assert reads - set(other) <= schedule
    assert ("epochs" in reads) == cls.trains_by_epochs
    assert ("spike_draws" in reads) == (cls.trains_by_epochs and cls.input_kind == "spikes")
    assert set(reads) - {"snn"} <= set(SWEEP_PARAMS)  # every setting a model reads can be swept


def test_sweep_over_snn_parameters_trains_each_value_and_prints_a_command_that_reads_back(dataset, tmp_path):
    out = tmp_path / "sweep"
    result = run_sweep(dataset, out, "snn.rf_decay=0.02,0.05", model="hybrid", preset="paper", **TINY)
    assert [p["params"] for p in result["points"]] == [{"snn.rf_decay": 0.02}, {"snn.rf_decay": 0.05}]
    for i, decay in enumerate((0.02, 0.05)):
        config = json.loads((out / f"point_{i}" / "hybrid" / "repeat_0" / "config.json").read_text())
        # the swept value, on top of the preset's network and the --snn given to every point
        assert config["kwargs"]["rf_decay"] == decay and config["kwargs"]["time_cells"] == 0
        assert config["kwargs"]["rf_period"] == 10.0  # the paper preset's resonators
    assert result["grid"] == {"snn.rf_decay": [0.02, 0.05]}
    # the command trains the best point's network: its preset, --snn and --hidden resolve to it
    args = build_parser().parse_args(shlex.split(result["best"]["command"])[1:])
    assert args.preset == "paper"
    resolved = resolve_preset(args.preset, snn=dict(args.snn), hidden=args.hidden)["snn"]
    config = json.loads((out / f"point_{result['best']['point']}" / "hybrid" / "repeat_0" / "config.json").read_text())
    assert {k: config["kwargs"][k] for k in resolved} == json_like(resolved)
    assert resolved["rf_decay"] == result["best"]["params"]["snn.rf_decay"]
    # the swept setting is named in the command even when the best value is the preset's own
    # (the paper preset's rf_decay is 0.02, the first point)
    from lava_proprio.training.sweep import train_command

    assert f"--snn rf_decay={result['best']['params']['snn.rf_decay']}" in result["best"]["command"]
    assert "--snn rf_decay=0.02" in train_command(dataset, "hybrid", {"preset": "paper", "snn": {"rf_decay": 0.02}},
                                                  named={"snn.rf_decay": 0.02})
    assert "rf_decay" not in train_command(dataset, "hybrid", {"preset": "paper", "snn": {"rf_decay": 0.02}})
    assert "--lr 0.001" in train_command(dataset, "hybrid", {"preset": "paper", "lr": 0.001}, named=["lr"])
    # a setting at the preset's value is left to the preset, unless it was swept
    assert train_command(dataset, "hybrid", {"preset": "cpu", "lr": 0.01, "batch_size": 4, "epochs": 40}) == \
        f"lava-proprio train {dataset} --model hybrid --out RUN_DIR"
    assert "--epochs 40" in train_command(dataset, "hybrid", {"epochs": 40}, named=["epochs"])
    md = (out / "sweep.md").read_text()
    assert "snn.rf_decay" in md and "| 0.05 |" in md


def test_a_sweep_resumed_with_another_grid_trains_the_changed_points_again(dataset, tmp_path):
    out = tmp_path / "sweep"
    run_sweep(dataset, out, "snn.rf_decay=0.02,0.05", model="hybrid", preset="paper", **TINY)
    eval_path = out / "point_0" / "hybrid" / "repeat_0" / "eval.json"
    kept = (out / "point_1" / "hybrid" / "repeat_0" / "eval.json").stat().st_mtime_ns
    # point 0 is now another value: trained again as it, not scored from the 0.02 network; point 1 is kept
    run_sweep(dataset, out, "snn.rf_decay=0.03,0.05", model="hybrid", preset="paper", **TINY)
    config = json.loads((out / "point_0" / "hybrid" / "repeat_0" / "config.json").read_text())
    assert config["kwargs"]["rf_decay"] == 0.03
    assert json.loads(eval_path.read_text())["recipe"]["snn"]["rf_decay"] == 0.03
    assert (out / "point_1" / "hybrid" / "repeat_0" / "eval.json").stat().st_mtime_ns == kept


def test_sweep_refuses_snn_items_for_models_without_them_and_bad_values_before_training(dataset, tmp_path, capsys):
    assert main(["sweep", dataset, "--grid", "snn.rf_decay=0.01,0.02", "--model", "lstm",
                 "--out", str(tmp_path / "a")]) == 1
    err = capsys.readouterr().err
    assert "lstm does not read snn.rf_decay" in err and "lstm_lr" in err
    # a setting for one network alone is refused for the other: its points would be the same network
    assert main(["sweep", dataset, "--grid", "snn.cuba.balance={0:3},{0:6}", "--model", "hybrid",
                 "--out", str(tmp_path / "a2")]) == 1
    assert "hybrid does not read snn.cuba.balance" in capsys.readouterr().err
    # the second point's value is refused by the constructor: nothing trains, the point is named
    # (at the preset's sizes: a sweep that leaves hidden to the preset)
    no_sizes = {k: v for k, v in TINY.items() if k != "hidden"}
    with pytest.raises(ValueError, match=r"point 1 \(snn.rf_decay=1.5\): rf_decay must lie in \[0, 1\]"):
        run_sweep(dataset, tmp_path / "b", "snn.rf_decay=0.01,1.5", model="hybrid", **no_sizes)
    assert not list((tmp_path / "b").glob("point_*"))
    # a grid given as a dict is checked the same way
    with pytest.raises(ValueError, match=r"'rf_decai' is not an SNN parameter"):
        run_sweep(dataset, tmp_path / "c", {"snn.rf_decai": [0.1, 0.2]}, model="hybrid", **TINY)
    assert not (tmp_path / "c").exists()


def test_snn_items_that_are_protocol_settings_of_their_own_override_them(dataset, tmp_path):
    """``snn.hidden`` sets the sizes, over a --hidden given to every point (which would otherwise win)."""
    out = tmp_path / "sizes"
    result = run_sweep(dataset, out, "snn.hidden=(8,8),(6,4)", model="cuba", **TINY)
    for i, sizes in enumerate(([8, 8], [6, 4])):
        config = json.loads((out / f"point_{i}" / "cuba" / "repeat_0" / "config.json").read_text())
        assert list(config["kwargs"]["hidden"]) == sizes
    args = build_parser().parse_args(shlex.split(result["best"]["command"])[1:])
    assert args.hidden == list(result["best"]["params"]["snn.hidden"])


def test_a_sweep_of_one_network_over_its_own_setting_trains_each_value(dataset, tmp_path):
    # snn.cuba.NAME for CUBA: each point's CUBA is built with that point's value
    run_sweep(dataset, tmp_path / "s", "snn.cuba.balance={0:3},{0:6}", model="cuba", **TINY)
    gains = [json.loads((tmp_path / "s" / f"point_{i}" / "cuba" / "repeat_0" / "config.json").read_text())
             ["kwargs"]["balance"] for i in range(2)]
    assert gains == [{"0": 3}, {"0": 6}]
