"""The main job: its stages, its failure messages and the README results it writes."""

import json
from pathlib import Path

import pytest

from lava_proprio import demo
from lava_proprio.data import DatasetFile


def test_a_failing_stage_is_named_with_its_reason(tmp_path, capsys):
    # A dataset file that is not HDF5 cannot be encoded: the encode stage must fail and say so.
    data = tmp_path / "broken.h5"
    data.write_text("not an HDF5 file")
    stages = demo.demo_stages(data, tmp_path / "run", 2, 1, 1, 1, 1)
    encode = next(s for s in stages if s.name == "encode")
    with pytest.raises(demo.StageError, match="stage 'encode' failed"):
        demo.run_stage(encode, fresh=False)
    assert "broken.h5" in capsys.readouterr().err


def test_finished_stages_are_reused_unless_fresh(tmp_path):
    data = tmp_path / "d.h5"
    stages = {s.name: s for s in demo.demo_stages(data, tmp_path / "run", 2, 1, 1, 1, 1)}
    assert not stages["simulate"].done()
    from lava_proprio.training.synthetic import write_synthetic_dataset

    write_synthetic_dataset(data, n_per_class=2, n_classes=2)
    assert stages["simulate"].done()
    assert stages["encode"].done() == DatasetFile(data).has_spikes
    logs = []
    assert demo.run_stage(stages["simulate"], fresh=False, log=lambda *a, **k: logs.append(a[0])) is None
    assert "reusing" in logs[0]


def _fake_run(run_dir: Path, accuracy: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir.mkdir()
    (run_dir / "results.md").write_text(f"# Object classification accuracy\n\n| Model | acc |\n|---|---|\n| hybrid | {accuracy} |\n")
    (run_dir / "demo_times.json").write_text(json.dumps({"simulate": None, "train": 12.5, "total": 60.0}))
    fig = plt.figure()
    fig.savefig(run_dir / "accuracy_over_time.png")
    plt.close(fig)


def test_update_readme_replaces_only_the_results_section(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- demo-results:start -->\nold\n<!-- demo-results:end -->\noutro\n")
    _fake_run(tmp_path / "run", "42.0%")
    demo.update_readme(tmp_path / "run", readme, tmp_path / "figs")
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith("outro\n")
    assert "old" not in text and "| hybrid | 42.0% |" in text
    assert "train 12.5" in text and "simulate reused from an earlier run" in text  # not "0.0 s"
    assert (tmp_path / "figs" / "demo_accuracy_over_time.png").exists()
    first = text
    demo.update_readme(tmp_path / "run", readme, tmp_path / "figs")
    assert readme.read_text() == first  # idempotent


def test_update_readme_refuses_a_readme_without_markers(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("no markers here\n")
    _fake_run(tmp_path / "run", "1%")
    with pytest.raises(ValueError, match="markers"):
        demo.update_readme(tmp_path / "run", readme, tmp_path / "figs")
    assert readme.read_text() == "no markers here\n"


def test_whole_demo_end_to_end_in_the_default_run(tmp_path, capfd):
    # every stage at the smallest size (about 40 s on 2 cores): simulate, encode, train all five
    # models, export, verify torch against Lava, run live decisions
    out, data = tmp_path / "run", tmp_path / "demo.h5"
    args = ["--out", str(out), "--data", str(data), "--trials-per-object", "2", "--epochs", "1",
            "--hidden", "8,8", "--verify-trials", "1", "--run-trials", "1"]
    assert demo.main(args) == 0
    printed = capfd.readouterr().out
    assert DatasetFile(data).has_spikes
    results = json.loads((out / "results.json").read_text())
    assert set(results["model_keys"]) == {"hybrid", "cuba", "lstm", "knn-raw", "knn-spike"}
    for key in results["model_keys"]:
        assert (out / key / "repeat_0" / "model.pt").is_file()
    assert (out / "hybrid.net").is_file() and (out / "results.md").read_text().strip()
    assert "agreement: 1.0000" in printed  # verify: the Lava graph decides as torch does
    assert "done after" in printed  # run: the live graph finished its trial
    times = json.loads((out / "demo_times.json").read_text())
    assert set(times) >= {"simulate", "encode", "train", "export", "verify", "run", "total"}


@pytest.mark.slow
def test_whole_demo_at_a_tiny_size(tmp_path):
    out, data = tmp_path / "run", tmp_path / "demo.h5"
    args = ["--out", str(out), "--data", str(data), "--trials-per-object", "2", "--epochs", "1", "--hidden", "8,8",
            "--verify-trials", "1", "--run-trials", "1"]
    assert demo.main(args) == 0
    results = json.loads((out / "results.json").read_text())
    assert set(results["model_keys"]) == {"hybrid", "cuba", "lstm", "knn-raw", "knn-spike"}
    assert (out / "hybrid.net").exists()
    times = json.loads((out / "demo_times.json").read_text())
    assert set(times) >= {"simulate", "encode", "train", "export", "verify", "run", "total"}


def test_a_dataset_of_another_population_is_encoded_again_and_the_old_run_kept(tmp_path, monkeypatch):
    # an older demo's dataset, one spindle per sensor: the demo's encode stage (four spindles) is
    # not done there, and once it has run, the run trained on the old spikes is moved aside
    from lava_proprio.data import encode_dataset
    from lava_proprio.training.synthetic import write_synthetic_dataset

    data, out = tmp_path / "d.h5", tmp_path / "run"
    write_synthetic_dataset(data, n_per_class=2, n_classes=2, steps=200, with_spikes=False)
    encode_dataset(data, progress=False)
    stages = {s.name: s for s in demo.demo_stages(data, out, 2, 1, 1, afferents_per_sensor=4, gamma_spread=20.0)}
    assert not stages["encode"].done()
    assert "--afferents-per-sensor 4 --gamma-spread 20" in stages["encode"].command
    out.mkdir()
    (out / "results.json").write_text("{}")  # stands for the old run
    ran = []

    def fake_run_stage(stage, fresh, log=print):
        if stage.name == "encode":
            encode_dataset(data, afferents_per_sensor=4, gamma_spread=20.0, progress=False)
        if stage.name in ("simulate",) and not fresh:
            return None  # reused
        ran.append((stage.name, fresh, sorted(p.name for p in out.iterdir())))
        return 1.0

    monkeypatch.setattr(demo, "run_stage", fake_run_stage)
    assert demo.main(["--out", str(out), "--data", str(data), "--trials-per-object", "2"]) == 0
    assert stages["encode"].done()
    assert [name for name, *_ in ran] == ["encode", "train", "export", "verify", "run"]
    train = next(r for r in ran if r[0] == "train")
    assert train[1] is True and train[2] == []  # redone, in an empty run directory
    assert json.loads((tmp_path / "run.old" / "results.json").read_text()) == {}
