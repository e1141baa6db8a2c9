"""Loading an exported model with lava-dl's netx (the path to the chip).

netx (lava-dl 0.6.0) does not pass an RF-IZ layer's integer ``sinDecay`` /
``cosDecay`` to ``lava.proc.rf_iz.RF_IZ``: it converts them to a period and
a decay (``slayer.neuron.rf.neuron_params``) and the process converts those
back with ``np.int32((1 - alpha) * sin(2 pi / period) * 4096)``, which
*truncates*. The float round trip lands just below the integer for many
values (e.g. cosDecay 3247 -> 3246.9999999999995 -> 3246 for period 10,
decay 0.02), so the Lava neuron decays differently from the trained one.
:func:`load_network` writes the file's exact integers back into the RF_IZ
processes' ``sin_decay``/``cos_decay`` Vars before the network is compiled,
which makes netx's own processes bit-exact with SLAYER (docs/deploy.md).
Files from :func:`~lava_proprio.deploy.export.export_blocks` also store the
decays nudged by 1e-6 where the round trip would truncate, so that plain
``hdf5.Network`` gets them right too; the Var fix covers any file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def rf_decay_roundtrip(sin_decay: float, cos_decay: float) -> tuple[int, int]:
    """The (sin, cos) decays netx's RF_IZ process ends up with for the stored values."""
    from lava.lib.dl.slayer.neuron.rf import neuron_params

    p = neuron_params({"sinDecay": sin_decay, "cosDecay": cos_decay, "vThMant": 64})
    s = (1 - p["decay"]) * np.sin(np.pi * 2 / p["period"])
    c = (1 - p["decay"]) * np.cos(np.pi * 2 / p["period"])
    return int(np.int32(s * (1 << 12))), int(np.int32(c * (1 << 12)))


def load_network(path, exact_rf_decays: bool = True):
    """``lava.lib.dl.netx.hdf5.Network`` for an exported file.

    Parameters
    ----------
    path : path
        netx HDF5 file.
    exact_rf_decays : bool
        Restore the RF-IZ layers' integer decays (see module docstring).
        False gives netx's behaviour unchanged.
    """
    from lava.lib.dl.netx import hdf5
    from lava.proc.rf_iz.process import RF_IZ

    from lava_proprio.deploy.export import load_layers

    path = Path(path)
    specs = load_layers(path)  # validates the file
    net = hdf5.Network(net_config=str(path))
    if exact_rf_decays:
        for spec, block in zip(specs, net.layers):
            neuron = getattr(block, "neuron", None)
            if spec.kind == "rf_iz" and isinstance(neuron, RF_IZ):
                neuron.sin_decay.init = np.array([spec.sin_decay])
                neuron.cos_decay.init = np.array([spec.cos_decay])
    return net
