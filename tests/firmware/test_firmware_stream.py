"""The board's core streaming over a pseudo-terminal into `record` and `run` (firmware/host/lp_host stream).

The host program is built from the same core as the firmware and plays a grasp trial in real time,
as the board does: $LP readings at 350 Hz, and with device encoding a $LS spike line every 1 ms.
"""

import numpy as np
import pytest

import firmware_tools as ft
from lava_proprio.cli import main
from lava_proprio.data import read_dataset
from lava_proprio.encoding import calibration_from_data
from lava_proprio.encoding.demo import grasp_profile

FS = 350


@pytest.fixture(scope="module")
def board_trial():
    raw = grasp_profile(duration_s=6.0, fs=float(FS), seed=1)
    return ft.trial_text(raw, FS, calibration_from_data(raw[None]), seed=5)


def _record(url, out, *extra, trials=2, duration="0.5"):
    return main(["record", "--port", url, "--label", "grasp", "--trials", str(trials), "--duration", duration,
                 "--auto", "--pause", "0.1", "--quiet", "--out", str(out), *extra])


def _check_sent(readings, steps, parser, spikes: bool):
    """Every line the board sent parses, and its timestamps advance at the rate."""
    c = parser.counts
    assert c.bad_checksum == c.malformed == c.wrong_channels == c.partial == c.garbage_bytes == 0
    t = np.array([r[0] for r in readings], dtype=np.int64)
    k = np.arange(t.size)
    np.testing.assert_array_equal(t - t[0], k * 1_000_000 // FS)   # sample k at floor(k * 10^6 / 350) us
    if spikes:
        ts = np.array([s[0] for s in steps], dtype=np.int64)
        np.testing.assert_array_equal(np.diff(ts), 1000)             # one step per ms
        assert ts[0] == t[0]                                         # step 0 with sample 0
    else:
        assert not steps


def _trial_start(readings, trial):
    """Index of the sent sample where the saved trial starts; checks every sample of the trial."""
    values = np.array([v for _, v in readings])
    starts = np.flatnonzero(np.all(values == trial[:, 0], axis=1))
    for s in starts:
        n = trial.shape[1]
        if s + n <= len(values) and np.array_equal(values[s:s + n].T, trial.astype(np.float64)):
            return int(s)
    raise AssertionError("the saved trial is not a run of consecutive samples the board sent")


def test_record_readings_from_the_board(firmware, board_trial, tmp_path):
    out = tmp_path / "pc.h5"
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="readings") as board:
        assert _record(board.url, out) == 0
        readings, steps, parser = board.sent(4)
    _check_sent(readings, steps, parser, spikes=False)
    d = read_dataset(out)
    assert d.n_trials == 2 and d.spikes is None
    # float32 in the file: the board's 3-decimal readings as float32 are what was sent
    values32 = [(t, v.astype(np.float32)) for t, v in readings]
    starts = [_trial_start(values32, d.trial(i)) for i in range(2)]
    assert starts[1] >= starts[0] + 175
    session = d.attrs["settings"]["sessions"][0]
    assert session["encoding"] == "pc"
    assert all(t["measured_rate_hz"] == pytest.approx(FS, rel=1e-3) for t in session["trials"])
    assert all(t["filled_samples"] == 0 for t in session["trials"])


@pytest.mark.parametrize("fmt, flag, says", [
    ("spikes", "pc", "sends device-encoded spikes ($LS lines) beside its readings; pass --encoding device"),
    ("readings", "device", "sends readings only, no device-encoded spikes ($LS lines); pass --encoding pc"),
])
def test_record_stops_a_board_of_the_other_kind(firmware, board_trial, tmp_path, capfd, fmt, flag, says):
    out = tmp_path / "x.h5"
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt=fmt) as board:
        assert _record(board.url, out, "--encoding", flag) == 1
    assert says in capfd.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("fmt, flag, baud, needs", [
    ("readings", "pc", 115200, "at least 230400 baud"),
    ("spikes", "device", 230400, "at least 460800 baud"),
])
def test_record_names_the_baud_rate_a_slow_board_needs(firmware, board_trial, tmp_path, capfd, fmt, flag,
                                                       baud, needs):
    out = tmp_path / "slow.h5"
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt=fmt, baud=baud) as board:
        assert _record(board.url, out, "--encoding", flag) == 1
    err = capfd.readouterr().err
    assert "lines arrive slower than the board makes them" in err and needs in err
    assert not out.exists()
    # the same board at a sufficient rate records
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt=fmt, baud=921600) as board:
        assert _record(board.url, out, "--encoding", flag, trials=1) == 0


def _sent_spikes_from(steps, t_us, n):
    """(2C, n) spikes of the ``n`` steps the board sent from the first one at or after ``t_us``."""
    ts = np.array([t for t, _ in steps])
    j = int(np.searchsorted(ts, t_us))
    assert j + n <= len(steps), "the board's log ends before the trial's steps"
    np.testing.assert_array_equal(np.diff(ts[j:j + n]), 1000)
    return np.stack([s for _, s in steps[j:j + n]], axis=1)


def test_record_stores_the_boards_spikes_with_its_readings(firmware, board_trial, tmp_path, capfd):
    out = tmp_path / "device.h5"
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="spikes") as board:
        assert _record(board.url, out, "--encoding", "device") == 0
        readings, steps, parser = board.sent(4)
    _check_sent(readings, steps, parser, spikes=True)
    d = read_dataset(out)
    assert d.n_trials == 2
    assert d.encoder["encoded_on"] == "device"                        # tagged device-encoded
    np.testing.assert_array_equal(d.spike_lengths, [500, 500])       # 0.5 s of 1 ms steps
    values32 = [(t, v.astype(np.float32)) for t, v in readings]
    for i in range(2):
        start = _trial_start(values32, d.trial(i))
        sent = _sent_spikes_from(steps, readings[start][0], 500)
        np.testing.assert_array_equal(d.spikes[i, :, :500], sent)   # bit for bit what the board sent
        assert sent.mean() > 0.01
    session = d.attrs["settings"]["sessions"][0]
    assert session["encoding"] == "device"
    assert all(t["missing_spike_steps"] == 0 for t in session["trials"])
    # a file of device-encoded trials takes no PC-encoded ones (and the reverse)
    capfd.readouterr()
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="readings") as board:
        assert _record(board.url, out, trials=1) != 0
    assert "holds device-encoded trials, --encoding is pc" in capfd.readouterr().err
    assert read_dataset(out).n_trials == 2


def test_encoding_a_device_file_in_place_is_refused(firmware, board_trial, tmp_path):
    from lava_proprio.data import encode_dataset

    out = tmp_path / "device.h5"
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="spikes") as board:
        assert _record(board.url, out, "--encoding", "device", trials=1, duration="0.2") == 0
    before = read_dataset(out).spikes.copy()
    with pytest.raises(ValueError, match="holds the spikes its board encoded"):
        encode_dataset(out, progress=False)
    np.testing.assert_array_equal(read_dataset(out).spikes, before)
    pc = encode_dataset(out, out=tmp_path / "pc.h5", progress=False)    # into another file: fine
    assert read_dataset(pc).encoder.get("encoded_on") is None
