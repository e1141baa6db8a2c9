"""The shared mechanisms behind the fault cases, one by one: the board-clock check, the
reading range, the output check, stale temporary files, the held Ctrl-C, InputError, the
dataset fingerprint, and the suite's own check for processes left behind."""

import os
import signal
import subprocess
import time

import numpy as np
import pytest

from lava_proprio.atomic import check_output, remove_stale_temporaries, replace_file
from lava_proprio.errors import InputError
from lava_proprio.sensors import LineParser, format_line
from lava_proprio.sensors.clock import BoardClock, BoardClockError
from lava_proprio.sensors.protocol import MAX_READING
from lava_proprio.sensors.stream import Sample


def _samples(timestamps_us, period_s=1 / 350):
    return [Sample(int(t), np.zeros(4), k * period_s, k) for k, t in enumerate(timestamps_us)]


def _feed(clock, samples):
    for s in samples:
        clock.check(s)


def test_board_clock_accepts_a_good_clock_and_names_each_fault():
    k = np.arange(400)
    _feed(BoardClock("b"), _samples(k * 1e6 / 350))                      # 1.1 s, true microseconds
    with pytest.raises(BoardClockError, match="went back from .* at sample 200"):
        _feed(BoardClock("b"), _samples(np.where(k < 200, k, k - 200) * 1e6 / 350))
    with pytest.raises(BoardClockError, match="stuck at 5 us"):
        _feed(BoardClock("b"), _samples(np.full(400, 5)))
    with pytest.raises(BoardClockError, match="milliseconds"):
        _feed(BoardClock("b"), _samples(k * 1e3 / 350))
    # A burst of buffered lines (board time runs ahead of the host's) is not a clock fault.
    burst = [Sample(int(t), np.zeros(4), 0.001 * j / 400, j) for j, t in enumerate(k * 1e6 / 350)]
    _feed(BoardClock("b"), burst)
    # Nor is a host that stalls for 1 s after the first sample (the lines wait in the buffer and
    # then arrive 1 s late, 2.9 ms of board time on): the pace is judged from the late sample on ...
    late = [Sample(int(t), np.zeros(4), 0.0 if j == 0 else 1.09 + (j - 1) / 350, j)
            for j, t in enumerate(k * 1e6 / 350)]
    _feed(BoardClock("b"), late)
    # ... where a clock counting milliseconds still shows
    late_ms = [Sample(int(t), np.zeros(4), 0.0 if j == 0 else 1.09 + (j - 1) / 350, j)
               for j, t in enumerate(k * 1e3 / 350)]
    with pytest.raises(BoardClockError, match="milliseconds"):
        _feed(BoardClock("b"), late_ms)


def test_readings_beyond_the_range_are_refused_at_the_line():
    p = LineParser(2)
    lines = format_line(1, [1.0, 2.0]) + format_line(2, [1e39, 2.0]) + format_line(3, [-MAX_READING, 2.0])
    got = p.feed(lines)
    assert [t for t, _ in got] == [1, 3]
    assert p.counts.malformed == 1 and "reading 1e+39 of channel 0 out of range" in p.last_error


def test_long_runs_of_bytes_are_parsed_in_linear_time():
    p = LineParser(4)
    line = format_line(7, [1, 2, 3, 4])
    data = (b"x" * 100_000 + b"\n" + line) * 20 + line * 5000
    t0 = time.perf_counter()
    assert len(p.feed(data)) == 5020
    assert time.perf_counter() - t0 < 2.0     # was a quadratic delete per line


def test_check_output_names_each_problem(tmp_path):
    assert check_output(tmp_path / "x.h5") == tmp_path / "x.h5"
    with pytest.raises(FileNotFoundError, match="folder .*nope does not exist"):
        check_output(tmp_path / "nope" / "x.h5")
    check_output(tmp_path / "nope" / "x.h5", make_parents=True)       # the writer would make it
    (tmp_path / "f").write_text("")
    with pytest.raises(NotADirectoryError, match="f is not a folder"):
        check_output(tmp_path / "f" / "x.h5", make_parents=True)
    with pytest.raises(IsADirectoryError):
        check_output(tmp_path)
    with pytest.raises(PermissionError, match="cannot write in folder /sys"):
        check_output("/sys/x.h5")
    assert sorted(os.listdir(tmp_path)) == ["f"]                        # the probe is gone


def test_stale_temporaries_of_dead_writers_go_on_the_next_write(tmp_path):
    target = tmp_path / "d.json"
    dead = tmp_path / ".d.json.999999999.abcdefgh.tmp"
    mine = tmp_path / f".d.json.{os.getpid()}.abcdefgh.tmp"
    other = tmp_path / ".e.json.999999999.abcdefgh.tmp"
    for p in (dead, mine, other):
        p.write_text("x")
    assert remove_stale_temporaries(target) == [dead]
    assert mine.exists() and other.exists()


def test_ctrl_c_during_a_write_is_held_until_the_file_is_whole(tmp_path):
    target = tmp_path / "x.txt"
    target.write_text("old")

    def fill(tmp):
        with open(tmp, "w") as fh:
            fh.write("new, ")
            os.kill(os.getpid(), signal.SIGINT)   # arrives half-way
            time.sleep(0.05)
            fh.write("complete")

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            replace_file(target, fill)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert target.read_text() == "new, complete"
    assert os.listdir(tmp_path) == ["x.txt"]


def test_input_error_names_file_field_trial_channel_line():
    e = InputError("non-finite reading", path="d.h5", field="raw", trial=3, channel=1)
    assert str(e) == "d.h5: field 'raw', trial 3, channel 1: non-finite reading"
    assert isinstance(e, ValueError) and (e.path, e.trial, e.reason) == ("d.h5", 3, "non-finite reading")
    assert str(InputError("bad line", line=7)) == "line 7: bad line"


def test_dataset_fingerprint_tells_datasets_apart_and_survives_a_move_and_re_encoding(tmp_path):
    import h5py

    from fault_cases import good_dataset
    from lava_proprio.data import encode_dataset, read_dataset
    from lava_proprio.data.fingerprint import dataset_fingerprint, fingerprint_differences

    path = good_dataset(tmp_path / "d.h5", n_trials=4)
    fp = dataset_fingerprint(read_dataset(path))
    assert fp["file"] == "d.h5" and fp["n_trials"] == 4 and fp["n_channels"] == 4 and len(fp["sha256"]) == 64
    assert dataset_fingerprint(read_dataset(path)) == fp                       # deterministic
    os.rename(path, tmp_path / "moved.h5")
    assert fingerprint_differences(fp, read_dataset(tmp_path / "moved.h5")) == []
    encode_dataset(tmp_path / "moved.h5", progress=False)                    # spikes rewritten in place
    assert fingerprint_differences(fp, read_dataset(tmp_path / "moved.h5")) == []
    with h5py.File(tmp_path / "moved.h5", "r+") as h:                          # one reading of trial 1
        h["raw"][1, 2, 5] += 1.0
    assert fingerprint_differences(fp, read_dataset(tmp_path / "moved.h5"))[0].startswith(
        "other labels, lengths or readings")
    other = read_dataset(good_dataset(tmp_path / "o.h5", n_trials=3, n_classes=3))
    assert fingerprint_differences(fp, other) == [
        "3 trials, not 4", "classes ['class0', 'class1', 'class2'], not ['class0', 'class1']"]


def test_processes_left_behind_are_found_and_killed():
    from fault_cases import _left_behind

    # a command that exits and leaves a child running in its process group
    p = subprocess.Popen(["sh", "-c", "sleep 30 & echo $!"], stdout=subprocess.PIPE, text=True,
                         start_new_session=True)
    orphan = int(p.stdout.readline())
    p.wait()
    left = _left_behind(p.pid, timeout_s=0.5)
    assert [int(x.split()[0]) for x in left] == [orphan] and "sleep 30" in left[0]
    time.sleep(0.2)
    assert _left_behind(p.pid, timeout_s=0.0) == []                             # killed


def test_a_runtime_that_does_not_answer_is_killed_after_the_stop_timeout():
    from lava.magma.core.run_configs import Loihi1SimCfg
    from lava.proc.lif.process import LIF

    from lava_proprio.sensors.graph import run_steps, stop_graph

    lif = LIF(shape=(1,))
    run_steps(lif, 5, Loihi1SimCfg())
    pids = [a.pid for a in lif.runtime._messaging_infrastructure.actors]
    for pid in pids:                   # frozen: STOP is never answered (a hung runtime)
        os.kill(pid, signal.SIGSTOP)
    t0 = time.monotonic()
    with pytest.raises(ChildProcessError, match="did not stop within 1 s; its processes were killed"):
        stop_graph(lif, timeout_s=1.0)
    assert time.monotonic() - t0 < 10
    assert len(pids) >= 2 and not any(os.path.exists(f"/proc/{pid}") for pid in pids)   # killed and reaped
    stop_graph(lif)                    # again (and Lava's own stop when lif goes): returns at once
