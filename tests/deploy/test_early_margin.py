"""Early decisions in the live run: a margin calibrated on the training trials at export, used by Lava.

A CUBA SNN is trained by the protocol on encoded grasps (the real spindle
encoder); ``export_netx`` calibrates the early-decision margin on the run's
training trials and stores it; ``build_graph`` (what ``lava-proprio run``
builds) hands it to the Decision, whose early flags then match the batch rule
with that margin.
"""

import numpy as np
import pytest

from lava_proprio.models.decision import leading


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    from lava_proprio.data import encode_dataset
    from lava_proprio.deploy import export_netx
    from lava_proprio.training.protocol import run_protocol
    from lava_proprio.training.synthetic import write_synthetic_dataset

    tmp = tmp_path_factory.mktemp("early")
    data = write_synthetic_dataset(tmp / "grasps.h5", n_per_class=10, n_classes=3, n_sensors=4, steps=600,
                                   with_spikes=False, raw_kind="grasp", seed=0)
    encode_dataset(data, progress=False)
    run_dir = tmp / "run"
    run_protocol(data, run_dir, models="cuba", epochs=15, repeats=1, hidden=(32, 32), lr=0.01, batch_size=8,
                 spike_draws=1, lr_schedule="cosine", progress=False, report=False, log=lambda *a, **k: None)
    return data, run_dir, export_netx(run_dir, tmp / "cuba.net")


def _train_outputs(data_path, run_dir):
    from lava_proprio.data import read_dataset
    from lava_proprio.models import load_model
    from lava_proprio.training.run_dir import RunDir

    data = read_dataset(data_path)
    train = np.sort(RunDir(run_dir).train_indices())
    model = load_model(RunDir(run_dir).model_path("cuba", 0))
    out = np.concatenate([o.numpy() for _, o in model.outputs(data.spikes[train])]) > 0
    return out, data.labels[train], data.spike_lengths[train]


def test_export_stores_the_margin_calibrated_on_the_training_trials(calibrated):
    from lava_proprio.deploy import read_model_info
    from lava_proprio.models.decision import calibrate_margin, early_decisions

    data_path, run_dir, model = calibrated
    info = read_model_info(model)
    out, y, lengths = _train_outputs(data_path, run_dir)
    want = calibrate_margin(out, y, lengths)
    assert info.decision == {**want, "calibrated_on": "training trials", "horizon": None}
    assert info.decision_horizon is None
    m = info.early_margin
    assert m is not None and m == want["margin"] and info.decision["trials"] == len(y) == 24
    # on the training trials, the early answers are right at least as often as the final decisions
    final = float((early_decisions(out, None, lengths)["decision"] == y).mean())
    early = early_decisions(out, m, lengths)
    assert float((early["answer"] == y).mean()) == info.decision["early_accuracy"] >= final > 0.5
    assert (early["early_step"] > 0).any()


def _integer_outputs(model, data_path, trials):
    """The exported network's output spikes (fixed point, the Lava network's) on the file's ``trials``."""
    from lava_proprio.data import read_dataset
    from lava_proprio.deploy import FixedPointNetwork, load_layers, read_model_info
    from lava_proprio.deploy.verify import encode_trials, network_input

    info = read_model_info(model)
    net = FixedPointNetwork(load_layers(model))
    spikes = encode_trials(read_dataset(data_path), trials, info)
    return np.stack([net.run(network_input(s, info)) for s in spikes])


def _run_decision(model, data_path, trials, merge, **graph_kwargs):
    """``(Decision parameters, results)`` of a real Lava run of ``build_graph`` over the file's ``trials``."""
    from lava_proprio.deploy.graph import build_graph

    g = build_graph(model, f"file:{data_path}:" + ",".join(map(str, trials)), pause_ms=20, merge_decision=merge,
                    **graph_kwargs)
    params = g.decision.proc_params["decision"] if merge else g.decision.proc_params
    try:
        g.run()
        return params, g.results()
    finally:
        g.stop()


@pytest.mark.parametrize("merge", [True, False], ids=["merged", "decision-process"])
def test_the_lava_decision_uses_the_stored_margin(calibrated, merge):
    from lava_proprio.data import read_dataset
    from lava_proprio.deploy import read_model_info
    from lava_proprio.models.decision import early_decisions

    data_path, _, model = calibrated
    info = read_model_info(model)
    # three trials of which at least one decides early (which ones do depends on the trained net)
    candidates = list(range(read_dataset(data_path).n_trials))
    early_step = early_decisions(_integer_outputs(model, data_path, candidates), info.early_margin)["early_step"]
    early, late = [t for t, e in zip(candidates, early_step) if e > 0], [t for t, e in zip(candidates, early_step) if e <= 0]
    assert early, "no trial decides early with the calibrated margin"
    trials = sorted((early[:2] + late[:1] + early[2:])[:3])
    outputs = _integer_outputs(model, data_path, trials)
    results = {}
    for margin in ("calibrated", None):
        params, res = _run_decision(model, data_path, trials, merge, margin=margin)
        assert params["margin"] == (info.early_margin if margin else None)
        results[margin] = res["history"]
    want = early_decisions(outputs, info.early_margin)
    hist = results["calibrated"]  # trial, label, decision, early_class, early_step, ...
    np.testing.assert_array_equal(hist[:, 2], want["decision"])
    np.testing.assert_array_equal(hist[:, 3], want["early_class"])
    np.testing.assert_array_equal(hist[:, 4], want["early_step"])
    assert (hist[:, 4] > 0).any()
    assert (results[None][:, 3] == -1).all() and (results[None][:, 2] == hist[:, 2]).all()


def test_run_cli_reports_the_calibrated_margin(calibrated, capsys):
    from lava_proprio.cli import main
    from lava_proprio.deploy import read_model_info

    data_path, _, model = calibrated
    info = read_model_info(model)
    assert main(["run", str(model), "--source", f"file:{data_path}:3", "--every", "0"]) == 0
    out = capsys.readouterr().out
    assert f"early decisions: at a margin of {info.early_margin} spikes, calibrated on 24 training trials" in out
    assert main(["run", str(model), "--source", f"file:{data_path}:3", "--margin", "off"]) == 0
    assert "early decisions: off" in capsys.readouterr().out


@pytest.fixture(scope="module")
def with_horizon(calibrated, tmp_path_factory):
    """The same trained network with a decision horizon of 300 steps (of 600), exported."""
    import shutil

    from lava_proprio.deploy import export_netx
    from lava_proprio.models import load_model
    from lava_proprio.training.run_dir import RunDir

    data_path, run_dir, _ = calibrated
    tmp = tmp_path_factory.mktemp("horizon")
    run = tmp / "run"
    shutil.copytree(run_dir, run)
    path = RunDir(run).model_path("cuba", 0)
    model = load_model(path)
    model.decision_horizon_.fill_(300)
    model.save(path, metadata=model.metadata)
    return data_path, run, export_netx(run, tmp / "cuba-300.net")


def test_export_records_the_horizon_and_calibrates_the_margin_within_it(with_horizon):
    from lava_proprio.deploy import read_model_info
    from lava_proprio.models.decision import calibrate_margin

    data_path, run_dir, model = with_horizon
    info = read_model_info(model)
    out, y, lengths = _train_outputs(data_path, run_dir)
    assert info.decision_horizon == 300
    assert info.decision == {**calibrate_margin(out, y, lengths, horizon=300), "calibrated_on": "training trials",
                             "horizon": 300}


@pytest.mark.parametrize("merge", [True, False], ids=["merged", "decision-process"])
def test_the_lava_decision_counts_up_to_the_horizon(with_horizon, merge):
    from lava_proprio.deploy import read_model_info
    from lava_proprio.models.decision import early_decisions

    data_path, _, model = with_horizon
    info = read_model_info(model)
    trials = [0, 11, 22]
    outputs = _integer_outputs(model, data_path, trials)
    # the horizon matters: the network fires after step 300 on these trials
    assert outputs[..., 300:].sum() > 0
    params, res = _run_decision(model, data_path, trials, merge)
    assert params["horizon"] == 300
    np.testing.assert_array_equal(res["counts"], outputs[..., :300].sum(axis=-1))
    want = early_decisions(outputs, info.early_margin, horizon=300)
    np.testing.assert_array_equal(res["history"][:, 2], want["decision"])
    np.testing.assert_array_equal(res["history"][:, 4], want["early_step"])
    assert (res["history"][:, 4] <= 300).all()


def test_verify_and_run_count_up_to_the_horizon(with_horizon, capsys):
    from lava_proprio.cli import main
    from lava_proprio.deploy.verify import verify

    data_path, run_dir, model = with_horizon
    rep = verify(model, run_dir, data_path, trials=3)
    # torch's counts up to the horizon, spike for spike (Lava counted none after it)
    assert rep.exact_counts == 1.0 and rep.agreement == 1.0
    # both sides decide by the library's rule (a silent trial is no class, not class 0)
    np.testing.assert_array_equal(rep.torch_class, leading(rep.torch_counts)[0])
    np.testing.assert_array_equal(rep.lava_class, leading(rep.lava_counts)[0])
    assert (rep.steps_lava > 300).all()
    assert main(["run", str(model), "--source", f"file:{data_path}:3", "--every", "0"]) == 0
    assert "the output spikes of each trial's first 300 ms (the model's decision horizon)" in capsys.readouterr().out
