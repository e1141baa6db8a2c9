"""SerialStream against the ESP32 emulator over a real pty and a real TCP socket."""

import time

import numpy as np
import pytest
import serial

from lava_proprio.sensors import SensorDisconnected, SensorStalled, SerialStream
from lava_proprio.sensors.emulator import PtyEmulator, SensorEmulator, TcpEmulator

FAULTS = dict(garbage_every=30, partial_every=40, bad_checksum_every=50)


def _open(kind, capture=False, **kw):
    link = PtyEmulator(**kw) if kind == "pty" else TcpEmulator(**kw)
    if kind == "tcp":
        link.start()          # the server writes once the client connects
    stream = SerialStream(link.url, 4, capture=capture)
    if kind == "pty":
        link.start()          # the device is open: nothing written is lost
    return link, stream


@pytest.mark.parametrize("kind", ["pty", "tcp"])
def test_faults_are_skipped_and_counted_then_disconnect_raises(kind):
    link, stream = _open(kind, capture=True, disconnect_after_s=0.6, **FAULTS)
    with link:
        got = []
        t0 = time.monotonic()
        with pytest.raises(SensorDisconnected, match="disconnected"):
            while True:
                got.append(stream.next_sample(timeout_s=2.0))
        assert time.monotonic() - t0 < 2.0          # seen at once, no hang
        stream.close()
    em = link.emulator
    written = em.values_written
    assert len(written) > 150                       # about 0.6 s at 350 Hz, minus the faults
    # Every intact line arrived once, in order, with its values; nothing else did.
    # (A hang-up may drop the last few lines still in flight, as unplugging a board does.)
    assert len(written) - 3 <= len(got) <= len(written)
    assert [s.timestamp_us for s in got] == [t for t, _ in written[:len(got)]]
    np.testing.assert_allclose(np.array([s.values for s in got]),
                               np.array([v for _, v in written[:len(got)]]))
    c = stream.counts
    assert 0 < em.injected["bad_checksum"] - 1 <= c["bad_checksum"] <= em.injected["bad_checksum"]
    assert 0 < em.injected["partial"] - 1 <= c["partial"] <= em.injected["partial"]
    assert 0 < c["garbage_bytes"] <= em.injected["garbage_bytes"]
    assert c["samples"] == len(got)
    assert c["malformed"] == c["wrong_channels"] == 0
    # 350 Hz on the board clock.
    dt = np.diff([s.timestamp_us for s in got])
    assert np.median(dt) == pytest.approx(1e6 / 350, abs=1)


def test_stall_is_reported_and_stream_resumes():
    link, stream = _open("pty")
    with link:
        first = stream.wait_first(timeout_s=2.0)
        assert first.values.shape == (4,)
        stream.start_capture()
        stream.next_sample(timeout_s=1.0)
        link.emulator.hold(True)
        time.sleep(0.05)
        stream.start_capture()                      # drop what was in flight
        with pytest.raises(SensorStalled, match="stalled"):
            stream.next_sample(timeout_s=0.2)
        held = stream.latest()
        time.sleep(0.1)
        assert stream.latest() is held              # nothing new while stalled
        link.emulator.hold(False)
        after = stream.next_sample(timeout_s=1.0)
        assert after.timestamp_us > held.timestamp_us + 100_000   # the board clock ran on
        stream.close()


def test_wrong_channel_count_explains_itself():
    link = PtyEmulator(n_channels=3)
    with link:
        stream = SerialStream(link.url, 4)
        link.start()
        with pytest.raises(SensorStalled, match="another channel count than 4"):
            stream.wait_first(timeout_s=0.3)
        assert stream.counts["wrong_channels"] > 0
        stream.close()


def test_loop_url_in_process():
    port = serial.serial_for_url("loop://", timeout=0.01)
    em = SensorEmulator(port.write, n_channels=2, duration_s=0.2, bad_checksum_every=10)
    stream = SerialStream(port, 2, capture=True)
    em.run()
    time.sleep(0.05)
    got = []
    while True:
        try:
            got.append(stream.next_sample(timeout_s=0.05))
        except SensorStalled:
            break
    stream.close()
    port.close()
    assert len(got) == len(em.values_written) > 40
    assert stream.counts["bad_checksum"] == em.injected["bad_checksum"]


def test_unopenable_port_is_a_clear_error(tmp_path):
    with pytest.raises(SensorDisconnected, match="cannot open serial port"):
        SerialStream(str(tmp_path / "ttyNOPE"), 4)


def test_emulator_command_line_serves_a_loopback_demo():
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "lava_proprio.sensors.emulator", "--tcp", "0",
                             "--duration", "1.0", "--bad-checksum-every", "10"],
                            stdout=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()
        assert "emulating 4 channels at 350 Hz on socket://127.0.0.1:" in first
        url = first.split(" on ")[1].strip()
        stream = SerialStream(url, 4, capture=True)
        got = []
        with pytest.raises(SensorDisconnected):   # the emulator ends after its --duration
            while True:
                got.append(stream.next_sample(timeout_s=3.0))
        stream.close()
        assert proc.wait(timeout=10) == 0
    finally:
        proc.kill()
        proc.stdout.close()
    assert 250 < len(got) < 330                    # ~0.9 s of lines, 1 in 10 corrupted
    assert stream.counts["bad_checksum"] >= 25
    assert np.median(np.diff([s.timestamp_us for s in got])) == pytest.approx(1e6 / 350, abs=1)
