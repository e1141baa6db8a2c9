"""In Lava: fused network == netx processes (RF-IZ decays fixed) == SLAYER, and Decision.

One Lava run drives four networks from the same input spikes: the fused
network, netx's processes with our RF-IZ decay fix, netx unchanged, and the
all-CUBA net through netx.
"""

import numpy as np
import pytest

from lava_proprio.sensors.graph import stop_graph  # stops a graph even after a model failed

from deploy_nets import random_spikes, run_in_lava, slayer_forward

STEPS = 600


@pytest.fixture(scope="module")
def per_layer_thresholds(tmp_path_factory):
    """A CubaSNN whose three layers fire at thresholds 1.0, 1.5 and 2.0, and its netx file."""
    import torch

    from lava_proprio.deploy import export_blocks
    from lava_proprio.models.snn import CubaSNN

    torch.manual_seed(5)
    model = CubaSNN(8, 4, hidden=(32, 16), cuba_threshold=(1.0, 1.5, 2.0), weight_scale=2.0)
    return model, export_blocks(model.blocks, tmp_path_factory.mktemp("thr") / "thr.net")


@pytest.fixture(scope="module")
def lava_outputs(hybrid_net, cuba_net, per_layer_thresholds, tmp_path_factory):
    from lava_proprio.deploy import export_blocks, load_layers
    from lava_proprio.deploy.netx import load_network
    from lava_proprio.deploy.fused_network import FusedNetwork

    x = random_spikes(steps=STEPS, seed=11)
    # lava-dl's integers unchanged (no 1e-6 nudge): what plain netx gets wrong
    raw_file = export_blocks(hybrid_net[0], tmp_path_factory.mktemp("raw") / "raw.net",
                             netx_exact_rf=False)
    return x, run_in_lava(x, {
        "fused": FusedNetwork(load_layers(hybrid_net[1])),
        "netx_fixed": load_network(raw_file),                          # Var fix
        "netx_nudged": load_network(hybrid_net[1], exact_rf_decays=False),  # plain netx, our file
        "netx_plain": load_network(raw_file, exact_rf_decays=False),   # plain netx, plain file
        "netx_cuba": load_network(cuba_net[1]),
        "netx_thresholds": load_network(per_layer_thresholds[1]),
        "fused_thresholds": FusedNetwork(load_layers(per_layer_thresholds[1])),
    })


def test_fused_network_is_bit_exact_with_slayer_and_netx(hybrid_net, lava_outputs):
    """Fused == SLAYER == netx with the Var fix == plain netx on our (nudged) file."""
    x, out = lava_outputs
    want = slayer_forward(hybrid_net[0], x)
    assert want.sum() > 100
    np.testing.assert_array_equal(out["fused"], want)
    np.testing.assert_array_equal(out["netx_fixed"], want)
    np.testing.assert_array_equal(out["netx_nudged"], want)


def test_netx_cuba_matches_slayer_step_by_step(cuba_net, lava_outputs):
    x, out = lava_outputs
    want = slayer_forward(cuba_net[0], x)
    assert want.sum() > 100
    np.testing.assert_array_equal(out["netx_cuba"], want)


def test_per_layer_thresholds_export_and_run_in_lava_as_trained(per_layer_thresholds, lava_outputs):
    """cuba_threshold=(1.0, 1.5, 2.0): each layer's vThMant in the file, and netx and the
    fused network spike for spike with SLAYER."""
    from lava_proprio.deploy import load_layers

    model, path = per_layer_thresholds
    assert [L.vth_mant for L in load_layers(path)] == [64, 96, 128]
    x, out = lava_outputs
    want = slayer_forward(model.blocks, x)
    assert want.sum() > 100
    np.testing.assert_array_equal(out["netx_thresholds"], want)
    np.testing.assert_array_equal(out["fused_thresholds"], want)


def test_plain_netx_on_plain_integers_drifts(hybrid_net, lava_outputs):
    from lava_proprio.deploy import load_layers
    from lava_proprio.deploy.netx_file import rf_decay_roundtrip

    L = load_layers(hybrid_net[1])[0]
    if rf_decay_roundtrip(L.sin_decay, L.cos_decay) == (L.sin_decay, L.cos_decay):
        pytest.skip("this platform's sin/cos do not truncate these decays, so plain netx cannot drift here")
    x, out = lava_outputs
    want = slayer_forward(hybrid_net[0], x)
    assert (out["netx_plain"] != want).sum() > 0


def test_decision_process_counts_flags_and_resets():
    from lava.magma.core.run_conditions import RunSteps
    from lava_proprio.run_config import SimConfig
    from lava.proc.io.source import RingBuffer as Source

    from lava_proprio.deploy.decision import Decision

    # trial 4 for 10 steps, a 3-step pause, trial 7 for 8 steps, then idle
    trial = np.array([4] * 10 + [-1] * 3 + [7] * 8 + [-1] * 2)
    spikes = np.zeros((3, trial.size), np.int32)
    spikes[1, [0, 2, 3, 4, 6]] = 1      # class 1 leads trial 4, by 3 after 5 steps
    spikes[0, [1, 8]] = 1
    spikes[2, 11] = 1                   # during the pause: ignored
    spikes[2, [13, 14, 15, 16]] = 1     # class 2 in trial 7
    spikes[0, [13, 20]] = 1
    s_src, t_src = Source(data=spikes), Source(data=trial[None].astype(np.int32))
    dec = Decision(3, margin=3, labels=np.array([0, 0, 0, 0, 1, 0, 0, 0]), trial_input=True)
    s_src.s_out.connect(dec.s_in)
    t_src.s_out.connect(dec.trial_in)
    cfg = SimConfig(select_tag="fixed_pt")
    try:
        dec.run(condition=RunSteps(num_steps=7), run_cfg=cfg)
        mid = dec.status.get().astype(int)
        dec.run(condition=RunSteps(num_steps=trial.size - 7), run_cfg=cfg)
        n_done = int(dec.n_done.get()[0])
        hist = dec.history.get().astype(int)[:n_done]
        counts = dec.history_counts.get().astype(int)[:n_done]
    finally:
        stop_graph(dec)
    # status after 7 steps of trial 4: class 1, counts [1, 5, 0], flag up since step 5
    assert mid[:6].tolist() == [4, 7, 1, 1, 1, 5]
    assert mid[8:].tolist() == [1, 5, 0]
    assert n_done == 2
    # trial, label, decision, early_class, early_step, steps, spikes, margin
    assert hist[0].tolist() == [4, 1, 1, 1, 5, 10, 7, 3]
    assert hist[1].tolist() == [7, 0, 2, 2, 4, 8, 6, 2]
    assert counts.tolist() == [[2, 5, 0], [2, 0, 4]]


def test_decision_paces_the_graph_to_the_wall_clock():
    import time

    from lava.magma.core.run_conditions import RunSteps
    from lava_proprio.run_config import SimConfig
    from lava.proc.io.source import RingBuffer as Source

    from lava_proprio.deploy.decision import Decision

    n = 400
    src = Source(data=np.zeros((2, n + 20), np.int32))
    dec = Decision(2, margin=2, trial_input=False, window=100, realtime_hz=1000.0)
    # in the same graph, a clock no step can keep: every step of it is an overrun
    rushed = Decision(2, margin=2, trial_input=False, window=100, realtime_hz=1e6)
    src.s_out.connect(dec.s_in)
    src.s_out.connect(rushed.s_in)
    cfg = SimConfig(select_tag="fixed_pt")
    try:
        dec.run(condition=RunSteps(num_steps=20), run_cfg=cfg)  # start-up, not timed
        before = int(rushed.status.get()[6])
        t0 = time.perf_counter()
        dec.run(condition=RunSteps(num_steps=n), run_cfg=cfg)
        wall = time.perf_counter() - t0
        status = dec.status.get().astype(int)
        rushed_overruns = int(rushed.status.get()[6]) - before
        n_done = int(dec.n_done.get()[0])
    finally:
        stop_graph(dec)
    assert wall >= (n - 1) / 1000.0  # 1 kHz: never ahead of the clock, also after a pause
    assert rushed_overruns >= n - 1  # a step that ends after its slot is counted ...
    assert 0 <= status[6] <= n + 20  # ... at most once per step
    assert n_done == 4 and status[1] == 20  # 420 steps = 4 windows of 100 + 20
