"""Process model of :class:`~lava_proprio.encoding.process.SpindleEncoder`.

One CPU model, tagged 'floating_pt' (it computes in floats); the graph's
:class:`~lava_proprio.run_config.SimConfig` runs it also under
``select_tag='fixed_pt'``, which the integer networks need. Each time step it hands the
reading to :meth:`SpindleStream.step`, the code path of the batch encoder.
"""

from __future__ import annotations

import numpy as np
from lava.magma.core.decorator import implements, requires, tag
from lava.magma.core.model.py.model import PyLoihiProcessModel
from lava.magma.core.model.py.ports import PyInPort, PyOutPort
from lava.magma.core.model.py.type import LavaPyType
from lava.magma.core.resources import CPU
from lava.magma.core.sync.protocols.loihi_protocol import LoihiProtocol

from lava_proprio.encoding.conditioning import check_calibration
from lava_proprio.encoding.params import SpindleParams
from lava_proprio.encoding.population import Population
from lava_proprio.encoding.spindle_encoder.process import SpindleEncoder
from lava_proprio.encoding.stream import SpindleStream
from lava_proprio.time_cells import TimeCells


@implements(proc=SpindleEncoder, protocol=LoihiProtocol)
@requires(CPU)
@tag("floating_pt")
class PySpindleEncoderModel(PyLoihiProcessModel):
    """CPU model: readings in, Poisson spindle spikes out, same numbers as ``encode``."""

    a_in: PyInPort = LavaPyType(PyInPort.VEC_DENSE, float)
    trial_in: PyInPort = LavaPyType(PyInPort.VEC_DENSE, float)
    s_out: PyOutPort = LavaPyType(PyOutPort.VEC_DENSE, bool, precision=1)
    calibration: np.ndarray = LavaPyType(np.ndarray, float)
    gamma_dynamic: np.ndarray = LavaPyType(np.ndarray, float)
    gamma_static: np.ndarray = LavaPyType(np.ndarray, float)
    seed: np.ndarray = LavaPyType(np.ndarray, int)
    trial: np.ndarray = LavaPyType(np.ndarray, int)
    clipped: np.ndarray = LavaPyType(np.ndarray, int)

    def __init__(self, proc_params) -> None:
        super().__init__(proc_params)
        self._params = SpindleParams.from_dict(proc_params["params"])
        self._n_channels = int(proc_params["n_channels"])
        self._population = Population(int(proc_params["afferents_per_sensor"]),
                                      tuple(proc_params["gamma_spread"]))
        self._stream = None
        self._playing = None  # trial index being encoded; -1 idle; None before the first step
        self._clock = TimeCells.from_dict(proc_params["time_cells"])
        self._clock_window = proc_params["clock_window"]
        self._t = 0  # steps since the trial's start (the time cells' clock)
        n_clock = 0 if self._clock is None else self._clock.n_cells
        self._silent = np.zeros(self._population.n_outputs(self._n_channels) + n_clock, dtype=bool)

    def _make_stream(self) -> SpindleStream:
        # The stream keeps references to the Var arrays, so Var.set() (in place)
        # takes effect at the next step.
        stream = SpindleStream(self.calibration, self.gamma_dynamic, self.gamma_static, params=self._params,
                               seed=int(self.seed[0]),
                               afferents_per_sensor=self._population.n,
                               gamma_spread=self._population.gamma_spread)
        stream.calibration = self.calibration
        stream.gamma_dynamic = self.gamma_dynamic
        stream.gamma_static = self.gamma_static
        stream.clipped = self.clipped
        return stream

    def on_var_update(self) -> None:
        # A calibration set from outside must still be (min < max) per channel,
        # and the drives must stay >= 0 across the population's spread.
        check_calibration(self.calibration, self._n_channels)
        self._population.drive_levels(self.gamma_dynamic, self.gamma_static)

    def run_spk(self) -> None:
        reading = self.a_in.recv()
        if self.trial_in.csp_ports:
            index = int(round(float(self.trial_in.recv()[0])))
        else:
            index = int(self.trial[0]) if self._playing is None else self._playing
        if self._stream is None:
            self._stream = self._make_stream()
        if index < 0:
            if self._playing != -1:
                self._playing = -1
                self.trial[0] = -1
            self.s_out.send(self._silent)
            return
        if index != self._playing:
            self._stream.seed = int(self.seed[0])
            self._stream.reset(reading, index)
            self._playing = index
            self.trial[0] = index
            self._t = 0
        spikes = self._stream.step(reading)
        if self._clock is not None:
            if self._clock_window and self._t >= self._clock_window and not self.trial_in.csp_ports:
                self._t = 0  # a live stream: the Decision's next window starts
            spikes = np.concatenate([spikes, self._clock.at(self._t)])
        self._t += 1
        self.s_out.send(spikes)
