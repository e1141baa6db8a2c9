"""The Lava run configuration of the package's graphs.

Each ProcessModel is tagged for what it is: the sources and the spindle
encoder compute in floats (``floating_pt``), the fused network in integers
(``fixed_pt``), the Decision counts integer spikes (exact under either).
netx's neuron processes have a model per tag, and the graph runs them as
fixed point (bit-exact with SLAYER's export). :class:`SimConfig` is
``Loihi2SimCfg`` with one addition: under a ``select_tag`` a process that has
no model of that tag but a ``floating_pt`` one runs on that (a float reading
source in a fixed-point network), instead of failing.

A base module: it imports nothing of the package.
"""

from __future__ import annotations

from lava.magma.core.run_configs import Loihi2SimCfg

__all__ = ["SimConfig"]


class SimConfig(Loihi2SimCfg):
    """``Loihi2SimCfg(select_tag=...)`` that runs float-only processes on their float model.

    Parameters are ``Loihi2SimCfg``'s; ``select_tag`` defaults to ``"fixed_pt"``.
    """

    def __init__(self, *args, select_tag: str | None = "fixed_pt", **kwargs):
        super().__init__(*args, select_tag=select_tag, **kwargs)

    def select(self, process, proc_models):
        if self.select_tag is not None and not any(self.select_tag in pm.tags for pm in proc_models):
            floats = [pm for pm in proc_models if "floating_pt" in pm.tags]
            if floats:
                return floats[0]
        return super().select(process, proc_models)
