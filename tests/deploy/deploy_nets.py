"""Small SLAYER networks and inputs shared by the deploy tests (8-32-16-4, paper neuron parameters).

A module with a unique name (not conftest) so test files can import it whatever
other conftest modules the suite loads.
"""

import numpy as np
import torch

CUBA = {"threshold": 1.25, "current_decay": 0.25, "voltage_decay": 0.03}
RF_IZ = {"threshold": 1.0, "period": 10.0, "decay": 0.02}


def make_blocks(first="rf_iz", sizes=(8, 32, 16, 4), seed=0, weight_scale=2.0):
    import lava.lib.dl.slayer as slayer

    torch.manual_seed(seed)
    blocks = []
    for k, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        if k == 0 and first == "rf_iz":
            blocks.append(slayer.block.rf_iz.Dense(dict(RF_IZ), n_in, n_out, weight_scale=weight_scale))
        else:
            blocks.append(slayer.block.cuba.Dense(dict(CUBA), n_in, n_out, weight_scale=weight_scale))
    return torch.nn.ModuleList(blocks)


def slayer_forward(blocks, spikes):
    """Output spikes (bool) of the blocks for (C, T) or (N, C, T) input spikes."""
    x = torch.as_tensor(np.asarray(spikes, np.float32))
    squeeze = x.ndim == 2
    if squeeze:
        x = x[None]
    with torch.no_grad():
        for b in blocks:
            x = b(x)
    y = x.numpy() > 0
    return y[0] if squeeze else y


def random_spikes(n=8, steps=600, rate=0.2, seed=1):
    return np.random.default_rng(seed).random((n, steps)) < rate


def run_in_lava(spikes, nets: dict) -> dict:
    """Drive every Lava network of ``nets`` (name -> process with ``inp``/``out``) from one
    source of the (C, T) ``spikes`` in one Lava run; their output spikes (bool, (n_out, T))."""
    from lava.magma.core.run_conditions import RunSteps
    from lava.proc.io.sink import RingBuffer as Sink
    from lava.proc.io.source import RingBuffer as Source

    from lava_proprio.run_config import SimConfig
    from lava_proprio.sensors.graph import stop_graph  # stops a graph even after a model failed

    steps = spikes.shape[-1]
    src = Source(data=np.asarray(spikes).astype(np.int8))
    sinks = {}
    for key, net in nets.items():
        src.s_out.connect(net.inp)
        sinks[key] = Sink(shape=net.out.shape, buffer=steps)
        net.out.connect(sinks[key].a_in)
    try:
        src.run(condition=RunSteps(num_steps=steps), run_cfg=SimConfig(select_tag="fixed_pt"))
        return {k: s.data.get().astype(bool) for k, s in sinks.items()}
    finally:
        stop_graph(src)


def run_from_a_pty_board(run_dir, tmp_path, seconds, n_channels=4, window_ms=200):
    """``lava-proprio export`` of ``run_dir``, then ``lava-proprio run`` of the model from an emulated
    board on a pseudo-terminal for ``seconds``, deciding every ``window_ms``; the run's exit code."""
    from lava_proprio.cli import main
    from lava_proprio.sensors.emulator import PtyEmulator

    model = tmp_path / "model.net"
    assert main(["export", str(run_dir), "--out", str(model)]) == 0
    with PtyEmulator(n_channels=n_channels) as emu:
        emu.start()
        return main(["run", str(model), "--source", f"serial:{emu.url}", "--seconds", str(seconds),
                     "--window-ms", str(window_ms), "--every", "0"])
