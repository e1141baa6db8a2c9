"""The protocol on a real Ray cluster (a head node on localhost), with a worker killed mid-task."""

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
psutil = pytest.importorskip("psutil")  # a dependency of ray

from lava_proprio.training import run_protocol  # noqa: E402
from lava_proprio.training.synthetic import write_synthetic_dataset  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
# long enough (a few seconds a repeat) to kill a worker while it trains
SETTINGS = dict(models="hybrid", epochs=12, repeats=2, hidden=(16, 16), batch_size=4, lr=0.01, limit_per_class=8,
                progress=False, report=False)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _task_title(proc) -> str:
    # Ray titles a worker after the task it runs ("ray::IDLE" between tasks)
    try:
        return " ".join(proc.cmdline()).split(" ")[0]
    except psutil.Error:
        return ""


@pytest.fixture
def head_node():
    """`ray start --head` on localhost (2 CPUs, its own temp dir); every process it started is stopped after.

    ``ray stop`` would stop every Ray on the machine; this stops only this cluster's processes.
    """
    port = _free_port()
    temp_dir = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths live under it
    # token authentication with the cluster's own token, shared by the head and the driver as on a real
    # cluster (Ray reads them when it is imported: the driver runs in a process of its own)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
           "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)}
    ray_cli = str(Path(sys.executable).with_name("ray"))
    head = subprocess.Popen(
        [ray_cli, "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
         "--object-store-memory=200000000", "--disable-usage-stats", f"--temp-dir={temp_dir}", "--block"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120
        while True:  # the GCS accepts connections once the head is up
            assert head.poll() is None, "ray start --head exited"
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.monotonic() < deadline, "the head node did not come up in 120 s"
                time.sleep(0.5)
        time.sleep(3)  # the raylet registers after the GCS listens
        yield head, f"127.0.0.1:{port}", env
    finally:
        try:
            procs = [psutil.Process(head.pid)] + psutil.Process(head.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            procs = []
        for p in procs:
            try:
                p.send_signal(signal.SIGTERM)
            except psutil.NoSuchProcess:
                pass
        _, alive = psutil.wait_procs(procs, timeout=10)
        for p in alive:
            p.kill()
        head.wait(timeout=15)
        shutil.rmtree(temp_dir, ignore_errors=True)


@pytest.mark.slow
def test_a_worker_killed_mid_task_is_retried_and_the_run_matches_local(head_node, tmp_path):
    head, address, env = head_node
    data = write_synthetic_dataset(tmp_path / "syn.h5", n_per_class=8, n_classes=3, n_sensors=2, steps=200)
    local = run_protocol(data, tmp_path / "local", executor="local", cpus_per_task=1, **SETTINGS)  # Ray's 1 thread

    # the driver: `lava-proprio train` joining the cluster by address (the auth token set in its environment)
    out = tmp_path / "cluster"
    driver = subprocess.Popen(
        [sys.executable, "-m", "lava_proprio", "train", data, "--model", "hybrid", "--epochs", "12",
         "--repeats", "2", "--hidden", "16,16", "--batch-size", "4", "--lr", "0.01", "--limit-per-class", "8",
         "--out", str(out), "--executor", "ray", "--ray-address", address, "--quiet"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    killed = None
    deadline = time.monotonic() + 240
    while killed is None and driver.poll() is None and time.monotonic() < deadline:
        # a repeat has checkpointed an epoch: its task is mid-training in a worker named after it
        if any(out.glob("hybrid/repeat_*/last.pt")):
            busy = [p for p in psutil.Process(head.pid).children(recursive=True)
                    if _task_title(p) == "ray::_call_in_worker"]
            if busy:
                busy[0].kill()
                killed = busy[0].pid
        time.sleep(0.2)
    try:
        stdout, stderr = driver.communicate(timeout=300)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert killed is not None, ("no task was caught mid-training", stderr[-2000:])
    assert driver.returncode == 0, stderr[-3000:]
    assert "hybrid     accuracy" in stdout
    res = json.loads((out / "results.json").read_text())
    assert res["hybrid"]["accuracies"] == local["hybrid"]["accuracies"]
    for k in range(2):
        a = json.loads((tmp_path / "local" / "hybrid" / f"repeat_{k}" / "eval.json").read_text())
        b = json.loads((out / "hybrid" / f"repeat_{k}" / "eval.json").read_text())
        assert a["predictions"] == b["predictions"] and a["accuracy_over_time"] == b["accuracy_over_time"]
        assert len(json.loads((out / "hybrid" / f"repeat_{k}" / "history.json").read_text())) == 12
