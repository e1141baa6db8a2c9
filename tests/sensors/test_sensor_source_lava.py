"""SensorSource in a real Lava graph, fed by the ESP32 emulator over a pty and TCP."""

import time

import numpy as np
import pytest
from lava.magma.core.run_conditions import RunSteps
from lava_proprio.run_config import SimConfig
from probe_sensors import Probe

from lava_proprio.sensors import SensorSource, stop_graph
from lava_proprio.sensors.emulator import PtyEmulator, TcpEmulator

CFG = SimConfig(select_tag="fixed_pt")


def test_pty_stream_hold_on_stall_then_disconnect_raises():
    with PtyEmulator(bad_checksum_every=20, garbage_every=25, partial_every=30) as link:
        src = SensorSource(link.url, n_channels=4, stall_timeout_s=0.15, on_stall="hold")
        probe, flag = Probe(4, 80), Probe(1, 80)
        src.s_out.connect(probe.a_in)
        src.stalled_out.connect(flag.a_in)
        link.start()
        try:
            src.run(condition=RunSteps(num_steps=40), run_cfg=CFG)
            assert src.stalled.get()[0] == 0
            link.emulator.hold(True)                 # the board stops sending
            time.sleep(0.4)
            src.run(condition=RunSteps(num_steps=20), run_cfg=CFG)
            assert src.stalled.get()[0] == 1 and src.stalls.get()[0] == 1
            held_ts = src.timestamp_us.get()[0]
            link.emulator.hold(False)
            time.sleep(0.15)
            src.run(condition=RunSteps(num_steps=20), run_cfg=CFG)
            assert src.stalled.get()[0] == 0 and src.stalls.get()[0] == 1
            assert src.timestamp_us.get()[0] > held_ts + 300_000      # fresh samples again
            counts = src.count_dict()
            data = probe.data.get()
            stalled = flag.data.get()[0]
            link.close()                             # unplug
            time.sleep(0.1)
            t0 = time.monotonic()
            with pytest.raises(RuntimeError):
                src.run(condition=RunSteps(num_steps=20), run_cfg=CFG)
            assert time.monotonic() - t0 < 5
            assert "disconnected" in src.error and link.url in src.error
        finally:
            stop_graph(src)
    # Every step emitted a complete sample that the board really sent (faults were skipped).
    sent = {tuple(v) for _, v in link.emulator.values_written}
    assert all(tuple(np.round(row, 3)) in sent for row in data.T)
    # While stalled the last sample is held.
    stall = data[:, 41:60]
    assert np.all(stall == stall[:, :1])
    # ... and flagged on stalled_out, step by step.
    assert not stalled[:40].any() and stalled[40:60].all() and not stalled[60:].any()
    assert counts["samples"] > 0
    assert counts["bad_checksum"] + counts["partial"] + counts["garbage_bytes"] > 0


def test_tcp_stall_raises_when_configured():
    with TcpEmulator(connect_delay_s=0.0) as link:
        link.start()
        src = SensorSource(link.url, n_channels=4, stall_timeout_s=0.1, on_stall="raise")
        probe = Probe(4, 40)
        src.s_out.connect(probe.a_in)
        try:
            src.run(condition=RunSteps(num_steps=10), run_cfg=CFG)
            assert link.connected.is_set()
            assert np.all(probe.data.get()[:, :10] > 5)    # realistic stretch readings
            link.emulator.hold(True)
            time.sleep(0.3)
            with pytest.raises(RuntimeError):
                src.run(condition=RunSteps(num_steps=10), run_cfg=CFG)
            assert "no sample for" in src.error and "stall_timeout_s=0.1" in src.error
        finally:
            stop_graph(src)


def test_silent_port_fails_at_startup_with_reason():
    with PtyEmulator(n_channels=2) as link:          # a board with 2 sensors, we expect 4
        src = SensorSource(link.url, n_channels=4, startup_timeout_s=0.5)
        probe = Probe(4, 5)
        src.s_out.connect(probe.a_in)
        link.start()
        try:
            with pytest.raises(RuntimeError):
                src.run(condition=RunSteps(num_steps=5), run_cfg=CFG)
            assert "no valid sample" in src.error and "another channel count than 4" in src.error
        finally:
            stop_graph(src)


def test_bad_arguments():
    with pytest.raises(ValueError, match="on_stall"):
        SensorSource("loop://", on_stall="ignore")
