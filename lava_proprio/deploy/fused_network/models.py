"""ProcessModels (CPU, ``fixed_pt``: integer arithmetic) of the fused network's Processes.

All keep their work in numpy objects shared with the batch API
(:class:`~lava_proprio.deploy.fixed_point.FixedPointNetwork`,
:class:`~lava_proprio.deploy.decision.state.DecisionState`) and touch as few ports
per step as the graph needs: on a CPU each port costs a channel transfer (and
thread wake-ups) per step, and each process a round trip with Lava's runtime,
which is most of a step's price.
"""

from __future__ import annotations

import numpy as np
from lava.magma.core.decorator import implements, requires, tag
from lava.magma.core.model.py.model import PyLoihiProcessModel
from lava.magma.core.model.py.ports import PyInPort, PyOutPort
from lava.magma.core.model.py.type import LavaPyType
from lava.magma.core.resources import CPU
from lava.magma.core.sync.protocols.loihi_protocol import LoihiProtocol

from lava_proprio.deploy.decision.models import DecisionRunner, DecisionVars
from lava_proprio.deploy.fixed_point import FixedPointNetwork
from lava_proprio.deploy.fused_network.process import DecidingNetwork, FusedNetwork
from lava_proprio.lava_types import int64_var, trial_in_port


class _AbstractFusedNetworkModel(PyLoihiProcessModel):
    """Every layer's integer dynamics in one ``run_spk`` (base of the two models below)."""

    inp: PyInPort = LavaPyType(PyInPort.VEC_DENSE, np.int8, precision=1)
    out: PyOutPort = LavaPyType(PyOutPort.VEC_DENSE, np.int8, precision=1)
    trial_in: PyInPort = trial_in_port()
    spike_count: np.ndarray = int64_var()

    def __init__(self, proc_params):
        super().__init__(proc_params)
        self.net = FixedPointNetwork(proc_params["layers"], limits=proc_params["limits"])
        self.has_trial = proc_params["trial_input"]
        self._trial = -1

    def _network_step(self):
        x = self.inp.recv()
        trial = None
        if self.has_trial:
            trial = int(self.trial_in.recv()[0])
            if trial != self._trial:  # a new trial starts from rest, as in training
                self._trial = trial
                self.net.reset()
        s = self.net.step(x)
        self.spike_count += s
        return s, trial

    def run_spk(self):
        raise NotImplementedError


@implements(proc=FusedNetwork, protocol=LoihiProtocol)
@requires(CPU)
@tag("fixed_pt")
class PyFusedNetworkModel(_AbstractFusedNetworkModel):
    """The network only: spikes in, spikes out."""

    def run_spk(self):
        s, _ = self._network_step()
        self.out.send(s)


@implements(proc=DecidingNetwork, protocol=LoihiProtocol)
@requires(CPU)
@tag("fixed_pt")
class PyDecidingNetworkModel(DecisionVars, _AbstractFusedNetworkModel):
    """The fused network and the Decision in one ``run_spk`` (one process fewer)."""

    def __init__(self, proc_params):
        super().__init__(proc_params)
        self.decision = DecisionRunner(proc_params["decision"])

    def run_spk(self):
        s, trial = self._network_step()
        self.out.send(s)
        self.decision.step(self, s, trial)

    def _host(self):
        # the end of a run (lava-nc 0.10 has no public hook for it): time spent
        # paused by the host is not an overrun
        super()._host()
        self.decision.restart_clock()
