"""SensorSource in a Lava graph, fed by the board's core over a pseudo-terminal (device encoding)."""

import numpy as np
import pytest

# Lava fixes the multiprocessing start method on first import: import it first.
import lava.magma.runtime.message_infrastructure.multiprocessing  # noqa: F401,E402

import firmware_tools as ft  # noqa: E402
from lava_proprio.encoding import calibration_from_data  # noqa: E402
from lava_proprio.encoding.demo import grasp_profile  # noqa: E402

STEPS = 400


@pytest.fixture(scope="module")
def board_trial():
    raw = grasp_profile(duration_s=6.0, fs=350.0, seed=2)
    return ft.trial_text(raw, 350, calibration_from_data(raw[None]), seed=9)


def _sink_graph(url, **kwargs):
    """SensorSource.spikes_out -> RingBuffer, run for STEPS: (spikes (8, STEPS), spike_steps Var)."""
    from lava.magma.core.run_conditions import RunSteps
    from lava.proc.io.sink import RingBuffer

    from lava_proprio.run_config import SimConfig
    from lava_proprio.sensors import SensorSource
    from lava_proprio.sensors.graph import stop_graph

    src = SensorSource(url, n_channels=4, **kwargs)
    sink = RingBuffer(shape=(8,), buffer=STEPS)
    src.spikes_out.connect(sink.a_in)
    try:
        src.run(condition=RunSteps(num_steps=STEPS), run_cfg=SimConfig(select_tag="fixed_pt"))
        return sink.data.get().astype(bool), src.spike_steps.get().astype(int)
    except RuntimeError as exc:
        raise RuntimeError(src.error) from exc
    finally:
        stop_graph(src)


def test_device_spikes_enter_the_graph_one_board_step_per_lava_step(firmware, board_trial, tmp_path):
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="spikes") as board:
        got, counters = _sink_graph(board.url, encoding="device", rate_hz=350.0, max_lag_steps=100000)
        _, steps, _ = board.sent(4)
    np.testing.assert_array_equal(counters, [STEPS, 0])   # every Lava step took a board step, none dropped
    sent = np.stack([s for _, s in steps], axis=1)
    # the graph's spikes are a run of consecutive steps the board sent, unchanged
    starts = [j for j in range(sent.shape[1] - STEPS + 1) if np.array_equal(sent[:, j:j + STEPS], got)]
    assert len(starts) == 1
    assert got.mean() > 0.01


def test_a_readings_board_stops_a_device_graph(firmware, board_trial, tmp_path):
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="readings") as board:
        with pytest.raises(RuntimeError, match=r"sends readings only, no device-encoded spikes .*--encoding pc"):
            _sink_graph(board.url, encoding="device", rate_hz=350.0)
