"""A network with elapsed-time afferents (time cells): train, export, run and verify in Lava."""

import re

import numpy as np
import pytest


@pytest.fixture(scope="module")
def clock_run(tmp_path_factory):
    """`lava-proprio train --snn time_cells=6 --snn time_cell_relay=1` on a small dataset: (data, run_dir)."""
    from lava_proprio.cli import main
    from lava_proprio.training.synthetic import write_synthetic_dataset

    tmp = tmp_path_factory.mktemp("clock")
    data = write_synthetic_dataset(tmp / "data.h5", n_per_class=5, n_classes=3, n_sensors=2, steps=300,
                                   with_spikes=False, raw_kind="grasp", seed=0)
    assert main(["encode", str(data), "--quiet"]) == 0
    run_dir = tmp / "run"
    assert main(["train", str(data), "--model", "hybrid", "--epochs", "2", "--repeats", "1",
                 "--hidden", "24,24", "--snn", "time_cells=6", "--snn", "time_cell_relay=1", "--out", str(run_dir), "--quiet"]) == 0
    return data, run_dir


@pytest.mark.parametrize("clock_window", [None, 100])
def test_the_encoder_appends_the_models_time_cells_bit_for_bit(clock_window):
    """SpindleEncoder(time_cells=...) in a Lava graph emits TimeCells.spikes after the spindles
    (restarted every ``clock_window`` steps on a stream without trial input)."""
    from lava.magma.core.run_conditions import RunSteps
    from lava.proc.io.sink import RingBuffer
    from lava.proc.io.source import RingBuffer as Source

    from lava_proprio.encoding import SpindleEncoder, SpindleStream
    from lava_proprio.run_config import SimConfig
    from lava_proprio.time_cells import TimeCells

    clock = TimeCells(5, 200, 7)
    rng = np.random.default_rng(1)
    readings = np.round(500 + np.cumsum(rng.normal(0, 3, (2, 260)), axis=1))  # on the 1 ms grid
    cal = np.array([[readings.min() - 10, readings.max() + 10]] * 2)
    src = Source(data=readings.astype(np.int32))
    enc = SpindleEncoder(calibration=cal, seed=3, trial=0, time_cells=clock, clock_window=clock_window)
    sink = RingBuffer(shape=(4 + 5,), buffer=260)
    src.s_out.connect(enc.a_in)
    enc.s_out.connect(sink.a_in)
    sink.run(condition=RunSteps(num_steps=260), run_cfg=SimConfig(select_tag="fixed_pt"))
    got = sink.data.get().astype(bool)
    sink.stop()
    if clock_window is None:
        assert np.array_equal(got[4:], clock.spikes(260))
        assert got[4:].sum() > 0 and not got[4:, 200:].any()  # the clock tiles its span, then is silent
    else:
        assert np.array_equal(got[4:], np.tile(clock.spikes(100), 3)[:, :260])
    stream = SpindleStream(cal, seed=3)  # the spindle channels: the encoder's own stream, unchanged
    stream.reset(readings[:, 0], 0)
    assert np.array_equal(got[:4], np.stack([stream.step(readings[:, t]) for t in range(260)], 1))


def test_train_export_run_and_verify_a_network_with_time_cells(clock_run, tmp_path, capfd):
    from lava_proprio.cli import main
    from lava_proprio.deploy import read_model_info
    from lava_proprio.models import load_model
    from lava_proprio.training.run_dir import RunDir

    data, run_dir = clock_run
    model = load_model(RunDir(run_dir).find_model(0, ["hybrid"])[0])
    assert model.clock is not None and model.clock.n_cells == 6 and model.clock.span == 300
    assert model.blocks[0].synapse.in_channels == 4 + 6
    # the relays stayed wired to their time cell alone through training
    w = model.blocks[0].synapse.real.weight.detach()[:6, :, 0, 0, 0]
    assert np.array_equal(w[:, 4:].numpy(), np.eye(6, dtype=np.float32)) and not w[:, :4].any()

    out = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(out)]) == 0
    info = read_model_info(out)
    assert info.n_inputs == 10 and info.n_afferents == 4 and info.time_cells == model.clock.to_dict()
    capfd.readouterr()
    assert main(["run", str(out), "--source", f"file:{data}:0-1", "--every", "0", "--pause-ms", "10"]) == 0
    done = re.findall(r"trial +(\d+) +done after (\d+) ms", capfd.readouterr().out)
    assert [(int(t), int(ms)) for t, ms in done] == [(0, 300), (1, 300)]

    assert main(["verify", str(out), str(run_dir), str(data)]) == 0
    lines = capfd.readouterr().out.strip().splitlines()
    assert float(re.match(r"agreement: ([0-9.]+)", lines[-1]).group(1)) >= 0.99
    assert all(" agree " in l for l in lines if l.startswith("trial "))


def test_a_board_that_encodes_cannot_feed_a_network_with_time_cells(clock_run, tmp_path):
    from lava_proprio.cli import main
    from lava_proprio.deploy.graph import build_graph

    _, run_dir = clock_run
    out = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(out)]) == 0
    with pytest.raises(ValueError, match=r"6 time cells.*encoding='pc'"):
        build_graph(out, "serial:loop://", encoding="device")


def test_time_cells_reject_bad_settings():
    from lava_proprio.models import HybridSNN
    from lava_proprio.time_cells import TimeCells

    with pytest.raises(ValueError, match="span must be an int >= 4"):
        TimeCells(4, 3)
    with pytest.raises(ValueError, match="interval"):
        TimeCells(4, 100, 0)
    with pytest.raises(ValueError, match="weight_norm=False"):
        HybridSNN(4, 2, hidden=(8, 8), time_cells=12, time_cell_relay=1.0, weight_norm=True)
    assert HybridSNN(4, 2, hidden=(8, 8), time_cells=12, time_cell_relay=1.0).n_relays == 4  # half the layer
    clock = TimeCells(3, 30, 4)
    assert np.array_equal(np.stack([clock.at(t) for t in range(40)], 1), clock.spikes(40))
    assert clock.spikes(40).sum(1).tolist() == [3, 3, 3]  # steps 0,4,8 / 10,14,18 / 20,24,28


def test_a_live_stream_restarts_the_time_cells_with_each_decision_window(clock_run, tmp_path, capfd):
    """serial source (a pty board): the encoder's clock restarts every --window-ms steps."""
    from lava_proprio.cli import main
    from lava_proprio.deploy.graph import build_graph
    from lava_proprio.sensors.emulator import PtyEmulator

    _, run_dir = clock_run
    out = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(out)]) == 0
    with PtyEmulator(n_channels=2) as emu:
        emu.start()
        graph = build_graph(out, f"serial:{emu.url}", window_ms=200)
        try:
            assert graph.encoder.proc_params["clock_window"] == 200
            assert graph.encoder.proc_params["time_cells"] == graph.info.time_cells
        finally:
            graph.stop()
        capfd.readouterr()
        rc = main(["run", str(out), "--source", f"serial:{emu.url}", "--seconds", "0.5",
                   "--window-ms", "200", "--every", "0"])
    assert rc == 0
    windows = re.findall(r"trial +(\d+) +done after (\d+) ms", capfd.readouterr().out)
    assert [(int(k), int(ms)) for k, ms in windows][:2] == [(0, 200), (1, 200)]


def test_export_model_writes_what_export_netx_writes_for_the_same_model(clock_run, tmp_path):
    """A model in hand (a notebook's) exports with its clock, horizon and calibrated margin, as
    `lava-proprio export` does for the run that holds it."""
    import h5py

    from lava_proprio.data import read_dataset
    from lava_proprio.deploy import export_model, export_netx, read_model_info
    from lava_proprio.models import load_model
    from lava_proprio.training.run_dir import RunDir

    data_path, run_dir = clock_run
    model = load_model(RunDir(run_dir).find_model(0, ["hybrid"])[0])
    by_run = read_model_info(export_netx(run_dir, tmp_path / "run.net"))
    by_model = read_model_info(export_model(model, tmp_path / "model.net", data=read_dataset(data_path),
                                            train=RunDir(run_dir).train_indices()))
    for name in ("n_inputs", "n_classes", "class_names", "channel_names", "layer_kinds", "sample_rate_hz",
                 "encoder", "trial_ms", "model_class", "decision", "time_cells"):
        assert getattr(by_model, name) == getattr(by_run, name), name
    assert by_model.time_cells and by_model.decision["margin"] is not None
    assert np.array_equal(by_model.calibration, by_run.calibration)
    with h5py.File(tmp_path / "run.net") as a, h5py.File(tmp_path / "model.net") as b:
        layers = {}

        def keep(name, obj):  # visititems stops at the first callback that returns a value
            if isinstance(obj, h5py.Dataset):
                layers[name] = obj[()]

        a["layer"].visititems(keep)
        assert any(name.endswith("weight") for name in layers)
        for name, value in layers.items():  # the same network, to the last stored value
            assert np.array_equal(b["layer"][name][()], value), name

    # without training trials there is no margin; without data, placeholder names and no encoder
    bare = read_model_info(export_model(model, tmp_path / "bare.net"))
    assert bare.decision["margin"] is None and bare.class_names == ["class_0", "class_1", "class_2"]
    assert bare.time_cells == model.clock.to_dict()


def test_export_model_refuses_a_model_that_is_not_an_snn_before_writing(tmp_path):
    from lava_proprio.deploy import export_model
    from lava_proprio.models import KNNSpike

    with pytest.raises(ValueError, match="KNNSpike is not an SNN"):
        export_model(KNNSpike(8, 3), tmp_path / "knn.net")
    assert not (tmp_path / "knn.net").exists()


def test_export_model_names_a_misspelt_field_before_any_work(tmp_path):
    from lava_proprio.deploy import export_model, read_model_info
    from lava_proprio.models import HybridSNN

    model = HybridSNN(8, 3, hidden=(8, 8))
    with pytest.raises(ValueError, match=r"'class_name' is not a field it can set \(did you mean 'class_names'\?\)"):
        export_model(model, tmp_path / "model.net", class_name=["a", "b", "c"])
    with pytest.raises(ValueError, match="'n_classes' is not a field"):  # the network gives it
        export_model(model, tmp_path / "model.net", n_classes=3)
    assert not (tmp_path / "model.net").exists()
    written = export_model(model, tmp_path / "model.net", class_names=["a", "b", "c"])
    assert read_model_info(written).class_names == ["a", "b", "c"]
