"""The protocol and the sweep on a real embedded Ray (2 CPUs) against the local executor."""

import json
import multiprocessing
import shlex

import numpy as np
import pytest
import torch

ray = pytest.importorskip("ray")

from lava_proprio.cli import build_parser, main  # noqa: E402
from lava_proprio.training import run_protocol  # noqa: E402
from lava_proprio.training.executor import TaskError, ray_session, run_tasks, Task  # noqa: E402
from lava_proprio.training.synthetic import write_synthetic_dataset  # noqa: E402

TINY = dict(models="hybrid,lstm", epochs=2, repeats=2, hidden=(8, 8), batch_size=8, lr=0.01, limit_per_class=8,
            progress=False, report=False, estimate=False, spike_draws=1)  # synthetic spikes: no other draws
# torch's CPU sums depend on the thread count: same results need the same threads per training (Ray's default 1)
ONE_THREAD = dict(cpus_per_task=1)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_synthetic_dataset(tmp_path_factory.mktemp("data") / "syn.h5", n_per_class=8, n_classes=3,
                                   n_sensors=2, steps=200)


@pytest.fixture(scope="module")
def embedded_ray():
    """One embedded 2-CPU Ray for the module (run_protocol and run_sweep use a Ray already up); shut down after."""
    with ray_session(num_cpus=2):
        yield ray
    assert not ray.is_initialized()


@pytest.fixture(scope="module")
def local_run(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "RUN"
    threads = torch.get_num_threads()
    results = run_protocol(dataset, out, executor="local", **ONE_THREAD, **TINY)
    assert torch.get_num_threads() == threads  # the local executor gives the process its threads back
    return out, results


def _evals(run_dir, keys=("hybrid", "lstm"), repeats=2):
    return {(k, r): json.loads((run_dir / k / f"repeat_{r}" / "eval.json").read_text())
            for k in keys for r in range(repeats)}


def _same_results(a_dir, a, b_dir, b):
    for key in ("hybrid", "lstm"):
        assert a[key]["accuracies"] == b[key]["accuracies"]
        assert a[key]["accuracy_over_time"] == b[key]["accuracy_over_time"]
    ea, eb = _evals(a_dir), _evals(b_dir)
    for rep in ea:
        assert ea[rep]["torch_threads"] == eb[rep]["torch_threads"] == 1
        assert ea[rep]["predictions"] == eb[rep]["predictions"]
        assert ea[rep]["accuracy_over_time"] == eb[rep]["accuracy_over_time"]


def _start_method(_):
    return multiprocessing.get_start_method(allow_none=True)


# Ray workers cannot import this test module: ship its functions by value
ray.cloudpickle.register_pickle_by_value(__import__(__name__))


def test_ray_tasks_run_with_spawn_while_lava_keeps_fork_in_the_driver(embedded_ray):
    # importing lava_proprio imported Lava, which fixed 'fork' (here and in every worker that imports us);
    # a task runs with 'spawn', so nothing forks under Ray's threads, and the driver keeps Lava's 'fork'
    assert multiprocessing.get_start_method() == "fork"
    assert run_tasks(_start_method, [Task("probe", (0,))], executor="ray", progress=False) == ["spawn"]
    assert multiprocessing.get_start_method() == "fork"


def test_protocol_on_ray_equals_local(dataset, local_run, embedded_ray, tmp_path):
    local_dir, local = local_run
    out = tmp_path / "RUN"
    lines = []
    res = run_protocol(dataset, out, executor="ray", log=lines.append, **TINY)
    _same_results(local_dir, local, out, res)
    assert res["model_keys"] == ["hybrid", "lstm"]
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["hybrid"]["accuracies"] == local["hybrid"]["accuracies"]
    # each finished repeat's accuracy is reported as it lands
    assert sorted(line.split(":")[0] for line in lines) == [
        "hybrid repeat 0", "hybrid repeat 1", "lstm repeat 0", "lstm repeat 1"]

    # resume: only the missing repeat is launched, the others are kept as they are
    for name in ("eval.json", "last.pt", "best.pt", "model.pt"):
        (out / "lstm" / "repeat_1" / name).unlink()
    kept_mtime = (out / "hybrid" / "repeat_0" / "model.pt").stat().st_mtime_ns
    lines = []
    res = run_protocol(dataset, out, executor="ray", log=lines.append, **TINY)
    assert [line for line in lines if "already done" not in line] == [
        line for line in lines if line.startswith("lstm repeat 1: test accuracy")]
    assert len(lines) == 4 and sum("already done" in line for line in lines) == 3
    assert (out / "hybrid" / "repeat_0" / "model.pt").stat().st_mtime_ns == kept_mtime
    _same_results(local_dir, local, out, res)


def test_unwritable_run_dir_stops_the_run_with_the_reason(dataset, embedded_ray, tmp_path, capsys):
    out = tmp_path / "RUN"
    out.mkdir()
    (out / "lstm").write_text("not a directory")  # no repeat directory can be made under it
    code = main(["train", dataset, "--model", "lstm", "--epochs", "1", "--repeats", "1", "--limit-per-class", "8",
                 "--out", str(out), "--executor", "ray", "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    assert "lstm repeat 0 failed" in err and f"cannot write the run directory {out / 'lstm' / 'repeat_0'}" in err
    assert "shared filesystem" in err and "Traceback" not in err
    with pytest.raises(TaskError) as info:
        run_protocol(dataset, out, executor="ray", models="lstm", epochs=1, repeats=1, limit_per_class=8,
                     progress=False, report=False)
    assert isinstance(info.value.cause, OSError)


def test_sweep_of_four_points_on_ray_tune(dataset, embedded_ray, tmp_path, capsys):
    grid = "lr=0.01,0.003 hidden=8,8;16,16"
    base = ["--model", "hybrid", "--epochs", "2", "--batch-size", "8", "--limit-per-class", "8", "--quiet"]
    assert main(["sweep", dataset, "--grid", grid, "--out", str(tmp_path / "ray"), "--executor", "ray", *base]) == 0
    printed = capsys.readouterr().out
    assert main(["sweep", dataset, "--grid", grid, "--out", str(tmp_path / "local"), "--cpus-per-task", "1",
                 *base]) == 0
    capsys.readouterr()
    on_ray = json.loads((tmp_path / "ray" / "sweep.json").read_text())
    local = json.loads((tmp_path / "local" / "sweep.json").read_text())
    params = [p["params"] for p in on_ray["points"]]
    assert params == [{"lr": lr, "hidden": h} for lr in (0.01, 0.003) for h in ([8, 8], [16, 16])]
    acc = [p["val_accuracy"] for p in on_ray["points"]]
    assert acc == [p["val_accuracy"] for p in local["points"]]
    best = on_ray["best"]
    assert best["val_accuracy"] == max(acc) and best["point"] == int(np.argmax(acc))
    # scored on validation trials carved from the training trials, never the test split
    split = json.loads((tmp_path / "ray" / "split.json").read_text())
    assert not set(split["val"]) & set(split["test_not_used"]) and not set(split["fit"]) & set(split["val"])
    ev = json.loads((tmp_path / "ray" / "point_0" / "hybrid" / "repeat_0" / "eval.json").read_text())
    assert ev["test_indices"] == split["val"]
    # the best setting as a train command line that the train parser reads back
    assert best["command"] in printed
    args = build_parser().parse_args(shlex.split(best["command"])[1:])
    assert args.command == "train" and args.lr == best["params"]["lr"] and args.hidden == best["params"]["hidden"]
    assert args.epochs == 2 and args.batch_size == 8 and args.limit_per_class == 8
    md = (tmp_path / "ray" / "sweep.md").read_text()
    rows = [line for line in md.splitlines() if line.startswith("| ") and line[2].isdigit()]
    shown = [float(r.split("|")[5].split("%")[0]) for r in rows]
    assert len(rows) == 4 and shown == sorted(shown, reverse=True)
    assert (tmp_path / "ray" / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_grid_and_executor_fail_before_any_work(dataset, tmp_path, capsys):
    assert main(["sweep", dataset, "--grid", "momentum=0.9", "--out", str(tmp_path / "s")]) == 1
    assert "cannot sweep 'momentum'" in capsys.readouterr().err
    assert main(["sweep", dataset, "--grid", "hidden=8,8;8", "--out", str(tmp_path / "s")]) == 1
    assert "bad value '8'" in capsys.readouterr().err
    # a setting the model does not read would give identical points: the LSTM has its own batch and rate
    assert main(["sweep", dataset, "--grid", "batch_size=4,8", "--model", "lstm", "--out", str(tmp_path / "s")]) == 1
    err = capsys.readouterr().err
    assert "lstm does not read batch_size" in err and "lstm_batch_size" in err
    assert main(["sweep", dataset, "--grid", "window_ms=50,100", "--model", "knn-raw", "--out", str(tmp_path / "s")]) == 1
    assert "knn-raw does not read window_ms" in capsys.readouterr().err
    with pytest.raises(ValueError, match="cpus_per_task must be a positive number, got 0"):
        run_protocol(dataset, tmp_path / "r", executor="ray", cpus_per_task=0, **TINY)
    assert not (tmp_path / "s").exists() and not (tmp_path / "r").exists()


def test_a_cluster_address_where_nothing_answers_fails_at_once_naming_it(dataset, tmp_path):
    """Not after ray.init's minute-long wait for a GCS that is not there."""
    import socket
    import subprocess
    import sys
    import time

    from lava_proprio.training.executor import check_reachable

    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ConnectionError, match=rf"cannot join the Ray cluster at ray://127.0.0.1:{port}: nothing answers"):
        check_reachable(f"ray://127.0.0.1:{port}")
    check_reachable("local"), check_reachable("auto")  # left to Ray
    t0 = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "lava_proprio", "train", dataset, "--model", "knn-spike",
                          "--executor", "ray", "--ray-address", f"127.0.0.1:{port}", "--out", str(tmp_path / "r"),
                          "--quiet"], capture_output=True, text=True, timeout=120)
    assert run.returncode != 0 and time.monotonic() - t0 < 60
    assert f"cannot join the Ray cluster at 127.0.0.1:{port}: nothing answers" in run.stderr
