"""`lava-proprio run` fed by the board's core over a pseudo-terminal, in both encodings.

PC encoding: readings -> SpindleEncoder -> network; device encoding: the board's own spikes go
straight into the network (no SpindleEncoder in the graph). A board that sends the other kind of
stream stops the run with a message that says which flag to pass.
"""

import re

import pytest

import firmware_tools as ft


@pytest.fixture(scope="module")
def board_trial():
    from lava_proprio.encoding import calibration_from_data
    from lava_proprio.encoding.demo import grasp_profile

    raw = grasp_profile(duration_s=6.0, fs=350.0, seed=4)
    return ft.trial_text(raw, 350, calibration_from_data(raw[None]), seed=1)


def _run(model, url, *extra):
    from lava_proprio.cli import main

    return main(["run", str(model), "--source", f"serial:{url}", "--seconds", "0.7", "--window-ms", "200",
                 "--every", "0", *extra])


def _windows(out):
    return [(int(k), int(ms)) for k, ms in re.findall(r"trial +(\d+) +done after (\d+) ms", out)]


def test_device_spikes_skip_the_spindle_encoder(hybrid_net, firmware, board_trial, tmp_path, capfd):
    from lava_proprio.deploy.graph import build_graph

    _, model = hybrid_net   # exported without a calibration: only a device-encoding board can feed it
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="spikes") as board:
        graph = build_graph(model, f"serial:{board.url}", encoding="device")
        assert graph.encoder is None
        with pytest.raises(ValueError, match="records no sensor calibration"):
            build_graph(model, f"serial:{board.url}", encoding="pc")
        capfd.readouterr()
        assert _run(model, board.url, "--encoding", "device") == 0
    out = capfd.readouterr().out
    assert _windows(out) == [(0, 200), (1, 200), (2, 200)]


def test_readings_board_into_run_with_pc_encoding(trained_run, firmware, board_trial, tmp_path, capfd):
    from lava_proprio.cli import main

    _, run_dir = trained_run
    model = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(model)]) == 0
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="readings") as board:
        capfd.readouterr()
        assert _run(model, board.url) == 0
    assert _windows(capfd.readouterr().out) == [(0, 200), (1, 200), (2, 200)]


def test_run_stops_a_board_of_the_other_kind(hybrid_net, firmware, board_trial, tmp_path, capfd):
    _, model = hybrid_net
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="readings") as board:
        assert _run(model, board.url, "--encoding", "device") != 0
    captured = capfd.readouterr()
    assert "sends readings only, no device-encoded spikes ($LS lines); pass --encoding pc" in (
        captured.out + captured.err)


def test_run_names_the_baud_rate_a_slow_board_needs(hybrid_net, firmware, board_trial, tmp_path, capfd):
    _, model = hybrid_net
    with ft.PtyBoard(firmware["host"], board_trial, tmp_path, fmt="spikes", baud=230400) as board:
        assert _run(model, board.url, "--encoding", "device") != 0
    captured = capfd.readouterr()
    assert "at least 460800 baud" in captured.out + captured.err
