"""A float probe Process for the source tests: records its input at every step.

lava.proc.io.sink.RingBuffer records int32 under the fixed_pt tag; the sources
send float readings, so the tests use this one (tagged for both).
"""

import numpy as np
from lava.magma.core.decorator import implements, requires, tag
from lava.magma.core.model.py.model import PyLoihiProcessModel
from lava.magma.core.model.py.ports import PyInPort
from lava.magma.core.model.py.type import LavaPyType
from lava.magma.core.process.ports.ports import InPort
from lava.magma.core.process.process import AbstractProcess
from lava.magma.core.process.variable import Var
from lava.magma.core.resources import CPU
from lava.magma.core.sync.protocols.loihi_protocol import LoihiProtocol


class Probe(AbstractProcess):
    def __init__(self, width: int, n_steps: int):
        super().__init__(n_steps=n_steps)
        self.a_in = InPort(shape=(width,))
        self.data = Var(shape=(width, n_steps), init=np.zeros((width, n_steps)))


@implements(proc=Probe, protocol=LoihiProtocol)
@requires(CPU)
@tag("floating_pt", "fixed_pt")
class PyProbeModel(PyLoihiProcessModel):
    a_in: PyInPort = LavaPyType(PyInPort.VEC_DENSE, float)
    data: np.ndarray = LavaPyType(np.ndarray, float)

    def run_spk(self):
        x = self.a_in.recv()
        t = self.time_step - 1
        if t < self.data.shape[1]:
            self.data[:, t] = x
