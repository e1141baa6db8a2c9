"""Learnable axonal delays survive export: SLAYER == fixed point == fused Lava == netx, bit for bit.

SLAYER's ``axon.Delay`` delays a block's output spikes; lava-dl's ``export_hdf5``
writes those delays into the block's own group, which netx reads as delays of
that layer's *inputs* (and ignores on an RF-IZ layer). ``write_netx`` moves them
to the receiving layer as synaptic delays, the one layout netx builds as trained.
"""

import h5py
import numpy as np
import pytest
import torch

from lava_proprio.deploy import FixedPointNetwork, export_blocks, load_layers
from lava_proprio.errors import InputError

from deploy_nets import make_blocks, random_spikes, run_in_lava, slayer_forward

STEPS = 600


def with_delays(first="rf_iz", seed=3):
    """The 8-32-16-4 test net with delays on both hidden layers' outputs, 0 to 62 steps
    (fractional values: the floor counts) and neuron 0 of the first layer undelayed."""
    import lava.lib.dl.slayer as slayer

    blocks = make_blocks(first)
    for b in blocks[:2]:
        b.delay = slayer.axon.Delay(max_delay=62)
    slayer_forward(blocks, np.zeros((8, 1)))  # lava-dl sizes a delay on its first forward
    g = torch.Generator().manual_seed(seed)
    for b in blocks[:2]:
        b.delay.delay.data = torch.rand(b.delay.delay.shape[0], generator=g) * 62.9
    blocks[0].delay.delay.data[0] = 0.0
    return blocks


@pytest.fixture(scope="module")
def delayed_net(tmp_path_factory):
    blocks = with_delays()
    return blocks, export_blocks(blocks, tmp_path_factory.mktemp("delay") / "delayed.net")


def test_the_file_carries_each_delay_on_the_receiving_layer(delayed_net):
    blocks, path = delayed_net
    layers = load_layers(path)
    assert layers[0].input_delay is None  # the afferents arrive undelayed
    for k in (1, 2):
        np.testing.assert_array_equal(layers[k].input_delay, np.floor(blocks[k - 1].delay.delay.detach().numpy()))
    assert layers[1].input_delay.max() >= 55 and layers[1].input_delay.min() == 0
    with h5py.File(path) as h:
        assert "delay" not in h["layer/0"]  # lava-dl's own place for block 0's delays
        assert h["layer/1/delay"].shape == (16, 32)  # one per synapse, as netx's Dense takes them


def test_fixed_point_network_is_bit_exact_with_slayer(delayed_net):
    blocks, path = delayed_net
    x = random_spikes(steps=STEPS, seed=11)
    want = slayer_forward(blocks, x)
    undelayed = slayer_forward(make_blocks("rf_iz"), x)
    assert want.sum() > 100 and (want != undelayed).sum() > 100  # the delays change the output
    np.testing.assert_array_equal(FixedPointNetwork(load_layers(path)).run(x), want)
    # a reset clears the delay lines: a second trial gives the same output as the first
    net = FixedPointNetwork(load_layers(path))
    np.testing.assert_array_equal(net.run(np.stack([x, x]))[1], want)


def test_in_lava_the_fused_network_and_netx_match_slayer_and_lava_dls_own_layout_does_not(
        delayed_net, tmp_path):
    from lava.lib.dl.netx import hdf5

    from lava_proprio.deploy.fused_network import FusedNetwork
    from lava_proprio.deploy.netx import load_network

    blocks, path = delayed_net
    native = tmp_path / "native.net"  # lava-dl's layout: each block's delays in its own group
    with h5py.File(native, "w") as h, torch.no_grad():
        for i, b in enumerate(blocks):
            b.export_hdf5(h.create_group(f"layer/{i}"))
    x = random_spikes(steps=STEPS, seed=11)
    out = run_in_lava(x, {"fused": FusedNetwork(load_layers(path)), "netx": load_network(path),
                          "native": hdf5.Network(net_config=str(native))})
    want = slayer_forward(blocks, x)
    np.testing.assert_array_equal(out["fused"], want)
    np.testing.assert_array_equal(out["netx"], want)
    assert (out["native"] != want).sum() > 100  # why write_netx moves the delays


def test_delays_netx_cannot_build_are_refused_before_a_file_is_written(tmp_path):
    import lava.lib.dl.slayer as slayer

    blocks = with_delays()
    blocks[2].delay = slayer.axon.Delay(max_delay=62)
    with pytest.raises(ValueError, match="block 2: axonal delays on the output layer"):
        export_blocks(blocks, tmp_path / "out.net")
    into_rf = make_blocks("rf_iz")
    into_rf.insert(0, make_blocks("cuba", sizes=(8, 8, 4))[0])  # a CUBA layer feeding the RF-IZ one
    into_rf[0].delay = slayer.axon.Delay(max_delay=62)
    with pytest.raises(ValueError, match="block 0: its axonal delays would feed an RF-IZ layer"):
        export_blocks(into_rf, tmp_path / "rf.net")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.__setitem__((0, 0), d[0, 0] + 1), "differ between the synapses of one input"),
    (lambda d: d.__setitem__((slice(None), 3), 63), "outside whole steps 0..62"),
])
def test_a_file_with_delays_the_graph_cannot_run_names_the_layer(delayed_net, tmp_path, edit, message):
    _, path = delayed_net
    bad = tmp_path / "bad.net"
    bad.write_bytes(path.read_bytes())
    with h5py.File(bad, "r+") as h:
        d = h["layer/2/delay"][()]
        edit(d)
        del h["layer/2/delay"]
        h["layer/2/delay"] = d
    with pytest.raises(InputError, match=message) as err:
        load_layers(bad)
    assert "layer/2/delay" in str(err.value) and str(bad) in str(err.value)


def test_train_export_and_verify_a_network_with_learned_delays_on_both_lava_networks(tmp_path, capfd):
    """`lava-proprio train --snn axon_delay=30`, then export and verify: the fused network and
    netx's processes (paused until every state is at rest) give torch's output counts on every
    test trial."""
    import re

    from lava_proprio.cli import main
    from lava_proprio.models import load_model
    from lava_proprio.training.run_dir import RunDir
    from lava_proprio.training.synthetic import write_synthetic_dataset

    data = write_synthetic_dataset(tmp_path / "data.h5", n_per_class=5, n_classes=3, n_sensors=4, steps=300,
                                   seed=0)
    run_dir = tmp_path / "run"
    assert main(["train", str(data), "--model", "hybrid", "--epochs", "2", "--repeats", "1", "--hidden", "24,24",
                 "--snn", "axon_delay=30", "--out", str(run_dir), "--quiet"]) == 0
    model = load_model(RunDir(run_dir).find_model(0, ["hybrid"])[0])
    assert model.config()["axon_delay"] == 30
    assert model.blocks[0].delay.delay.max() > 20 and model.blocks[2].delay is None
    out = tmp_path / "model.net"
    capfd.readouterr()
    assert main(["export", str(run_dir), "--out", str(out)]) == 0
    delays = [L.input_delay for L in load_layers(out)]
    assert delays[0] is None and delays[1].max() > 20
    assert (f"-> 24 cuba (inputs delayed {delays[1].min()}-{delays[1].max()} steps) -> 3 cuba (inputs delayed "
            f"{delays[2].min()}-{delays[2].max()} steps)") in capfd.readouterr().out
    for network in ("fused", "netx"):
        capfd.readouterr()
        assert main(["verify", str(out), str(run_dir), str(data), "--network", network, "--trials", "2"]) == 0
        lines = capfd.readouterr().out.strip().splitlines()
        assert float(re.match(r"agreement: ([0-9.]+)", lines[-1]).group(1)) >= 0.99, (network, lines)
        assert sum(" agree " in line for line in lines if line.startswith("trial ")) == 2, (network, lines)
        assert any(line.startswith("identical output counts on 1.000 of trials") for line in lines), lines
    assert any(line.startswith("note: ") and "ms pauses between trials" in line for line in lines), lines
