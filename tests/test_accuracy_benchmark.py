"""benchmarks/accuracy.py: the cpu preset's figures, with SNN parameters set from the command line."""

import argparse
import importlib.util
import json
import re
from pathlib import Path

import pytest

from lava_proprio.cli.train import snn_param
from lava_proprio.models import load_model
from lava_proprio.training.synthetic import write_synthetic_dataset

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "accuracy.py"


def _benchmark_module(name: str, path: Path):
    """A benchmarks/ script imported as a module (the folder is not a package)."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _accuracy_module():
    return _benchmark_module("accuracy_benchmark", SCRIPT)


def _snn_settings_module():
    return _benchmark_module("snn_settings", SCRIPT.parent / "snn_settings.py")


def _accuracy_main():
    return _accuracy_module().main


def test_snn_parameters_set_on_the_command_line_reach_the_trained_network(tmp_path, capsys):
    data = write_synthetic_dataset(tmp_path / "syn.h5", n_per_class=6, n_classes=2, n_sensors=2, steps=120)
    run = tmp_path / "run"
    main = _accuracy_main()
    assert main([data, "--seeds", "1", "--models", "hybrid,knn-spike", "--out", str(run),
                 "--snn", "rf_threshold=2", "--snn", "hidden=6,6"]) == 0
    out = capsys.readouterr().out
    assert "cpu preset, rf_threshold=2, hidden=[6, 6], 1 seeds" in out
    assert out.strip().splitlines()[-1].startswith("hybrid_gap: ")
    # results.json records it on top of the preset's network (whose clock stays) ...
    snn = json.loads((run / "results.json").read_text())["settings"]["snn"]
    assert snn["rf_threshold"] == 2 and snn["hidden"] == [6, 6] and snn["time_cells"] == 24
    # ... and the trained, saved network's resonators have that threshold
    model = load_model(run / "hybrid" / "repeat_0" / "model.pt")
    assert float(model.blocks[0].neuron.threshold) == pytest.approx(2.0)
    assert model.hidden == (6, 6) and model.n_clock == 24


def test_epochs_on_the_command_line_replace_the_presets_and_are_named(tmp_path, capsys):
    data = write_synthetic_dataset(tmp_path / "syn.h5", n_per_class=6, n_classes=2, n_sensors=2, steps=120)
    run = tmp_path / "run"
    assert _accuracy_main()([data, "--seeds", "1", "--models", "hybrid,knn-spike", "--out", str(run),
                             "--snn", "hidden=6,6", "--epochs", "3"]) == 0
    assert "cpu preset, hidden=[6, 6], 3 epochs, 1 seeds" in capsys.readouterr().out
    assert json.loads((run / "results.json").read_text())["settings"]["epochs"] == 3
    # the hybrid trained for those epochs, not the preset's 40
    history = json.loads((run / "hybrid" / "repeat_0" / "history.json").read_text())
    assert [row["epoch"] for row in history] == [0, 1, 2]


def test_the_snns_are_compared_seed_by_seed_before_the_gap_line(tmp_path, capsys):
    data = write_synthetic_dataset(tmp_path / "syn.h5", n_per_class=6, n_classes=2, n_sensors=2, steps=120)
    run = tmp_path / "run"
    assert _accuracy_main()([data, "--seeds", "2", "--models", "hybrid,cuba,knn-spike", "--out", str(run),
                             "--snn", "hidden=6,6"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("hybrid_gap: ") and lines[-2].startswith("hybrid_minus_cuba: ")
    results = json.loads((run / "results.json").read_text())
    hybrid, cuba = results["hybrid"]["accuracies"], results["cuba"]["accuracies"]
    diffs = [h - c for h, c in zip(hybrid, cuba)]
    mean = sum(diffs) / 2
    se = abs(diffs[0] - diffs[1]) / 2  # the standard error of the mean of two values
    assert lines[-2] == f"hybrid_minus_cuba: {mean:+.3f} +- {se:.3f} (2 paired seeds)"


def test_paired_difference_is_the_mean_and_standard_error_of_the_per_seed_differences():
    paired = _accuracy_module().paired_difference
    mean, se = paired([0.875, 0.925, 0.925], [0.925, 0.950, 0.900])
    assert mean == pytest.approx(-0.05 / 3)
    assert se == pytest.approx(0.0381881 / 3 ** 0.5, rel=1e-5)
    assert paired([0.9], [0.8]) == (pytest.approx(0.1), 0.0)  # one seed: no spread to estimate
    with pytest.raises(ValueError, match="equally long"):
        paired([0.9, 0.8], [0.8])


def test_a_parameter_without_a_value_is_refused_by_the_parser():
    assert snn_param("cuba_voltage_decay=0.03,0.002,0.002") == ("cuba_voltage_decay", [0.03, 0.002, 0.002])
    assert snn_param("hold-balance=true") == ("hold_balance", True)
    assert snn_param("rate_window=none") == ("rate_window", None)  # the preset's moving window off
    main = _accuracy_main()
    with pytest.raises(SystemExit):
        main(["--snn", "rf_threshold"])


def test_bracketed_values_are_python_literals_and_bad_ones_are_named():
    assert snn_param("rf_period=(250, 4000)") == ("rf_period", (250, 4000))
    assert snn_param("balance={0: 3, 1: 2.5}") == ("balance", {0: 3, 1: 2.5})
    with pytest.raises(argparse.ArgumentTypeError, match=r"balance=\{0: 3"):
        snn_param("balance={0: 3")


def _run_snn_settings(tmp_path, capsys, *args):
    """``(module, dataset, printed lines)`` of ``benchmarks/snn_settings.py`` run on a small synthetic file."""
    data = write_synthetic_dataset(tmp_path / "syn.h5", n_per_class=10, n_classes=2, n_sensors=2, steps=120)
    module = _snn_settings_module()
    assert module.main([data, *args]) == 0
    return module, data, capsys.readouterr().out.strip().splitlines()


def test_snn_settings_parses_its_sets_as_train_does_and_trains_on_validation_folds(tmp_path, capsys):
    module, data, lines = _run_snn_settings(tmp_path, capsys, "--model", "hybrid", "--folds", "1", "--epochs", "1",
                                            "--hidden", "6,6", "--set", "rf-threshold=2", "--set", "balance={0: 3}")
    summary = lines[-1]
    # each fold's line counts the silent neurons of every layer (two hidden of 6 plus the 2 outputs)
    silent = lines[-2].split("silent neurons per layer on the validation trials: ")[1].split(", ")
    assert [int(s.split("/")[1]) for s in silent] == [6, 6, 2]
    assert all(0 <= int(s.split("/")[0]) <= int(s.split("/")[1]) for s in silent)
    # the summary names every resolved setting: without a preset, the script's own schedule
    assert summary.startswith("hybrid rf_threshold=2 balance={0: 3} preset=none epochs=1 batch_size=8 lr=0.01 "
                              "lr_schedule=cosine draws=1 hidden=6,6")
    assert "(1 folds x 1 seeds," in summary
    with pytest.raises(SystemExit):
        module.main([data, "--set", "balance={0: 3"])
    assert "not a Python literal" in capsys.readouterr().err


def test_snn_settings_trains_with_the_presets_schedule_and_several_weight_seeds(tmp_path, capsys):
    from lava_proprio.training.protocol import PRESETS

    # --preset cpu trains at the preset's batch size and schedule unless a flag says otherwise
    # (a synthetic file's spikes cannot be drawn again: --draws 1)
    module, data, lines = _run_snn_settings(tmp_path, capsys, "--model", "cuba", "--preset", "cpu", "--folds", "1",
                                            "--seeds", "2", "--first-fold", "1", "--seed", "5", "--epochs", "1",
                                            "--draws", "1", "--hidden", "6,6")
    cpu = PRESETS["cpu"]
    assert (f"preset=cpu epochs=1 batch_size={cpu['batch_size']} lr={cpu['lr']} lr_schedule={cpu['lr_schedule']} "
            f"draws=1 hidden=6,6") in lines[-1]
    assert "(1 folds x 2 seeds," in lines[-1]
    # fold k, run j: weight seed --seed + j + k
    assert [line.split(":")[0] for line in lines[-3:-1]] == ["fold 1 seed 6", "fold 1 seed 7"]
    with pytest.raises(SystemExit):
        module.main([data, "--seeds", "0"])
    assert "--seeds must be at least 1" in capsys.readouterr().err


@pytest.mark.parametrize("model", ["hybrid", "cuba"])
def test_snn_settings_probe_scores_the_first_layers_of_the_presets_network(tmp_path, capsys, model):
    # the preset's network has time cells: its first layer reads them beside the afferents, as in forward
    _, _, lines = _run_snn_settings(tmp_path, capsys, "--model", model, "--preset", "cpu", "--probe",
                                    "--hidden", "6,6")
    probe = re.fullmatch(rf"probe {model} : layer0 LR ([\d.]+) rate ([\d.]+) silent ([\d.]+) \| "
                         r"layer1 LR ([\d.]+) rate ([\d.]+) silent ([\d.]+)", lines[-1])
    assert probe, lines[-1]
    lr0, rate0, silent0, lr1, rate1, silent1 = map(float, probe.groups())
    assert 0 <= lr0 <= 1 and 0 <= lr1 <= 1
    assert rate0 > 0 and silent0 < 1 and silent1 <= 1


def test_snn_settings_over_time_ends_on_the_whole_trial_decision(tmp_path, capsys):
    module, data, lines = _run_snn_settings(tmp_path, capsys, "--model", "hybrid", "--folds", "1", "--seeds", "2",
                                            "--epochs", "2", "--hidden", "6,6", "--over-time", "40")
    runs = [line for line in lines if line.startswith("fold ") and " over time: " in line]
    assert len(runs) == 2

    def curve(line):
        pairs = [item.split(" ms ") for item in line.split(" over time: ")[1].split(", ")]
        return [int(t) for t, _ in pairs], [float(v) for _, v in pairs]

    vals = [float(line.split("val ")[1].split()[0]) for line in lines if line.startswith("fold ") and " val " in line]
    for run, val in zip(runs, vals):
        t_ms, acc = curve(run)
        assert t_ms == [40, 80, 120]
        assert acc[-1] == val  # the curve's end is the run's whole-trial validation accuracy
    mean_line = next(line for line in lines if line.startswith("mean over time: "))
    mean = [float(item.split(" ms ")[1]) for item in mean_line.split(": ")[1].split(", ")]
    assert mean == pytest.approx([sum(v) / 2 for v in zip(*(curve(r)[1] for r in runs))], abs=1e-3)
    with pytest.raises(SystemExit):
        module.main([data, "--over-time", "0"])
    assert "--over-time must be at least 1 ms" in capsys.readouterr().err


def test_whole_trial_score_ignores_the_horizon_and_keeps_it():
    import numpy as np
    import torch

    from lava_proprio.models import CubaSNN
    from lava_proprio.models.decision import decisions_at
    from lava_proprio.training.synthetic import rate_spikes

    x, y = rate_spikes(8, 2, 4, 200, seed=0)
    torch.manual_seed(0)
    model = CubaSNN(4, 2, hidden=(16, 16), cuba_threshold=0.25, decision_horizon=50)
    out = np.concatenate([o.numpy() for _, o in model.outputs(x)]) > 0
    assert out[..., 50:].any()  # spikes after the horizon, so the two rules can differ
    whole = float((decisions_at(out, [200])[0] == y).mean())
    assert _snn_settings_module().whole_trial_score(model, x, y) == whole
    assert model.horizon == 50 and model.score(x, y) == float((decisions_at(out, [50])[0] == y).mean())


def test_silent_neurons_counts_the_neurons_cut_off_from_their_input():
    import numpy as np
    import torch

    from lava_proprio.models import HybridSNN

    module = _snn_settings_module()
    torch.manual_seed(0)
    model = HybridSNN(4, 2, hidden=(6, 6), input_gain=20.0)
    x = (np.random.default_rng(0).random((3, 4, 200)) < 0.3).astype(np.float32)
    before = module.silent_neurons(model, x, batch=2)
    with torch.no_grad():
        for part in (model.blocks[0].synapse.real, model.blocks[0].synapse.imag):  # complex synapse
            part.weight[:3] = 0.0  # three first-layer neurons without input
    after = module.silent_neurons(model, x, batch=2)
    assert [size for _, size in after] == [6, 6, 2]
    assert before[0][0] < 3 <= after[0][0]
