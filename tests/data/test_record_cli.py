"""`lava-proprio record` against the ESP32 emulator on a real pseudo-terminal."""

import io
import os
import signal
import threading
import time

import numpy as np
import pytest

from lava_proprio.cli import main
from lava_proprio.data import read_dataset
from lava_proprio.sensors.emulator import PtyEmulator


def _record(url, out, label, trials, *extra, duration="0.2", quiet=True):
    return main(["record", "--port", url, "--label", label, "--trials", str(trials), "--duration", duration,
                 "--out", str(out), *(["--quiet"] if quiet else []), *extra])


def _watch(path, n_trials, action):
    """Run ``action`` once ``path`` holds ``n_trials`` trials (polls the file as a reader would)."""
    def loop():
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                if os.path.exists(path) and read_dataset(path).n_trials >= n_trials:
                    time.sleep(0.15)   # well into the next trial
                    action()
                    return
            except (ValueError, OSError):
                pass
            time.sleep(0.02)
    t = threading.Thread(target=loop, daemon=True)
    t.start()
    return t


def _block_of(written, trial):
    """Where ``trial`` starts in the board's output; checks it is what the board sent, slot by slot.

    The emulator writes line k at k / 350 s; lines it corrupted on purpose are absent from
    ``written`` and must show up in the trial as the previous reading, held.
    """
    ts = np.array([t for t, _ in written])
    values = np.array([v for _, v in written])
    start = int(np.flatnonzero(np.all(np.isclose(values, trial[:, 0]), axis=1))[0])
    k0 = int(round(ts[start] * 350 / 1e6))
    line_of = {int(round(t * 350 / 1e6)): i for i, t in enumerate(ts)}
    row = start
    for j in range(trial.shape[1]):
        row = line_of.get(k0 + j, row)      # a corrupted line: the previous one is held
        np.testing.assert_allclose(trial[:, j], values[row], atol=1e-6)
    return start


def test_auto_records_appends_and_extends_classes(tmp_path):
    out = tmp_path / "rec.h5"
    with PtyEmulator(bad_checksum_every=17, garbage_every=23) as link:
        link.start()
        assert _record(link.url, out, "apple", 2, "--auto", "--pause", "0.05") == 0
        assert _record(link.url, out, "tennis ball", 1, "--auto") == 0
        written = list(link.emulator.values_written)
    d = read_dataset(out)
    assert d.n_trials == 3 and d.label_names == ["apple", "tennis ball"]
    np.testing.assert_array_equal(d.labels, [0, 0, 1])
    np.testing.assert_array_equal(d.lengths, [70, 70, 70])            # 0.2 s at 350 Hz
    assert d.sample_rate_hz == 350.0 and d.channel_names == ["thumb", "index", "middle", "ring"]
    assert d.attrs["kind"] == "recorded"
    # Each trial is a run of consecutive intact lines the board sent, in order.
    starts = [_block_of(written, d.trial(i)) for i in range(3)]
    assert starts[0] < starts[1] < starts[2]
    assert starts[1] - starts[0] >= 66
    sessions = d.attrs["settings"]["sessions"]
    assert [s["label"] for s in sessions] == ["apple", "tennis ball"]
    assert [t["index"] for t in sessions[0]["trials"]] == [0, 1]
    assert sessions[0]["trials"][0]["measured_rate_hz"] == pytest.approx(350.0, rel=0.01)
    assert sum(t["filled_samples"] for s in sessions for t in s["trials"]) > 0   # 1 line in 17 was bad
    np.testing.assert_allclose(d.calibration[:, 0], d.raw.min(axis=(0, 2)))


def test_enter_starts_each_trial_and_closed_stdin_stops_cleanly(tmp_path, monkeypatch, capsys):
    out = tmp_path / "enter.h5"
    with PtyEmulator() as link:
        link.start()
        monkeypatch.setattr("sys.stdin", io.StringIO("\n"))   # one Enter, then end of input
        rc = _record(link.url, out, "cup", 2, quiet=False)
    assert rc == 1
    err = capsys.readouterr().err
    assert "use --auto" in err
    assert "trial 1/2 'cup'" in err and "sample" in err      # the trial's progress bar
    assert read_dataset(out).n_trials == 1                     # the trial recorded is kept


def test_ctrl_c_loses_only_the_trial_in_progress(tmp_path, capsys):
    out = tmp_path / "int.h5"
    # A process started in the background inherits SIGINT ignored; Ctrl-C must raise here.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _interrupt_second_trial(out)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert "discarded" in capsys.readouterr().err
    d = read_dataset(out)
    assert d.n_trials == 1 and d.lengths.tolist() == [350]
    assert [p.name for p in tmp_path.iterdir()] == ["int.h5"]  # no temporary file left behind


def _interrupt_second_trial(out):
    with PtyEmulator() as link:
        link.start()
        _watch(str(out), 1, lambda: os.kill(os.getpid(), signal.SIGINT))
        rc = _record(link.url, out, "mug", 3, "--auto", "--pause", "0", duration="1.0")
    assert rc == 130


def test_unplugged_board_keeps_saved_trials(tmp_path, capsys):
    out = tmp_path / "unplug.h5"
    with PtyEmulator() as link:
        link.start()
        _watch(str(out), 2, link.close)
        rc = _record(link.url, out, "box", 4, "--auto", "--pause", "0", duration="0.6")
    assert rc == 1
    err = capsys.readouterr().err
    assert "disconnected" in err and "keeps 2 trials" in err
    assert read_dataset(out).n_trials == 2


def test_a_board_that_cannot_be_opened_writes_no_file_and_says_so(tmp_path, capsys):
    out = tmp_path / "never.h5"
    assert _record(str(tmp_path / "no-such-port"), out, "box", 1, "--auto") == 1
    err = capsys.readouterr().err
    assert "cannot open serial port" in err and f"nothing was written to {out}" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_mismatched_file_is_refused_before_recording(tmp_path, capsys):
    out = tmp_path / "m.h5"
    with PtyEmulator() as link:
        link.start()
        assert _record(link.url, out, "a", 1, "--auto") == 0
        assert _record(link.url, out, "a", 1, "--auto", "--channels", "3") == 1
        assert "has 4 channels" in capsys.readouterr().err
        assert _record(link.url, out, "a", 1, "--auto", "--rate", "100") == 1
    assert read_dataset(out).n_trials == 1


def test_ctrl_c_while_saving_keeps_the_trial(tmp_path, monkeypatch, capsys):
    """Ctrl-C during the save is held until the trial is on disk, then stops the session."""
    import lava_proprio.data as data_api

    real_append = data_api.append_trial

    def append_then_ctrl_c(*a, **k):
        os.kill(os.getpid(), signal.SIGINT)    # arrives while the trial is being written
        time.sleep(0.05)
        return real_append(*a, **k)

    monkeypatch.setattr(data_api, "append_trial", append_then_ctrl_c)
    out = tmp_path / "save.h5"
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with PtyEmulator() as link:
            link.start()
            rc = _record(link.url, out, "pear", 3, "--auto", "--pause", "0", duration="0.1")
    finally:
        signal.signal(signal.SIGINT, previous)
    assert rc == 130
    assert "interrupted: stopped; " in capsys.readouterr().err
    assert read_dataset(out).n_trials == 1


def test_board_stalling_mid_trial_loses_only_that_trial(tmp_path, capsys):
    out = tmp_path / "stall.h5"
    with PtyEmulator() as link:
        link.start()
        # once two trials are saved, the board stops sending in the middle of the third
        _watch(str(out), 2, lambda: link.emulator.hold(True))
        rc = _record(link.url, out, "jar", 4, "--auto", "--pause", "0", "--stall-timeout", "0.3",
                     duration="0.6")
        kept = read_dataset(out)
        assert rc == 1 and kept.n_trials == 2
        saved = [kept.trial(i).copy() for i in range(2)]
        err = capsys.readouterr().err
        assert "the trial in progress was discarded" in err and "keeps 2 trials" in err
        # the board comes back: recording goes on into the same file, the saved trials untouched
        link.emulator.hold(False)
        assert _record(link.url, out, "jar", 1, "--auto", duration="0.2") == 0
    d = read_dataset(out)
    assert d.n_trials == 3 and d.lengths.tolist() == [210, 210, 70]
    for i in range(2):
        np.testing.assert_array_equal(d.trial(i), saved[i])
    assert [p.name for p in tmp_path.iterdir()] == ["stall.h5"]
