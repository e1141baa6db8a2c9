"""Loading an exported model with lava-dl's netx (the path to the chip).

:func:`load_network` builds ``lava.lib.dl.netx.hdf5.Network`` for a file and
writes the file's exact RF-IZ integer decays back into netx's RF_IZ processes'
``sin_decay``/``cos_decay`` Vars before the network is compiled, which makes
netx's own processes bit-exact with SLAYER for any file (the round trip that
needs it is described in :mod:`lava_proprio.deploy.netx_file`; docs/deploy.md).
"""

from __future__ import annotations

import numpy as np

from lava_proprio.deploy.netx_file import NetxFile, load_layers


def load_network(path, exact_rf_decays: bool = True):
    """``lava.lib.dl.netx.hdf5.Network`` for an exported file.

    Parameters
    ----------
    path : path or NetxFile
        netx HDF5 file (or one already read with
        :func:`~lava_proprio.deploy.netx_file.read_netx`, so it is not parsed again).
    exact_rf_decays : bool
        Restore the RF-IZ layers' integer decays (see module docstring).
        False gives netx's behaviour unchanged.
    """
    from lava.lib.dl.netx import hdf5
    from lava.proc.rf_iz.process import RF_IZ

    if isinstance(path, NetxFile):
        path, specs = path.path, path.layers
    else:
        specs = load_layers(path)  # validates the file
    net = hdf5.Network(net_config=str(path))
    if exact_rf_decays:
        for spec, block in zip(specs, net.layers):
            neuron = getattr(block, "neuron", None)
            if spec.kind == "rf_iz" and isinstance(neuron, RF_IZ):
                neuron.sin_decay.init = np.array([spec.sin_decay])
                neuron.cos_decay.init = np.array([spec.cos_decay])
    return net
