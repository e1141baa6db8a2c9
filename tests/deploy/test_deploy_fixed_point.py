"""The numpy integer network is bit-exact with SLAYER's forward pass."""

import numpy as np
import pytest

from deploy_nets import make_blocks, random_spikes, slayer_forward
from lava_proprio.deploy import FixedPointNetwork, LayerSpec, load_layers


@pytest.mark.parametrize("first", ["rf_iz", "cuba"])
@pytest.mark.parametrize("accel", [False, True], ids=["torch", "accel"])
def test_fixed_point_matches_slayer_spike_for_spike(first, accel, tmp_path):
    """SLAYER as shipped and with lava_proprio.accel's kernels (what training uses)."""
    from lava_proprio import accel as accel_mod
    from lava_proprio.deploy import export_blocks

    blocks = make_blocks(first, seed=5)
    path = export_blocks(blocks, tmp_path / "m.net")
    x = np.stack([random_spikes(steps=500, seed=s) for s in range(3)])
    was = accel_mod.is_enabled()
    (accel_mod.enable if accel else accel_mod.disable)()
    try:
        want = slayer_forward(blocks, x)
    finally:
        (accel_mod.enable if was else accel_mod.disable)()
    assert want.sum() > 200  # the network is active, so the comparison means something
    for limits in ("slayer", "loihi"):
        got = FixedPointNetwork(load_layers(path), limits=limits).run(x)
        assert got.shape == want.shape
        np.testing.assert_array_equal(got, want)


def test_each_trial_starts_from_rest_and_step_equals_run(hybrid_net):
    blocks, path = hybrid_net
    net = FixedPointNetwork(load_layers(path))
    x = random_spikes(steps=300)
    first = net.run(x)
    # stepping by hand after run() continues from the old state unless reset
    net.reset()
    stepped = np.stack([net.step(x[:, t]).copy() for t in range(x.shape[1])], axis=1)
    np.testing.assert_array_equal(stepped, first)
    np.testing.assert_array_equal(net.run(x), first)


def test_one_step_delay_per_layer():
    # identity-like 1-1-1 chain with a large weight: an input spike at t reaches
    # the output at t + 3 (one step per layer, as Lava's Dense buffers)
    w = np.array([[254]])
    layers = [LayerSpec("cuba", w, vth_mant=64, i_decay=4096, v_decay=4096) for _ in range(3)]
    net = FixedPointNetwork(layers)
    x = np.zeros((1, 10), bool)
    x[0, 2] = True
    y = net.run(x)
    assert np.flatnonzero(y[0]).tolist() == [5]


def test_loihi_limits_saturate_where_slayer_does_not():
    w = np.full((1, 8), 254)
    layer = LayerSpec("rf_iz", w, weight_imag=-w, vth_mant=1 << 16, sin_decay=0, cos_decay=4095)
    x = np.ones((8, 400), bool)
    a, b = FixedPointNetwork([layer], "slayer"), FixedPointNetwork([layer], "loihi")
    a.run(x)
    b.run(x)
    assert a._state[0].x[0] > 2 ** 23  # the real part grows past 24 bits ...
    assert b._state[0].x[0] == 2 ** 23 - 1  # ... and Loihi's register saturates


def test_bad_layer_stacks_are_rejected():
    with pytest.raises(ValueError, match="layer 1 expects 3 inputs"):
        FixedPointNetwork([LayerSpec("cuba", np.zeros((4, 2)), 64),
                           LayerSpec("cuba", np.zeros((2, 3)), 64)])
    with pytest.raises(ValueError, match="unsupported neuron kind"):
        LayerSpec("lif", np.zeros((2, 2)), 64)
    with pytest.raises(ValueError, match="expected spikes shaped"):
        FixedPointNetwork([LayerSpec("cuba", np.zeros((4, 2)), 64)]).run(np.zeros((3, 5)))
