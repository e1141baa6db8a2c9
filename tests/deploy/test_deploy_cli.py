"""export / run / verify on a tiny SNN trained with the project's own protocol."""

import re

import numpy as np
import pytest
from deploy_nets import run_from_a_pty_board


def test_export_run_and_verify(trained_run, tmp_path, capfd):
    from lava_proprio.cli import main
    from lava_proprio.deploy import read_model_info

    data, run_dir = trained_run
    model = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(model)]) == 0
    info = read_model_info(model)
    assert info.class_names == ["object0", "object1", "object2"]
    assert info.channel_names == ["sensor0", "sensor1", "sensor2", "sensor3"]
    assert info.model_class == "HybridSNN" and info.sample_rate_hz == 350.0
    capfd.readouterr()

    assert main(["run", str(model), "--source", f"file:{data}:0-2", "--every", "100",
                 "--pause-ms", "10", "--realtime"]) == 0
    out = capfd.readouterr().out
    done = re.findall(r"trial +(\d+) +done after (\d+) ms: (\S+) .*label (\S+) (ok|WRONG)", out)
    assert [(int(t), int(ms)) for t, ms, *_ in done] == [(0, 300), (1, 300), (2, 300)]
    assert len(re.findall(r"t= +100 ms +class=", out)) == 3  # a live line per trial at 100 ms
    n_ok = sum(r[4] == "ok" for r in done)
    assert f"accuracy: {n_ok / 3:.3f} over 3 trials" in out
    m = re.search(r"overruns: (\d+) of (\d+) steps", out)
    assert m and int(m.group(2)) >= 900
    rate = float(re.search(r"([0-9.]+) steps/s", out).group(1))
    assert rate <= 1000 * 1.05  # paced at 1 kHz: never faster than the wall clock

    assert main(["verify", str(model), str(run_dir), str(data), "--trials", "3"]) == 0
    lines = capfd.readouterr().out.strip().splitlines()
    assert lines[-1] == "agreement: 1.0000"
    per_trial = [l for l in lines if l.startswith("trial ")]
    assert len(per_trial) == 3 and all(" agree " in l for l in per_trial)


def test_cli_errors_are_one_line(tmp_path, capfd):
    from lava_proprio.cli import main

    assert main(["export", str(tmp_path / "nope"), "--out", str(tmp_path / "m.net")]) == 1
    assert "no run directory" in capfd.readouterr().err
    (tmp_path / "m.net").write_bytes(b"")
    assert main(["run", str(tmp_path / "m.net"), "--source", "tcp://x"]) == 1
    assert "expected file:DATA.h5" in capfd.readouterr().err
    # a negative --every printed nothing between events, as 0 does; it is refused before the model is read
    assert main(["run", str(tmp_path / "m.net"), "--source", "file:d.h5:0", "--every", "-5"]) == 1
    assert "--every must be 0 (only events) or a positive number of ms, got -5" in capfd.readouterr().err


def test_run_from_a_serial_board(trained_run, tmp_path, capfd):
    _, run_dir = trained_run
    assert run_from_a_pty_board(run_dir, tmp_path, seconds=0.7) == 0
    out = capfd.readouterr().out
    assert "paced at 1 kHz" in out  # a live stream is always paced
    windows = re.findall(r"trial +(\d+) +done after (\d+) ms", out)
    assert [(int(k), int(ms)) for k, ms in windows] == [(0, 200), (1, 200), (2, 200)]
    assert "label" not in out  # no labels, no accuracy, from a live board


def test_run_plays_the_test_trials_of_the_models_run(trained_run, tmp_path, capfd):
    from lava_proprio.cli import main
    from lava_proprio.training import RunDir

    data, run_dir = trained_run
    model = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(model)]) == 0
    capfd.readouterr()
    assert main(["run", str(model), "--source", f"file:{data}:test", "--every", "0", "--pause-ms", "10"]) == 0
    out = capfd.readouterr().out
    played = [int(t) for t in re.findall(r"trial +(\d+) +done after", out)]
    assert sorted(played) == sorted(RunDir(run_dir).test_indices()) and played
    # a model without a recorded run says what to do instead
    from lava_proprio.deploy import export_blocks
    from lava_proprio.models import load_model

    bare = tmp_path / "bare.net"
    export_blocks(load_model(RunDir(run_dir).find_model(0, ["hybrid"])[0]).blocks, bare)
    assert main(["run", str(bare), "--source", f"file:{data}:test"]) == 1
    assert "list the trials instead of 'test'" in capfd.readouterr().err


def test_a_netx_replay_says_whether_its_pauses_bring_the_neurons_to_rest(trained_run, tmp_path, capfd):
    from lava_proprio.cli import main
    from lava_proprio.deploy import load_layers
    from lava_proprio.deploy.fixed_point import settle_steps

    data, run_dir = trained_run
    model = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(model)]) == 0
    settle = settle_steps(load_layers(model))
    for pause, says in [(10, f"after 10 ms of decay (--pause-ms {settle} brings them to rest)"),
                        (settle, f"netx: {settle} ms pauses bring every neuron to rest")]:
        capfd.readouterr()
        assert main(["run", str(model), "--source", f"file:{data}:0-1", "--network", "netx", "--every", "0",
                     "--pause-ms", str(pause)]) == 0
        out = capfd.readouterr().out
        assert says in out, out
        assert len(re.findall(r"trial +\d+ +done after 300 ms", out)) == 2


def test_the_console_reporter_refuses_a_negative_interval_by_name():
    from lava_proprio.deploy.report import ConsoleReporter

    assert ConsoleReporter(["a", "b"], every=0).every == 0
    with pytest.raises(ValueError, match=r"^every must be at least 0, got -5$"):
        ConsoleReporter(["a", "b"], every=-5)
    with pytest.raises(ValueError, match=r"^every must be a whole number, got 2.5$"):
        ConsoleReporter(["a", "b"], every=2.5)
