"""netx export: round trip, metadata, refusal of what Lava cannot reproduce."""

import h5py
import numpy as np
import pytest
import torch

from deploy_nets import make_blocks
from lava_proprio.deploy import export_blocks, load_layers, read_model_info
from lava_proprio.deploy.netx_file import rf_decay_roundtrip


def test_round_trip_layers_and_metadata(hybrid_net):
    blocks, path = hybrid_net
    layers = load_layers(path)
    assert [L.kind for L in layers] == ["rf_iz", "cuba", "cuba"]
    assert [L.weight.shape for L in layers] == [(32, 8), (16, 32), (4, 16)]
    rf = blocks[0]
    np.testing.assert_array_equal(
        layers[0].weight_imag,
        rf.synapse.imag.pre_hook_fx(rf.synapse.imag.weight, descale=True)
        .reshape(32, 8).detach().numpy().astype(int))
    assert layers[0].sin_decay == rf.neuron.cx_sin_decay
    assert layers[0].cos_decay == rf.neuron.cx_cos_decay
    assert layers[1].i_decay == blocks[1].neuron.cx_current_decay
    assert layers[1].vth_mant == 80  # threshold 1.25 * 64
    info = read_model_info(path)
    assert info.class_names == ["a", "b", "c", "d"]
    assert info.channel_names == ["s0", "s1", "s2", "s3"]
    assert info.n_inputs == 8 and info.n_classes == 4 and info.n_sensors == 4
    assert info.layer_kinds == ["rf_iz", "cuba", "cuba"]


def test_netx_loads_the_file_as_complex_dense_then_dense(hybrid_net):
    from lava.lib.dl.netx import hdf5
    from lava.lib.dl.netx.blocks.process import ComplexDense, Dense

    _, path = hybrid_net
    net = hdf5.Network(net_config=str(path))
    assert [type(b) for b in net.layers] == [ComplexDense, Dense, Dense]
    assert net.inp.shape == (8,) and net.out.shape == (4,)


def test_netx_rf_decay_round_trip_truncates_and_the_nudge_undoes_it(hybrid_net, tmp_path):
    # the cause of the RF-IZ discrepancy: period/decay floats -> np.int32 truncation
    # (2359, 3247) comes back as (2359, 3246) where the platform's sin/cos land just below the
    # integer (seen on one x86_64 machine, not on another): truncation, never rounding up
    assert rf_decay_roundtrip(2359, 3247) in ((2359, 3246), (2359, 3247))
    assert rf_decay_roundtrip(2167, 2982) == (2167, 2982)
    assert rf_decay_roundtrip(2359 + 1e-6, 3247 + 1e-6) == (2359, 3247)
    blocks, nudged = hybrid_net
    plain = export_blocks(blocks, tmp_path / "plain.net", netx_exact_rf=False)
    with h5py.File(nudged) as a, h5py.File(plain) as b:
        n_a, n_b = a["layer/0/neuron"], b["layer/0/neuron"]
        assert n_b["cosDecay"][()] == 3247 and n_b["cosDecay"].dtype.kind == "i"
        truncates = rf_decay_roundtrip(2359, 3247) != (2359, 3247)
        # nudged exactly where this platform's round trip would truncate
        assert n_a["cosDecay"][()] == pytest.approx(3247 + (1e-6 if truncates else 0.0), abs=1e-9)
        assert "sinDecay" in n_a and "iDecay" in a["layer/1/neuron"]
    assert [L.cos_decay for L in load_layers(nudged)] == [L.cos_decay for L in load_layers(plain)]


def test_unsupported_blocks_are_refused_and_old_file_kept(tmp_path):
    import lava.lib.dl.slayer as slayer

    out = tmp_path / "m.net"
    out.write_bytes(b"previous model")
    odd = make_blocks("cuba")
    odd[2] = slayer.block.cuba.Dense({"threshold": 1.25, "current_decay": 0.25,
                                     "voltage_decay": 0.03}, 16, 4, delay=True)
    with pytest.raises(ValueError, match="block 2: axonal delays on the output layer"):
        export_blocks(odd, out)
    sig = make_blocks("cuba")
    sig[2] = slayer.block.sigma_delta.Dense({"threshold": 0.1, "activation": torch.relu}, 16, 4)
    with pytest.raises(ValueError, match="only slayer cuba.Dense and rf_iz.Dense"):
        export_blocks(sig, out)
    with pytest.raises(ValueError, match="3 class names for a network with 4 outputs"):
        export_blocks(make_blocks("cuba"), out, class_names=["a", "b", "c"])
    assert out.read_bytes() == b"previous model"
    # those are refused before anything is written; this one fails in the middle of the write,
    # after two layers are in the new file
    late = make_blocks("cuba")
    written = []

    def fail_on_write(group):
        written.append(sorted(group.parent.keys()))
        raise ValueError("block 2 cannot be written")

    late[2].export_hdf5 = fail_on_write
    with pytest.raises(ValueError, match="block 2 cannot be written"):
        export_blocks(late, out)
    assert written == [["0", "1", "2"]]  # the write was under way
    assert out.read_bytes() == b"previous model"
    assert list(tmp_path.iterdir()) == [out]  # no temp file left behind


def test_reading_files_that_are_not_ours(tmp_path):
    bare = tmp_path / "bare.net"
    with h5py.File(bare, "w") as h:
        h.create_group("layer")
    with pytest.raises(ValueError, match="no lava_proprio metadata"):
        read_model_info(bare)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as h:
        h["x"] = 1
    with pytest.raises(ValueError, match="not a netx file"):
        load_layers(other)
    with pytest.raises(FileNotFoundError):
        load_layers(tmp_path / "missing.net")
    # a dataset, and a directory, given where a model belongs: said what they are
    from lava_proprio.data import write_dataset

    data = write_dataset(tmp_path / "data.h5", [np.zeros((4, 20))], [0], 350.0, ["a"])
    with pytest.raises(ValueError, match=r"data\.h5 is a dataset file, not a model \(`lava-proprio export"):
        read_model_info(data)
    run = tmp_path / "run"
    run.mkdir()
    with pytest.raises(FileNotFoundError, match=r"run is a directory, not a model file; .*lava-proprio export .*run --out"):
        read_model_info(run)
    (run / "hybrid.net").write_bytes(bare.read_bytes())
    with pytest.raises(FileNotFoundError, match=r"is a directory, not a model file; .*\(.*run/hybrid\.net\)$"):
        load_layers(run)


def test_export_netx_from_a_training_run(trained_run, tmp_path):
    import torch

    from lava_proprio.data import read_dataset
    from lava_proprio.deploy import FixedPointNetwork, export_netx
    from lava_proprio.models import load_model

    data_path, run_dir = trained_run
    out = export_netx(run_dir, tmp_path / "m.net")
    info = read_model_info(out)
    data = read_dataset(data_path)
    assert info.model_class == "HybridSNN"
    assert info.class_names == data.label_names and info.channel_names == data.channel_names
    assert info.sample_rate_hz == data.sample_rate_hz and info.trial_ms == 300
    np.testing.assert_allclose(info.calibration, data.calibration)
    assert info.provenance["repeat"] == 0
    # the exported integers reproduce the trained torch model on its own training inputs
    model = load_model(run_dir / "hybrid" / "repeat_0" / "model.pt")
    x = torch.as_tensor(data.spikes[:6].astype(np.float32))
    with torch.no_grad():
        want = model(x).numpy() > 0
    # the integer network's input is the model's first layer's: the spikes, then the time cells
    assert info.time_cells == ({} if model.clock is None else model.clock.to_dict())
    np.testing.assert_array_equal(FixedPointNetwork(load_layers(out)).run(model.with_clock(x).numpy() > 0), want)
    with pytest.raises(FileNotFoundError, match=r"no hybrid or cuba model for repeat 3 .*the run holds .*hybrid repeat 0"):
        export_netx(run_dir, tmp_path / "x.net", repeat=3)
