"""run_protocol, the train/report CLI, checkpoints and resume."""

import json
import re

import numpy as np
import pytest
import torch

from lava_proprio.cli import main
from lava_proprio.data import read_dataset
from lava_proprio.models import CubaSNN, HybridSNN, load_model
from lava_proprio.cli.train import PRESET_CHOICES
from lava_proprio.models.snn import CPU_NETWORK, PAPER_NETWORK
from lava_proprio.training import run_protocol, train_torch
from lava_proprio.training.protocol import PRESETS, resolve_preset, snn_loss_line
from lava_proprio.training.synthetic import timing_spikes, write_synthetic_dataset

KEYS = ["hybrid", "cuba", "lstm", "knn-raw", "knn-spike"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_synthetic_dataset(tmp_path_factory.mktemp("data") / "syn.h5", n_per_class=10,
                                   n_classes=3, n_sensors=2, steps=200)


@pytest.fixture(scope="module")
def run(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "RUN"
    code = main(["train", dataset, "--model", "all", "--epochs", "2", "--repeats", "2", "--out", str(out),
                 "--hidden", "8,8", "--batch-size", "8", "--lr", "0.01", "--limit-per-class", "8", "--quiet"])
    assert code == 0
    return out


def test_run_dir_layout_and_split(run, dataset):
    split = json.loads((run / "split.json").read_text())
    assert split["seed"] == 0
    train, test = split["train"], split["test"]
    assert not set(train) & set(test)
    labels = read_dataset(dataset, spikes=False).labels
    # --limit-per-class 8: the first 8 trials of each class, 80/20 per class
    used = sorted(train + test)
    assert used == sorted(np.concatenate([np.flatnonzero(labels == c)[:8] for c in range(3)]).tolist())
    assert [int((labels[test] == c).sum()) for c in range(3)] == [2, 2, 2]
    for key in KEYS:
        for k in range(2):
            rdir = run / key / f"repeat_{k}"
            cfg = json.loads((rdir / "config.json").read_text())
            assert cfg["model_key"] == key and cfg["dataset"] == dataset and cfg["seed"] == k
            assert cfg["label_names"] == ["object0", "object1", "object2"]
            assert cfg["channel_names"] == ["sensor0", "sensor1"]
            model = load_model(rdir / "model.pt")
            assert type(model).__name__ == cfg["model_class"]
            assert model.config() == cfg["kwargs"]
            if key in ("hybrid", "cuba", "lstm"):
                assert (rdir / "last.pt").is_file() and (rdir / "best.pt").is_file()
                assert len(json.loads((rdir / "history.json").read_text())) == 2
    for png in ["accuracy_over_time.png", "training_curves.png"] + [f"confusion_{k}.png" for k in KEYS]:
        assert (run / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_results_json_schema_and_values(run, dataset):
    res = json.loads((run / "results.json").read_text())
    assert res["dataset"] == dataset and res["split_seed"] == 0
    assert res["settings"]["epochs"] == 2 and res["settings"]["repeats"] == 2
    assert res["model_keys"] == KEYS
    for key in KEYS:
        r = res[key]
        assert len(r["accuracies"]) == 2
        assert r["accuracy_mean"] == pytest.approx(np.mean(r["accuracies"]))
        assert r["accuracy_std"] == pytest.approx(np.std(r["accuracies"]))
        aot = r["accuracy_over_time"]
        assert aot["t_ms"] == [100, 200] or aot["t_ms"] == [100, 200][: len(aot["t_ms"])]
        assert len(aot["mean"]) == len(aot["t_ms"])
        assert aot["mean"][-1] == pytest.approx(r["accuracy_mean"])
        # every repeat's accuracy is recomputable from its saved predictions
        for k in range(2):
            ev = json.loads((run / key / f"repeat_{k}" / "eval.json").read_text())
            assert r["accuracies"][k] == pytest.approx(np.mean(np.array(ev["predictions"]) == ev["labels"]))
    # the raw task is easy for kNN on raw curves; the spike task is timing-only
    assert res["knn-raw"]["accuracy_mean"] >= 0.8


def test_results_md_has_ours_and_the_papers_column(run):
    md = (run / "results.md").read_text()
    assert "Paper, on its own recorded data" in md
    for name, paper in [("Proposed SNN (hybrid)", "79.3%"), ("SNN (CUBA)", "70.2%"), ("LSTM (Raw)", "58.5%"),
                        ("kNN (Raw)", "41.75%"), ("kNN (Spike)", "67.65%")]:
        line = next(l for l in md.splitlines() if l.startswith(f"| {name} |"))
        assert paper in line
    res = json.loads((run / "results.json").read_text())
    assert f"{100 * res['knn-raw']['accuracy_mean']:.1f}%" in md


def test_report_rebuilds_results_md_and_figures(run, capsys):
    md = (run / "results.md").read_text()
    (run / "results.md").unlink()
    (run / "accuracy_over_time.png").unlink()
    assert main(["report", str(run)]) == 0
    assert (run / "results.md").read_text() == md
    assert (run / "accuracy_over_time.png").is_file()
    assert main(["report", str(run / "nope")]) == 1
    assert "no results.json" in capsys.readouterr().err


def test_rerun_resumes_instead_of_retraining(run, dataset):
    kept = [run / key / f"repeat_{k}" / name for key in ("knn-raw", "cuba") for k in (0, 1)
            for name in ("model.pt", "eval.json")] + [run / "cuba" / "repeat_1" / "last.pt"]
    before = [p.stat().st_mtime_ns for p in kept]
    logs = []
    run_protocol(dataset, run, models="knn-raw,cuba", epochs=2, repeats=2, hidden=(8, 8), batch_size=8,
                 lr=0.01, limit_per_class=8, progress=False, log=logs.append)
    assert [p.stat().st_mtime_ns for p in kept] == before
    assert sorted(line for line in logs if "spike_draws" not in line) == sorted(f"{key} repeat {k}: already done, kept"
                                  for key in ("knn-raw", "cuba") for k in (0, 1))
    with pytest.raises(ValueError, match="different split"):
        run_protocol(dataset, run, models="knn-raw", epochs=1, repeats=1, seed=5, limit_per_class=8,
                     progress=False)


def test_resume_trains_again_a_repeat_trained_with_other_settings(dataset, tmp_path):
    tiny = dict(models="hybrid,cuba", epochs=1, repeats=1, hidden=(8, 8), batch_size=8, lr=0.01,
                limit_per_class=4, progress=False)

    def trained(out, **settings):
        logs = []
        run_protocol(dataset, out, log=logs.append, **{**tiny, **settings})
        models = {k: load_model(out / k / "repeat_0" / "model.pt") for k in ("hybrid", "cuba")}
        return models, [line for line in logs if "repeat 0:" in line and "test accuracy" not in line]

    def same(a, b):
        sa, sb = a.state_dict(), b.state_dict()
        return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)

    out = tmp_path / "run"
    first, _ = trained(out)
    fresh, _ = trained(tmp_path / "fresh", snn={"rf_decay": 0.02})
    # another resonator decay: the hybrid trains again, as a fresh run with it; CUBA, built without
    # resonators, is the same network and is kept
    changed, logs = trained(out, snn={"rf_decay": 0.02})
    assert logs == ["hybrid repeat 0: trained with other settings (snn.rf_decay: 0.01 -> 0.02), trained again "
                    "from scratch", "cuba repeat 0: already done, kept"]
    assert changed["hybrid"].rf_decay == 0.02 and same(changed["hybrid"], fresh["hybrid"])
    assert same(changed["cuba"], first["cuba"])
    results = json.loads((out / "results.json").read_text())
    assert results["settings"]["snn"]["rf_decay"] == 0.02
    recipe = json.loads((out / "hybrid" / "repeat_0" / "eval.json").read_text())["recipe"]
    assert recipe["snn"]["rf_decay"] == 0.02 and recipe["seed"] == 0 and recipe["batch_size"] == 8
    assert "rf_decay" not in json.loads((out / "cuba" / "repeat_0" / "eval.json").read_text())["recipe"]["snn"]
    # a CUBA-only setting trains CUBA alone again
    _, logs = trained(out, snn={"rf_decay": 0.02, "cuba.false_rate": 0.05})
    assert logs == ["hybrid repeat 0: already done, kept", "cuba repeat 0: trained with other settings "
                    "(snn.false_rate: 0.1 -> 0.05), trained again from scratch"]
    # an interrupted repeat (its checkpoints, no eval.json) of other settings is not resumed: the
    # 0.02 checkpoint trained on with rf_decay=0.01 would be neither network
    (out / "hybrid" / "repeat_0" / "eval.json").unlink()
    back, logs = trained(out, snn={"cuba.false_rate": 0.05})
    assert logs[0] == "hybrid repeat 0: trained with other settings (snn.rf_decay: 0.02 -> 0.01), trained again " \
                      "from scratch"
    assert same(back["hybrid"], first["hybrid"])
    # more epochs alone go on from the checkpoint: the first epoch is the one already trained
    history = json.loads((out / "hybrid" / "repeat_0" / "history.json").read_text())
    _, logs = trained(out, snn={"cuba.false_rate": 0.05}, epochs=2)
    assert logs[0] == "hybrid repeat 0: trained with other settings (epochs: 1 -> 2), goes on from its checkpoint"
    longer = json.loads((out / "hybrid" / "repeat_0" / "history.json").read_text())
    assert len(longer) == 2 and longer[0] == history[0]


def test_resume_judges_an_interrupted_training_by_its_checkpoints_recipe(dataset, tmp_path):
    tiny = dict(models="hybrid", repeats=1, hidden=(8, 8), batch_size=8, lr=0.01, limit_per_class=4,
                progress=False)

    def trained(out, **settings):
        logs = []
        run_protocol(dataset, out, log=logs.append, **{**tiny, **settings})
        model = load_model(out / "hybrid" / "repeat_0" / "model.pt")
        return model, [line for line in logs if "repeat 0:" in line and "test accuracy" not in line]

    out = tmp_path / "run"
    trained(out, epochs=1)
    path = out / "hybrid" / "repeat_0" / "eval.json"
    finished = path.read_text()
    # a training of another decay, interrupted: its recipe.json and checkpoints beside the finished
    # repeat's eval.json (the interrupted fit never wrote its own)
    trained(out, epochs=1, snn={"rf_decay": 0.02})
    path.write_text(finished)
    # more epochs of the finished recipe: the checkpoint is the other decay's, so nothing goes on from it
    longer, logs = trained(out, epochs=2)
    assert logs == ["hybrid repeat 0: trained with other settings (epochs: 1 -> 2; snn.rf_decay: 0.02 -> 0.01), "
                    "trained again from scratch"]
    fresh, _ = trained(tmp_path / "fresh", epochs=2)
    a, b = longer.state_dict(), fresh.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    # an interrupted training of this recipe goes on from its checkpoint, and says so for more epochs
    path.unlink()
    _, logs = trained(out, epochs=3)
    assert logs == ["hybrid repeat 0: trained with other settings (epochs: 2 -> 3), goes on from its checkpoint"]
    history = json.loads((out / "hybrid" / "repeat_0" / "history.json").read_text())
    assert len(history) == 3
    assert history[:2] == json.loads((tmp_path / "fresh" / "hybrid" / "repeat_0" / "history.json").read_text())


def test_resume_keeps_a_repeat_recorded_before_a_parameter_existed_at_its_default(dataset, tmp_path):
    tiny = dict(models="hybrid", epochs=1, repeats=1, hidden=(8, 8), batch_size=8, lr=0.01,
                limit_per_class=4, progress=False)
    out = tmp_path / "run"
    run_protocol(dataset, out, **tiny)
    repeat = out / "hybrid" / "repeat_0"

    def resumed(dropped):  # the repeat as an older library recorded it, without the parameter `dropped`
        ev, recipe = json.loads((repeat / "eval.json").read_text()), json.loads((repeat / "recipe.json").read_text())
        del ev["recipe"]["snn"][dropped], recipe["snn"][dropped]
        (repeat / "eval.json").write_text(json.dumps(ev))
        (repeat / "recipe.json").write_text(json.dumps(recipe))
        logs = []
        run_protocol(dataset, out, log=logs.append, **tiny)
        return [line for line in logs if "repeat 0:" in line and "test accuracy" not in line]

    # a parameter added since, at the constructor's default: the network it was built with then
    assert resumed("rf_dynamics_lr_scale") == ["hybrid repeat 0: already done, kept"]
    # the preset's value of a parameter the old recipe lacks (rf_decay: the constructor's 0.005) differs
    assert resumed("rf_decay") == ["hybrid repeat 0: trained with other settings (snn.rf_decay: unset -> 0.01), "
                                   "trained again from scratch"]


def test_resume_trains_again_the_models_of_spikes_encoded_again(dataset, tmp_path):
    import shutil

    from lava_proprio.data import encode_dataset

    path = tmp_path / "data.h5"
    shutil.copy(dataset, path)
    tiny = dict(models="cuba,knn-spike,knn-raw", epochs=1, repeats=1, hidden=(8, 8), batch_size=8,
                limit_per_class=4, progress=False, snn={"time_cells": 0}, spike_draws=1)
    run_protocol(str(path), tmp_path / "run", **tiny)
    first = json.loads((tmp_path / "run" / "results.json").read_text())["settings"]["spikes_fingerprint"]
    encode_dataset(str(path), progress=False)  # the same readings, the encoder's spikes in place of the file's
    logs = []
    run_protocol(str(path), tmp_path / "run", log=logs.append, **tiny)
    now = json.loads((tmp_path / "run" / "results.json").read_text())["settings"]["spikes_fingerprint"]
    assert first != now and len(now) == 16
    changed = f"trained with other settings (spikes_fingerprint: {first} -> {now}), trained again from scratch"
    lines = [line for line in logs if "repeat 0:" in line and "test accuracy" not in line]
    assert lines == [f"cuba repeat 0: {changed}", f"knn-spike repeat 0: {changed}", "knn-raw repeat 0: already done, kept"]
    recipe = json.loads((tmp_path / "run" / "knn-spike" / "repeat_0" / "eval.json").read_text())["recipe"]
    assert recipe["spikes_fingerprint"] == now
    assert "spikes_fingerprint" not in json.loads((tmp_path / "run" / "knn-raw" / "repeat_0" / "eval.json")
                                                   .read_text())["recipe"]


def test_a_model_kept_from_an_earlier_call_with_other_settings_is_named(dataset, tmp_path):
    tiny = dict(epochs=1, repeats=1, hidden=(8, 8), batch_size=8, limit_per_class=4, progress=False)
    out = tmp_path / "run"
    run_protocol(dataset, out, models="hybrid,cuba,knn-raw", lr=0.01, **tiny)
    logs = []
    run_protocol(dataset, out, models="hybrid", lr=0.005, log=logs.append, **tiny)
    results = json.loads((out / "results.json").read_text())
    # CUBA and kNN raw are kept as trained; CUBA, which reads the rate, is named, kNN raw is not
    assert results["model_keys"] == ["hybrid", "cuba", "knn-raw"]
    assert results["cuba"]["recipe"]["lr"] == 0.01 and results["hybrid"]["recipe"]["lr"] == 0.005
    assert results["other_settings"] == {"cuba": ["lr: 0.01 -> 0.005"]}
    assert any(line.startswith("cuba: kept from an earlier run") and "(lr: 0.01 -> 0.005)" in line for line in logs)
    assert not any(line.startswith("knn-raw: kept") for line in logs)
    note = "trained with other settings than the line above (its recipe -> this run's): SNN (CUBA) (lr: 0.01 -> 0.005)."
    assert note in (out / "results.md").read_text()
    assert main(["report", str(out)]) == 0 and note in (out / "results.md").read_text()
    # trained again with this call's settings, it is no longer named
    run_protocol(dataset, out, models="cuba", lr=0.005, **tiny)
    assert "other_settings" not in json.loads((out / "results.json").read_text())
    assert "Kept from an earlier run" not in (out / "results.md").read_text()


def test_train_torch_resume_matches_an_uninterrupted_run(tmp_path):
    x, y = timing_spikes(4, 2, 4, 60, spikes_per_channel=4, seed=0)

    def fresh():
        torch.manual_seed(3)
        return CubaSNN(4, 2, hidden=(6, 6))

    straight = fresh()
    h_straight = train_torch(straight, x, y, epochs=3, lr=0.01, batch_size=4, seed=1, progress=False,
                             checkpoint_dir=tmp_path / "a")
    first = fresh()
    train_torch(first, x, y, epochs=1, lr=0.01, batch_size=4, seed=1, progress=False,
                checkpoint_dir=tmp_path / "b")
    resumed = fresh()  # a new process would start from fresh weights too
    h_resumed = train_torch(resumed, x, y, epochs=3, lr=0.01, batch_size=4, seed=1, progress=False,
                            checkpoint_dir=tmp_path / "b")
    assert [h["epoch"] for h in h_resumed] == [0, 1, 2]
    assert h_resumed == h_straight
    for a, b in zip(straight.state_dict().values(), resumed.state_dict().values()):
        assert torch.equal(a, b)
    with pytest.raises(ValueError, match="already trained 3 epochs"):
        train_torch(fresh(), x, y, epochs=2, batch_size=4, progress=False, checkpoint_dir=tmp_path / "b")
    best = torch.load(tmp_path / "a" / "best.pt", weights_only=True)
    accs = [h["train_accuracy"] for h in h_straight]
    assert best["epoch"] == int(np.argmax(accs))


def test_cosine_schedule_decays_per_epoch_and_resumes_on_the_same_rates(tmp_path):
    from lava_proprio.models.fitting import epoch_learning_rate

    x, y = timing_spikes(4, 2, 4, 60, spikes_per_channel=4, seed=0)

    def fresh():
        torch.manual_seed(3)
        return CubaSNN(4, 2, hidden=(6, 6))

    kw = dict(epochs=4, lr=0.02, batch_size=4, seed=1, progress=False, lr_schedule="cosine")
    straight = train_torch(fresh(), x, y, **kw)
    lrs = [h["lr"] for h in straight]
    assert lrs[0] == 0.02 and all(a > b for a, b in zip(lrs, lrs[1:]))
    assert lrs == pytest.approx([0.02 * (1 + np.cos(np.pi * e / 4)) / 2 for e in range(4)])
    assert lrs[-1] < 0.15 * 0.02  # the last epoch takes small steps
    train_torch(fresh(), x, y, **{**kw, "epochs": 2}, checkpoint_dir=tmp_path)
    resumed = train_torch(fresh(), x, y, **kw, checkpoint_dir=tmp_path)
    # epochs 0-1 under a 2-epoch schedule differ from the 4-epoch one, so compare the
    # rates a resumed run uses with what the schedule gives for its own epochs
    assert [h["lr"] for h in resumed[2:]] == [epoch_learning_rate(0.02, e, 4, "cosine") for e in (2, 3)]
    constant = train_torch(fresh(), x, y, **{**kw, "lr_schedule": "constant"})
    assert [h["lr"] for h in constant] == [0.02] * 4
    with pytest.raises(ValueError, match="lr_schedule must be one of constant, cosine"):
        train_torch(fresh(), x, y, **{**kw, "lr_schedule": "step"})


def test_lr_warmup_raises_the_rate_over_the_first_steps_and_resumes_on_the_same_rates(tmp_path, monkeypatch):
    from lava_proprio.models.fitting import WARMUP_SHARE, epoch_learning_rate

    applied = []  # the rate of every optimiser step, as Adam reads it
    step = torch.optim.Adam.step
    monkeypatch.setattr(torch.optim.Adam, "step", lambda self, *a, **k: (
        applied.append(self.param_groups[0]["lr"]), step(self, *a, **k))[1])
    x, y = timing_spikes(4, 2, 4, 60, spikes_per_channel=4, seed=0)
    assert len(y) == 8 and WARMUP_SHARE == 10

    def fresh(**kw):
        torch.manual_seed(3)
        return CubaSNN(4, 2, hidden=(6, 6), **kw)

    def rates_of(epochs, batch_size, warmup=None, model_warmup=3):
        applied.clear()
        train_torch(fresh(lr_warmup=model_warmup), x, y, epochs=epochs, lr=0.02, batch_size=batch_size, seed=1,
                    progress=False, lr_schedule="cosine", lr_warmup=warmup)
        return list(applied)

    r = [epoch_learning_rate(0.02, e, 10, "cosine") for e in range(10)]
    assert fresh(lr_warmup=3).config()["lr_warmup"] == 3
    # 10 epochs of 4 steps: the model's 3-step warm-up, then the cosine schedule's rates
    assert rates_of(10, 2) == pytest.approx([r[0] / 3, r[0] * 2 / 3] + [r[0]] * 2 + [r[1]] * 4 + [
        v for v in r[2:] for _ in range(4)])
    assert rates_of(10, 2, warmup=0)[:4] == pytest.approx([r[0]] * 4)  # the argument overrides the model's
    # at most a tenth of the run's 40 steps: 30 asked, 4 given
    assert rates_of(10, 2, warmup=30)[:5] == pytest.approx([r[0] / 4, r[0] / 2, r[0] * 3 / 4, r[0], r[1]])

    # a 12-step warm-up over epochs of 8 steps, interrupted in epoch 1: the resumed run
    # counts its steps from the run's start, and ends on the uninterrupted run's weights
    kw = dict(epochs=20, lr=0.02, batch_size=1, seed=1, progress=False, lr_schedule="cosine")
    applied.clear()
    straight = fresh(lr_warmup=12)
    train_torch(straight, x, y, **kw)
    uninterrupted = list(applied)
    second = epoch_learning_rate(0.02, 1, 20, "cosine")
    assert uninterrupted[7:13] == pytest.approx([0.02 * 8 / 12] + [second * k / 12 for k in (9, 10, 11, 12, 12)])
    killed = fresh(lr_warmup=12)
    held = killed.after_optimizer_step

    def stop_in_epoch_1():
        held()
        if len(applied) == 10:
            raise KeyboardInterrupt
    killed.after_optimizer_step = stop_in_epoch_1
    applied.clear()
    with pytest.raises(KeyboardInterrupt):
        train_torch(killed, x, y, **kw, checkpoint_dir=tmp_path)
    applied.clear()
    resumed = fresh(lr_warmup=12)
    train_torch(resumed, x, y, **kw, checkpoint_dir=tmp_path)
    assert applied == pytest.approx(uninterrupted[8:])
    for a, b in zip(straight.state_dict().values(), resumed.state_dict().values()):
        assert torch.equal(a, b)
    for value in (-1, 2.5, "30"):
        with pytest.raises(ValueError, match="lr_warmup"):
            fresh(lr_warmup=value)


def test_cli_lr_schedule_reaches_the_run(dataset, tmp_path):
    out = tmp_path / "cos"
    assert main(["train", dataset, "--model", "cuba", "--epochs", "3", "--repeats", "1", "--out", str(out),
                 "--hidden", "4,4", "--lr", "0.01", "--lr-schedule", "cosine", "--limit-per-class", "4",
                 "--quiet"]) == 0
    assert json.loads((out / "results.json").read_text())["settings"]["lr_schedule"] == "cosine"
    history = json.loads((out / "cuba" / "repeat_0" / "history.json").read_text())
    assert [round(h["lr"], 6) for h in history] == [0.01, 0.0075, 0.0025]
    assert "lr 0.01 (cosine decay)" in (out / "results.md").read_text()
    # the same run dir with the other schedule retrains instead of keeping the cosine repeat
    assert main(["train", dataset, "--model", "cuba", "--epochs", "3", "--repeats", "1", "--out", str(out),
                 "--hidden", "4,4", "--lr", "0.01", "--lr-schedule", "constant", "--limit-per-class", "4",
                 "--quiet"]) == 0
    history = json.loads((out / "cuba" / "repeat_0" / "history.json").read_text())
    assert [h["lr"] for h in history] == [0.01] * 3
    assert json.loads((out / "cuba" / "repeat_0" / "eval.json").read_text())["lr_schedule"] == "constant"
    assert "lr 0.01," in (out / "results.md").read_text()  # a constant rate needs no note


def test_cli_snn_options_reach_the_saved_models(run, dataset, tmp_path, capsys):
    # the shared run used the cpu preset: the same start for both SNNs (a fair ablation), but
    # for the first layer's initial scale, each neuron type's own (resonators 3, CUBA 1)
    defaults = {k: load_model(run / k / "repeat_0" / "model.pt") for k in ("hybrid", "cuba")}
    for key, model in defaults.items():
        gain = 3.0 if key == "hybrid" else 1.0
        assert (model.holds_balance, model.first_layer_gain, model.balance_gains) == (False, gain, {0: 3.0})
        assert model.n_clock == 24 and model.n_relays == min(24, model.hidden[0] // 2)
    out = tmp_path / "opts"
    assert main(["train", dataset, "--model", "hybrid,cuba", "--epochs", "1", "--repeats", "1", "--out", str(out),
                 "--hidden", "4,4", "--hold-balance", "off", "--input-gain", "2", "--limit-per-class", "4",
                 "--quiet"]) == 0
    for key in ("hybrid", "cuba"):
        model = load_model(out / key / "repeat_0" / "model.pt")
        assert (model.holds_balance, model.first_layer_gain) == (False, 2.0)
    settings = json.loads((out / "results.json").read_text())["settings"]
    assert (settings["snn"]["hold_balance"], settings["snn"]["input_gain"]) == (False, 2.0)
    with pytest.raises(SystemExit):
        main(["train", dataset, "--out", str(tmp_path / "bad"), "--input-gain", "0"])
    assert "expected a positive number or 'default', got '0'" in capsys.readouterr().err


def test_bad_configurations_fail_with_clear_messages(dataset, tmp_path, capsys):
    no_spikes = write_synthetic_dataset(tmp_path / "raw_only.h5", n_per_class=4, n_sensors=2, steps=100,
                                        with_spikes=False)
    with pytest.raises(ValueError, match="unknown model 'resnet'"):
        run_protocol(dataset, tmp_path / "r1", models="resnet")
    with pytest.raises(ValueError, match="epochs must be at least 1"):
        run_protocol(dataset, tmp_path / "r2", models="hybrid", epochs=0)
    # counts that int() would silently change are refused, naming the setting, before anything is made
    for name, bad in [("batch_size", 2.5), ("epochs", True), ("repeats", 1.5), ("spike_draws", "2"),
                      ("eval_every", 0.5)]:
        with pytest.raises(ValueError, match=f"{name} must be a whole number"):
            run_protocol(dataset, tmp_path / "r2b", models="hybrid", **{"epochs": 1, "limit_per_class": 2, name: bad})
        assert not (tmp_path / "r2b").exists()
    with pytest.raises(ValueError, match="batch_size must be a whole number"):
        CubaSNN(4, 2, hidden=(4, 4)).fit(np.zeros((2, 4, 10), np.float32), np.array([0, 1]), epochs=1,
                                         batch_size=2.5)
    with pytest.raises(ValueError, match=r"no encoded spikes, which hybrid needs; encode it first "
                                         r"\(`lava-proprio encode .*`"):
        run_protocol(no_spikes, tmp_path / "r3", models="hybrid", epochs=1)
    assert not (tmp_path / "r3").exists()  # nothing half-written
    for argv, msg in [
        (["--model", "resnet"], "unknown model"),
        (["--epochs", "0"], "epochs must be at least 1"),
        (["--model", "knn-spike", "--epochs", "1"], "no encoded spikes"),
    ]:
        data = no_spikes if "knn-spike" in argv else dataset
        assert main(["train", data, "--out", str(tmp_path / "cli"), *argv]) == 1
        assert msg in capsys.readouterr().err
    # a raw-only dataset is fine for the raw models
    res = run_protocol(no_spikes, tmp_path / "raw_ok", models="knn-raw", repeats=1, progress=False, log=lambda line: None)
    assert res["knn-raw"]["accuracies"]


def test_eval_every_evaluates_only_some_epochs_and_always_the_last(tmp_path):
    x, y = timing_spikes(4, 2, 4, 60, spikes_per_channel=4, seed=0)
    torch.manual_seed(0)
    h = train_torch(CubaSNN(4, 2, hidden=(6, 6)), x, y, epochs=5, eval_data=(x, y), eval_every=2,
                    batch_size=4, progress=False, checkpoint_dir=tmp_path)
    assert ["eval_accuracy" in r for r in h] == [False, True, False, True, True]
    best = torch.load(tmp_path / "best.pt", weights_only=True)
    assert best["epoch"] in (1, 3, 4)
    with pytest.raises(ValueError, match="eval_every"):
        train_torch(CubaSNN(4, 2, hidden=(6, 6)), x, y, epochs=1, eval_every=0, progress=False)


def test_how_often_the_test_split_is_evaluated_does_not_change_the_trained_model():
    # the cpu preset evaluates every 5 epochs to save time: the result must be the same network
    x, y = timing_spikes(4, 2, 4, 60, spikes_per_channel=4, seed=0)
    weights, curves = [], []
    for every in (1, 3):
        torch.manual_seed(0)
        model = CubaSNN(4, 2, hidden=(6, 6))
        h = train_torch(model, x, y, epochs=4, lr=0.02, eval_data=(x, y), eval_every=every, batch_size=4,
                        progress=False, seed=2)
        weights.append({k: v.clone() for k, v in model.state_dict().items()})
        curves.append([r["train_loss"] for r in h])
    assert curves[0] == curves[1] and len(set(curves[0])) > 1  # it trained, identically
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert resolve_preset("cpu")["eval_every"] == 5 and resolve_preset("paper")["eval_every"] == 1
    assert resolve_preset("cpu", eval_every=2)["eval_every"] == 2


def test_lava_still_imports_after_training_in_the_same_process():
    # tqdm's first bar fixes multiprocessing's start method; Lava's import then
    # fails unless training imported Lava first. Needs a fresh interpreter.
    import subprocess
    import sys

    code = (
        "from lava_proprio.models import CubaSNN\n"
        "from lava_proprio.training.synthetic import timing_spikes\n"
        "x, y = timing_spikes(2, 2, 4, 40, spikes_per_channel=2)\n"
        "CubaSNN(4, 2, hidden=(4, 4)).fit(x, y, epochs=1, progress=True)\n"
        "import lava.magma.core.process.process\n"
        "print('lava ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "lava ok" in out.stdout


def test_presets_and_neuron_parameters_reach_the_saved_models(dataset, tmp_path):
    # the paper preset with its schedule cut short; one neuron parameter overridden
    out = tmp_path / "paper"
    assert main(["train", dataset, "--model", "hybrid,cuba", "--preset", "paper", "--epochs", "1",
                 "--repeats", "1", "--hidden", "4,4", "--limit-per-class", "4", "--snn", "rf_period=20",
                 "--snn", "cuba_voltage_decay=0.03,0.01,0.002", "--snn", "cuba.cuba_threshold=1.5",
                 "--snn", "cuba.true_rate=0.6", "--out", str(out), "--quiet"]) == 0
    settings = json.loads((out / "results.json").read_text())["settings"]
    assert settings["preset"] == "paper" and settings["lr"] == 0.001 and settings["batch_size"] == 32
    assert settings["eval_every"] == 1
    assert settings["snn"]["rf_period"] == 20 and settings["snn"]["rf_decay"] == PAPER_NETWORK["rf_decay"]
    assert settings["snn"]["balance"] == {} and settings["snn"]["hidden"] == [4, 4]
    assert settings["snn"]["rate_window"] is None and "moving_window=None" in settings["loss"]["hybrid"]
    # each SNN's loss line from its own parameters: a true rate set for CUBA alone is CUBA's alone
    assert "true_rate=0.5," in settings["loss"]["hybrid"] and "true_rate=0.6," in settings["loss"]["cuba"]
    assert load_model(out / "cuba" / "repeat_0" / "model.pt").make_loss().true_rate == 0.6
    assert snn_loss_line({**settings["snn"], "rate_onset": 1 / 3}).endswith("the class named from 0.3333 of each trial on")
    assert snn_loss_line({**settings["snn"], "rate_onset": 2000}).endswith("the class named from step 2000 on")
    assert snn_loss_line({**settings["snn"], "rate_onset": 2000.0}).endswith("the class named from step 2000 on")
    hybrid = load_model(out / "hybrid" / "repeat_0" / "model.pt")
    # the trained network's own neurons, not the library's defaults, come back
    assert abs(float(hybrid.blocks[0].neuron.period[0]) - 20) < 0.5
    assert [round(float(b.neuron.voltage_decay) / 4096, 3) for b in hybrid.blocks[1:]] == [0.01, 0.002]
    cuba = load_model(out / "cuba" / "repeat_0" / "model.pt")
    assert [round(float(b.neuron.voltage_decay) / 4096, 3) for b in cuba.blocks] == [0.03, 0.01, 0.002]
    assert hybrid.balance_gains == {} and hybrid.first_layer_gain == 1.0
    # cuba.NAME reaches the CUBA network alone and is recorded as given
    assert settings["snn"]["cuba.cuba_threshold"] == 1.5 and settings["snn"]["cuba_threshold"] == 1.25
    assert cuba.config()["cuba_threshold"] == 1.5 and hybrid.config()["cuba_threshold"] == 1.25
    assert float(cuba.blocks[0].neuron.threshold) != float(hybrid.blocks[1].neuron.threshold)
    with pytest.raises(ValueError, match="cuba_voltage_decay"):  # one value per layer
        run_protocol(dataset, tmp_path / "bad", models="cuba", epochs=1, repeats=1, hidden=(4, 4),
                     limit_per_class=4, snn={"cuba_voltage_decay": [0.01, 0.002]}, progress=False)
    with pytest.raises(ValueError, match="unknown SNN parameter"):
        resolve_preset("cpu", snn={"rf_periods": 20})
    # a parameter for one network alone: KEY.NAME, checked as NAME is
    assert resolve_preset("cpu", snn={"cuba.balance": {0: 6}})["snn"]["cuba.balance"] == {0: 6}
    for bad in ("cuba.rf_periods", "lstm.balance", "cuba."):
        with pytest.raises(ValueError, match=rf"unknown SNN parameter\(s\): {re.escape(bad)}"
                                             rf"( \(did you mean '[a-z_]+'\?\))?;.*cuba\.NAME"):
            resolve_preset("cpu", snn={bad: 1})
    with pytest.raises(ValueError, match="unknown preset 'fast'; choose from paper, cpu"):
        resolve_preset("fast")
    with pytest.raises(ValueError, match=r"unknown preset 'cpuu' \(did you mean 'cpu'\?\)"):
        resolve_preset("cpuu")
    assert set(PRESETS) == set(PRESET_CHOICES)
    # the cpu preset trains the library's default network (CPU_NETWORK), explicit options on top
    assert resolve_preset("cpu")["snn"] == CPU_NETWORK
    assert resolve_preset("cpu", hidden=(8, 8))["snn"] == {**CPU_NETWORK, "hidden": [8, 8]}
    # the cpu preset's moving-window loss, and how to turn it off
    assert CPU_NETWORK["rate_window"] == 1000 and load_model(out / "cuba" / "repeat_0" / "model.pt").rate_window is None
    assert resolve_preset("cpu", snn={"rate_window": None})["snn"]["rate_window"] is None
    # ... which needs the preset's onset of the class's target off too, and the error says so
    with pytest.raises(ValueError, match="rate_onset=0 as well"):
        HybridSNN(8, 3, **resolve_preset("cpu", snn={"rate_window": None})["snn"])
    assert HybridSNN(8, 3, **resolve_preset("cpu", snn={"rate_window": None, "rate_onset": 0})["snn"]).rate_window is None


def test_a_setting_for_one_network_trains_that_network_as_the_shared_setting_does(dataset, tmp_path):
    # cuba.NAME in a run of both SNNs: CUBA bit for bit as with NAME for both, the hybrid as without
    tiny = dict(epochs=1, repeats=1, hidden=(8, 8), limit_per_class=4, batch_size=4, progress=False,
                spike_draws=1, log=lambda *_: None)

    def weights(name, models, snn):
        run_protocol(dataset, tmp_path / name, models=models, snn=snn, **tiny)
        return {k: load_model(tmp_path / name / k / "repeat_0" / "model.pt").state_dict() for k in models.split(",")}

    gain = {0: 6.0}
    per_network = weights("per_network", "hybrid,cuba", {"cuba.balance": gain})
    shared = weights("shared", "cuba", {"balance": gain})["cuba"]
    plain = weights("plain", "hybrid", {})["hybrid"]
    assert all(torch.equal(per_network["cuba"][k], shared[k]) for k in shared)
    assert all(torch.equal(per_network["hybrid"][k], plain[k]) for k in plain)
    other = weights("other_gain", "cuba", {})["cuba"]  # the gain changes CUBA: the test can fail
    assert not all(torch.equal(other[k], shared[k]) for k in shared)


def test_the_lstm_trains_at_its_own_batch_and_the_snns_at_theirs(dataset, tmp_path):
    # the cpu preset: SNNs at batch 4, the LSTM at the batch its size and rate were chosen at
    assert resolve_preset("cpu")["batch_size"] == 4 and resolve_preset("cpu")["lstm_batch_size"] == 8
    assert resolve_preset("paper")["lstm_batch_size"] == resolve_preset("paper")["batch_size"] == 32
    tiny = dict(models="cuba,lstm", epochs=1, repeats=1, hidden=(8, 8), limit_per_class=6, batch_size=4,
                progress=False, spike_draws=1)

    def trained(name, lstm_batch):
        out = tmp_path / name
        logs = []
        run_protocol(dataset, out, lstm_batch_size=lstm_batch, log=logs.append, **tiny)
        evals = {k: json.loads((out / k / "repeat_0" / "eval.json").read_text()) for k in ("cuba", "lstm")}
        weights = {k: load_model(out / k / "repeat_0" / "model.pt").state_dict() for k in ("cuba", "lstm")}
        return json.loads((out / "results.json").read_text())["settings"], evals, weights, logs

    s3, ev3, w3, logs3 = trained("b3", 3)
    s6, ev6, w6, _ = trained("b6", 6)
    assert (s3["batch_size"], s3["lstm_batch_size"]) == (4, 3) and s6["lstm_batch_size"] == 6
    assert (ev3["cuba"]["batch_size"], ev3["lstm"]["batch_size"], ev6["lstm"]["batch_size"]) == (4, 3, 6)
    assert "cuba " in logs3[0] and "at batch 3" in logs3[0] and "of each" in logs3[0]
    assert "batch 4 (the LSTM's 3)," in (tmp_path / "b3" / "results.md").read_text()
    # the LSTM's batch changes the LSTM only: CUBA is the same network bit for bit
    assert all(torch.equal(w3["cuba"][k], w6["cuba"][k]) for k in w3["cuba"])
    assert not all(torch.equal(w3["lstm"][k], w6["lstm"][k]) for k in w3["lstm"])
    # resuming with another LSTM batch retrains the LSTM (from scratch: as b6's) and keeps CUBA
    cuba_eval = tmp_path / "b3" / "cuba" / "repeat_0" / "eval.json"
    before = cuba_eval.stat().st_mtime_ns
    _, ev, w, logs = trained("b3", 6)
    assert cuba_eval.stat().st_mtime_ns == before and "cuba repeat 0: already done, kept" in logs
    assert ev["lstm"]["batch_size"] == 6 and all(torch.equal(w["lstm"][k], w6["lstm"][k]) for k in w6["lstm"])
    # and the CLI sets it
    assert main(["train", dataset, "--model", "lstm", "--epochs", "1", "--lstm-batch-size", "5",
                 "--limit-per-class", "4", "--out", str(tmp_path / "cli"), "--quiet"]) == 0
    assert json.loads((tmp_path / "cli" / "lstm" / "repeat_0" / "eval.json").read_text())["batch_size"] == 5
    for bad, msg in [(0, "at least 1"), (2.5, "a whole number"), (True, "a whole number")]:
        with pytest.raises(ValueError, match=f"lstm_batch_size must be {msg}"):
            run_protocol(dataset, tmp_path / "bad", lstm_batch_size=bad, **tiny)
    assert not (tmp_path / "bad").exists()


def test_progress_bar_shows_the_loss_per_trial_mid_epoch_and_at_its_end(capsys):
    """Mid-epoch the bar shows the epoch's running mean per trial, the unit of the epoch's train_loss."""
    import re

    x, y = timing_spikes(6, 2, 4, 60, spikes_per_channel=4, seed=0)
    torch.manual_seed(3)
    history = train_torch(CubaSNN(4, 2, hidden=(6, 6)), x, y, epochs=2, lr=0.01, batch_size=4, seed=1,
                          progress=True, accel=False)
    err = capsys.readouterr().err
    # each refresh prints the bar; the epoch's end adds acc= to the loss
    shown = [(re.search(r"loss=([0-9.e+-]+)", chunk).group(1), "acc=" in chunk)
             for chunk in err.split("\r") if "loss=" in chunk]
    ends = [i for i, (_, acc) in enumerate(shown) if acc and not shown[i - 1][1]]
    assert len(ends) == 2
    for epoch, i in enumerate(ends):
        assert shown[i][0] == f"{history[epoch]['train_loss']:.3g}"
        assert shown[i - 1][0] == shown[i][0]          # after the last batch: the same number


def test_train_logs_an_estimated_time_from_one_timed_batch_first(dataset, tmp_path):
    from lava_proprio.training import protocol

    logs = []
    run_protocol(dataset, tmp_path / "r", models="cuba,knn-raw,lstm", epochs=1, repeats=1, hidden=(8, 8),
                 batch_size=8, limit_per_class=8, progress=False, log=logs.append, spike_draws=1)
    assert logs[0].startswith("estimated training time: ")
    assert "cuba " in logs[0] and "lstm " in logs[0] and "knn" not in logs[0]
    assert "--preset cpu" not in logs[0]                    # a short run needs no pointer
    assert all("estimated" not in line for line in logs[1:])
    # the paper's 1000 epochs x 5 repeats on a CPU: hours, and a pointer to the CPU preset
    data = read_dataset(dataset)
    settings = {"hidden": [8, 8], "lstm_hidden": None, "weight_norm": False, "hold_balance": "default",
                "input_gain": "default", "window_ms": 100, "stride_ms": None, "lr": 1e-3, "lstm_lr": None,
                "device": "cpu", "batch_size": 8, "accel": True, "epochs": 200000, "eval_every": 1}
    specs = [protocol.RepeatSpec(run_dir=str(tmp_path / "r2"), key="cuba", repeat=k, seed=k,
                                 train=tuple(range(16)), test=tuple(range(16, 24)), dataset=str(dataset),
                                 settings=settings) for k in range(5)]
    lines = []
    total = protocol.estimate_training(data, specs, log=lines.append)
    assert total > 3600 and "--preset cpu" in lines[0] and "cuba" in lines[0]
    assert "one training after another)" in lines[0] and "side by side" not in lines[0]
    protocol.estimate_training(data, specs[:1], log=lines.append, executor="ray")
    assert "one training after another; Ray runs them side by side" in lines[1]
    assert protocol.estimate_fit_seconds(2.0, 80, 20, 32, 10, eval_every=5) == pytest.approx(
        2.0 * (10 * 3 + 3 * 1 / 3))
    assert protocol.format_duration(30) == "30 s" and protocol.format_duration(7200) == "2.0 h"
    assert protocol.format_duration(3 * 86400) == "3.0 days"


def test_figures_show_the_chance_line_on_top_and_whole_epochs(run):
    from lava_proprio.training.report import accuracy_over_time_figure, training_curves_figure

    results = json.loads((run / "results.json").read_text())
    ax = accuracy_over_time_figure(results).axes[0]
    chance = next(line for line in ax.get_lines() if line.get_label() == "chance")
    assert chance.get_ydata()[0] == pytest.approx(1 / 3)
    others = [a for a in ax.get_lines() + ax.collections if a is not chance]
    assert len(others) == 2 * len(KEYS) and chance.get_zorder() > max(a.get_zorder() for a in others)
    # a model at 0 or 1 is not drawn on the frame, and the legend covers no line
    low, high = ax.get_ylim()
    assert low < 0 and high > 1
    ax.figure.canvas.draw()
    assert ax.get_legend().get_window_extent().x0 > ax.get_window_extent().x1
    # every model's title fits its confusion figure, however few the classes
    from lava_proprio.training.report import confusion_figure

    for key in KEYS:
        fig = confusion_figure(results, key)
        fig.canvas.draw()
        box, title = fig.bbox, fig.axes[0].title.get_window_extent()
        assert box.x0 <= title.x0 and title.x1 <= box.x1, key
    fig = training_curves_figure(run, results)  # 2 epochs: matplotlib alone would tick 1.25, 1.5 ...
    # the test accuracy is drawn with markers: evaluated every few epochs, it may be a single point
    solid = [line for line in fig.axes[1].get_lines() if line.get_linestyle() == "-"]
    assert solid and all(line.get_marker() == "o" for line in solid)
    for ax in fig.axes:
        fig.canvas.draw()
        ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
        assert ticks and all(float(t).is_integer() for t in ticks), ticks


def test_trials_without_a_decision_are_counted_and_shown_in_the_confusion(run, dataset, tmp_path):
    from PIL import Image

    from lava_proprio.training.protocol import evaluate_model
    from lava_proprio.training.report import confusion_figure, plot_confusion, summarize

    data = read_dataset(dataset)
    x, y = np.asarray(data.spikes[:12], dtype=np.float32), np.asarray(data.labels[:12])
    torch.manual_seed(0)
    silent = CubaSNN(x.shape[1], data.n_classes, hidden=(8, 8), balance={}, cuba_threshold=1e6)
    ev = evaluate_model(silent, x, y)
    assert set(ev["predictions"]) == {-1}  # a threshold no input reaches: no output spike, no class
    assert np.sum(ev["confusion"]) == 0
    assert ev["undecided"] == [int((y == c).sum()) for c in range(data.n_classes)]
    # the rows of confusion + undecided count every trial, summed over repeats too
    both = summarize([ev, ev])
    assert both["undecided"] == [2 * n for n in ev["undecided"]]
    names = [f"c{i}" for i in range(data.n_classes)]
    def columns(results):
        assert Image.open(plot_confusion(results, "cuba", tmp_path / "c.png")).size[0] > 0
        return [t.get_text() for t in confusion_figure(results, "cuba").axes[0].get_xticklabels()]

    assert columns({"cuba": both, "label_names": names}) == names + ["no decision"]  # a column of its own
    decided = dict(ev, confusion=np.diag(ev["undecided"]).tolist(), undecided=[0] * data.n_classes)
    assert columns({"cuba": summarize([decided]), "label_names": names}) == names
    # a run's results.json carries the counts for every model
    res = json.loads((run / "results.json").read_text())
    for key in KEYS:
        r = res[key]
        per_class = np.sum(r["confusion"], axis=1) + np.asarray(r["undecided"])
        assert per_class.sum() == r["repeats"] * res["n_test"]


def test_a_resumed_sweep_refuses_another_dataset_of_the_same_shape(dataset, tmp_path, capsys):
    from lava_proprio.training.sweep import run_sweep

    other = write_synthetic_dataset(tmp_path / "other.h5", n_per_class=10, n_classes=3, n_sensors=2, steps=200,
                                    seed=1)  # same classes, trials and shape; other readings
    out = tmp_path / "SWEEP"
    tiny = dict(epochs=1, batch_size=8, limit_per_class=8, hidden=(8, 8), progress=False)
    run_sweep(dataset, out, "lr=0.01", model="cuba", **tiny)
    split = json.loads((out / "split.json").read_text())
    assert split["dataset_fingerprint"]["file"].endswith("syn.h5")
    before = (out / "sweep.json").read_bytes()
    assert main(["sweep", other, "--grid", "lr=0.01", "--model", "cuba", "--out", str(out), "--epochs", "1",
                 "--batch-size", "8", "--limit-per-class", "8", "--hidden", "8,8", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "not the dataset the run was trained on" in err and "other.h5" in err and "new --out" in err
    assert (out / "sweep.json").read_bytes() == before  # nothing of the first sweep was touched
    assert json.loads((out / "split.json").read_text()) == split


def test_a_low_fit_of_the_training_trials_is_recorded_and_named_as_the_repeat_lands(dataset, tmp_path):
    from lava_proprio.training.protocol import LOW_FIT, low_fit_note

    logs = []
    out = tmp_path / "r"
    run_protocol(dataset, out, models="cuba,knn-raw,lstm", epochs=1, repeats=1, hidden=(8, 8), batch_size=8,
                 limit_per_class=8, progress=False, log=logs.append, spike_draws=1, estimate=False)
    ev = json.loads((out / "cuba" / "repeat_0" / "eval.json").read_text())
    history = json.loads((out / "cuba" / "repeat_0" / "history.json").read_text())
    assert ev["last_epoch_train_accuracy"] == history[-1]["train_accuracy"]
    knn = json.loads((out / "knn-raw" / "repeat_0" / "eval.json").read_text())
    assert knn["last_epoch_train_accuracy"] is None      # no epochs, no note
    landed = {line.split(":")[0]: line for line in logs if ": test accuracy" in line}
    assert landed["cuba repeat 0"].endswith(low_fit_note(ev, "cuba"))
    assert "fitted only" not in landed["knn-raw repeat 0"]
    lstm = json.loads((out / "lstm" / "repeat_0" / "eval.json").read_text())
    assert landed["lstm repeat 0"].endswith(low_fit_note(lstm, "lstm"))
    # the note names the fit and the remedy below the limit, and is silent at and above it
    note = low_fit_note({"last_epoch_train_accuracy": 0.8125}, "hybrid")
    assert "fitted only 0.812 of its training trials" in note and "--epochs" in note
    assert low_fit_note({"last_epoch_train_accuracy": LOW_FIT}, "hybrid") == ""
    assert low_fit_note({"last_epoch_train_accuracy": 0.97}, "hybrid") == ""
    assert low_fit_note({}, "hybrid") == ""                          # eval.json written before the key existed
    assert "smaller --lstm-batch-size may" in low_fit_note({"last_epoch_train_accuracy": 0.5}, "lstm")
