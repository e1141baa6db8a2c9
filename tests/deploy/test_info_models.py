"""`lava-proprio info` on an exported model (.net) and on a saved model (model.pt)."""

import json

import pytest

from lava_proprio.cli import main


@pytest.fixture(scope="module")
def exported(trained_run, tmp_path_factory):
    from lava_proprio.deploy import export_netx

    data, run_dir = trained_run
    return run_dir, export_netx(run_dir, tmp_path_factory.mktemp("info") / "hybrid.net")


def test_info_describes_an_exported_model(exported, capsys):
    from lava_proprio.deploy import load_layers, read_model_info

    _, net = exported
    info = read_model_info(net)
    assert main(["info", str(net)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"{net}: netx model of a HybridSNN, exported by lava-proprio"
    sizes = " -> ".join(f"{spec.weight.shape[0]} {spec.kind}" for spec in load_layers(net))
    cells = info.n_inputs - info.n_afferents
    assert cells > 0  # the preset's network reads a clock, and says so
    assert lines[1] == f"network: {info.n_inputs} inputs ({info.n_afferents} afferents + {cells} time cells) -> {sizes}"
    assert any(line.startswith(f"time cells: {cells} over ") for line in lines)
    assert f"classes: {info.n_classes} ({', '.join(info.class_names)})" in lines
    assert any(line.startswith("early decisions: margin ") and "calibrated on" in line for line in lines)
    assert "decision horizon: the whole trial" in lines
    assert main(["info", str(net), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["class_names"] == info.class_names and summary["early_margin"] == info.early_margin
    assert [layer["kind"] for layer in summary["layers"]] == info.layer_kinds


def test_info_describes_a_saved_model_with_its_parameters(exported, capsys):
    from lava_proprio.models import load_model

    run_dir, _ = exported
    path = run_dir / "hybrid" / "repeat_0" / "model.pt"
    model = load_model(path)
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"{path}: a saved HybridSNN (lava-proprio model format 1)\nparameters:\n")
    assert f"  hidden: {list(model.get_params()['hidden'])}".replace("'", "") in text
    assert f"  rf_period: {model.get_params()['rf_period']}" in text
    assert "recorded with it:" in text and "  model_key: hybrid" in text
    assert main(["info", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["parameters"] == json.loads(json.dumps(model.get_params()))


def test_info_refuses_a_dataset_plot_for_a_model(exported, capsys):
    _, net = exported
    assert main(["info", str(net), "--plot", "x.png"]) == 1
    assert "--plot draws a dataset's readings; this is a netx model file" in capsys.readouterr().err


def test_info_on_a_run_directory_points_at_its_results(exported, capsys):
    run_dir, _ = exported
    assert main(["info", str(run_dir)]) == 1
    err = capsys.readouterr().err
    assert f"{run_dir} is a training run's directory, not a file: its results are in {run_dir / 'results.md'}" in err
    assert f"`lava-proprio report {run_dir}`" in err
