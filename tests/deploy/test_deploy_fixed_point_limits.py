"""Loihi's 24-bit limits in FixedPointNetwork(limits='loihi') against Lava's own fixed_pt models.

One real Lava run (Loihi2SimCfg, select_tag='fixed_pt') drives lava.proc.lif.LIF and
lava.proc.rf_iz.RF_IZ, fed by lava.proc.dense.Dense from one always-on source, into the limits:

* a CUBA current that passes +2**23 and wraps around (several times in 300 steps);
* a CUBA voltage pushed to -2**23 + 1, where it saturates;
* an RF-IZ neuron whose real and imaginary states saturate at +-(2**23 - 1).

The integer network must end in exactly Lava's states and spike exactly when Lava does; the
unbounded SLAYER arithmetic (limits='slayer') must not, so each case really reaches a limit.
Replacing the wrap by saturation (or dropping the saturation) fails here.
"""

import numpy as np
import pytest

from lava_proprio.deploy import FixedPointNetwork, LayerSpec

STEPS = 300
N_IN = 16
W = np.full((2, N_IN), 127)

CASES = {
    # current decay 1/4096, 16 x 127 << 6 per step: u passes 2**23 after ~65 steps
    "cuba_current_wraps": LayerSpec("cuba", W, vth_mant=1000, i_decay=1, v_decay=100),
    # no voltage decay, negative input: v runs down to the register's floor
    "cuba_voltage_saturates": LayerSpec("cuba", -W, vth_mant=1000, i_decay=4096, v_decay=0),
    # no rotation, decay 1/4096: real part up, imaginary part down, both to the limits
    "rf_iz_saturates": LayerSpec("rf_iz", W, weight_imag=-W, vth_mant=64, sin_decay=0,
                                 cos_decay=4095),
}


@pytest.fixture(scope="module")
def lava_run():
    from lava.magma.core.run_conditions import RunSteps
    from lava.magma.core.run_configs import Loihi2SimCfg
    from lava.proc.dense.process import Dense
    from lava.proc.io.sink import RingBuffer as Sink
    from lava.proc.io.source import RingBuffer as Source
    from lava.proc.lif.process import LIF
    from lava.proc.rf_iz.process import RF_IZ

    from lava_proprio.sensors.graph import stop_graph

    x = np.ones((N_IN, STEPS), bool)
    src = Source(data=x.astype(np.int8))
    neurons, sinks = {}, {}
    for name, spec in CASES.items():
        n = spec.n_out
        if spec.kind == "cuba":
            # Lava adds 1 to du (ds_offset): du = iDecay - 1 gives the same 4096 - iDecay factor
            neuron = LIF(shape=(n,), du=spec.i_decay - 1, dv=spec.v_decay, vth=spec.vth_mant,
                         bias_mant=0)
            dense = Dense(weights=spec.weight, num_message_bits=0)
            src.s_out.connect(dense.s_in)
            dense.a_out.connect(neuron.a_in)
        else:
            neuron = RF_IZ(shape=(n,), period=10, alpha=0.0, state_exp=6, decay_bits=12,
                           vth=spec.vth_mant)
            neuron.sin_decay.init = np.array([spec.sin_decay])
            neuron.cos_decay.init = np.array([spec.cos_decay])
            for weight, port in ((spec.weight, neuron.a_real_in), (spec.weight_imag, neuron.a_imag_in)):
                dense = Dense(weights=weight, num_message_bits=0)
                src.s_out.connect(dense.s_in)
                dense.a_out.connect(port)
        sinks[name] = Sink(shape=(n,), buffer=STEPS)
        neuron.s_out.connect(sinks[name].a_in)
        neurons[name] = neuron
    try:
        src.run(condition=RunSteps(num_steps=STEPS), run_cfg=Loihi2SimCfg(select_tag="fixed_pt"))
        out = {}
        for name, neuron in neurons.items():
            names = ("u", "v") if CASES[name].kind == "cuba" else ("real", "imag")
            out[name] = (sinks[name].data.get().astype(bool),
                         *(getattr(neuron, k).get().astype(np.int64) for k in names))
    finally:
        stop_graph(src)
    return x, out


def _ours(spec, x, limits):
    net = FixedPointNetwork([spec], limits=limits)
    spikes = net.run(x)
    st = net._state[0]
    return spikes, st.x.copy(), st.y.copy()


@pytest.mark.parametrize("name", list(CASES))
def test_loihi_limits_equal_lavas_fixed_point_models(name, lava_run):
    x, out = lava_run
    spikes, x_state, y_state = out[name]
    mine = _ours(CASES[name], x, "loihi")
    np.testing.assert_array_equal(mine[0], spikes)
    np.testing.assert_array_equal(mine[1], x_state)
    np.testing.assert_array_equal(mine[2], y_state)
    # the case reaches a limit: the unbounded arithmetic ends elsewhere
    unbounded = _ours(CASES[name], x, "slayer")
    assert not (np.array_equal(unbounded[1], x_state) and np.array_equal(unbounded[2], y_state))


def test_the_cases_hit_the_limits_they_name(lava_run):
    _, out = lava_run
    limit = 2 ** 23 - 1
    u = out["cuba_current_wraps"][1]
    assert 0 < u.max() < limit  # wrapped back below the top, not pinned to it
    assert out["cuba_current_wraps"][0].sum() > 0
    assert out["cuba_voltage_saturates"][2].tolist() == [-limit, -limit]
    re, im = out["rf_iz_saturates"][1:]
    assert re.tolist() == [limit, limit] and im.tolist() == [-limit, -limit]


@pytest.mark.parametrize("first", ["rf_iz", "cuba"])
def test_after_settle_steps_of_silence_every_state_is_zero_from_the_largest(first, tmp_path):
    """settle_steps bounds how long netx's un-resettable neurons need to come to rest:
    from every state at the 24-bit limit (and spikes in flight), that many silent steps
    leave every state exactly 0."""
    import dataclasses

    from deploy_nets import make_blocks

    from lava_proprio.deploy import export_blocks, load_layers
    from lava_proprio.deploy.fixed_point import MAX_STATE, settle_steps

    layers = load_layers(export_blocks(make_blocks(first), tmp_path / "n.net"))
    steps = settle_steps(layers)
    assert 500 < steps < 5000
    for sign in (1, -1):
        net = FixedPointNetwork(layers, limits="loihi")
        for st in net._state:
            st.x[:], st.y[:], st.a[:] = sign * (MAX_STATE - 1), sign * (MAX_STATE - 1), 127
            if st.a_imag is not None:
                st.a_imag[:] = 127
        silent = np.zeros(layers[0].n_in)
        net.step(silent)
        assert all(st.x.any() or st.y.any() for st in net._state)  # far from rest after one step
        for _ in range(steps - 1):
            net.step(silent)
        assert all(not st.x.any() and not st.y.any() and not st.a.any() and (st.a_imag is None or not st.a_imag.any())
                   for st in net._state)
        assert not net.step(silent).any()
    leaky_current = [dataclasses.replace(layers[1], i_decay=0)]
    assert settle_steps(leaky_current) is None  # a current that never decays never settles
