"""The SensorSource's CPU ProcessModel (``floating_pt``: readings are floats)."""

from __future__ import annotations

import sys
import time

import numpy as np
from lava.magma.core.decorator import implements, requires, tag
from lava.magma.core.model.py.model import PyLoihiProcessModel
from lava.magma.core.model.py.ports import PyOutPort
from lava.magma.core.model.py.type import LavaPyType
from lava.magma.core.resources import CPU
from lava.magma.core.sync.protocols.loihi_protocol import LoihiProtocol

from lava_proprio.lava_types import int64_var, readings_out_port
from lava_proprio.sensors.sensor_source.process import SensorSource
from lava_proprio.sensors.stream import SensorError, SensorStalled, SerialStream

__all__ = ["PySensorSourceModel"]


@implements(proc=SensorSource, protocol=LoihiProtocol)
@requires(CPU)
@tag("floating_pt")
class PySensorSourceModel(PyLoihiProcessModel):
    """Takes the latest sample of a :class:`SerialStream` at every step."""

    s_out: PyOutPort = readings_out_port()
    stalled_out: PyOutPort = LavaPyType(PyOutPort.VEC_DENSE, np.int32, precision=32)
    spikes_out: PyOutPort = LavaPyType(PyOutPort.VEC_DENSE, bool, precision=1)
    stalled: np.ndarray = int64_var()
    stalls: np.ndarray = int64_var()
    timestamp_us: np.ndarray = int64_var()
    counts: np.ndarray = int64_var()
    spike_steps: np.ndarray = int64_var()

    def __init__(self, proc_params):
        super().__init__(proc_params)
        self._stream: SerialStream | None = None
        self._pending_error: SensorError | None = None
        self._failed = False
        self._last = np.zeros(int(proc_params["n_channels"]))
        self._stalled_msg = np.zeros(1, dtype=np.int32)
        self._no_spikes = np.zeros(2 * int(proc_params["n_channels"]), dtype=bool)
        self._spikes = self._no_spikes

    def _fail(self, exc: SensorError):
        # Raising inside run_spk would leave the processes downstream waiting for
        # this step's message forever (Lava hangs). So the step still sends (the
        # last reading, or zeros), and the error is raised in the post-management
        # phase of the same step, where no port is waiting; Lava then stops the
        # graph and raises in the caller of run().
        msg = f"SensorSource({self.proc_params['url']}): {exc}"
        try:
            with open(self.proc_params["error_path"], "w", encoding="utf-8") as fh:
                fh.write(msg + "\n")
        except OSError:
            pass
        if self.proc_params["print_error"]:
            print(msg, file=sys.stderr, flush=True)
        if self._stream is not None:
            self._stream.close()
        self._pending_error = exc

    def post_guard(self):
        return self._pending_error is not None

    def run_post_mgmt(self):
        exc, self._pending_error = self._pending_error, None
        raise exc

    def _step_sample(self):
        p = self.proc_params
        if self._stream is None:
            self._stream = SerialStream(p["url"], p["n_channels"], baudrate=p["baudrate"],
                                        encoding=p["encoding"])
            self._stream.wait_first(p["startup_timeout_s"])
            if p["rate_hz"] is not None:
                self._stream.check_link(p["rate_hz"], window_s=p["check_s"])
            else:
                self._stream.check_kind()
            if p["encoding"] == "device":
                self._stream.drop_spikes()  # steps made while starting are stale: start live
        if p["encoding"] == "device":
            self._spikes = self._next_spikes()
        sample = self._stream.latest()
        age = time.monotonic() - sample.arrival
        if age > p["stall_timeout_s"]:
            if not self.stalled[0]:
                self.stalls[0] += 1
                self.stalled[0] = 1
            if p["on_stall"] == "raise":
                raise SensorStalled(f"no sample for {age:.3f} s (stall_timeout_s={p['stall_timeout_s']:g})")
        else:
            self.stalled[0] = 0
        return sample

    def _next_spikes(self):
        """The board's next spike step (waiting up to the stall timeout), or no spikes on a stall."""
        p = self.proc_params
        dropped = self._stream.trim_spikes(p["max_lag_steps"])
        self.spike_steps[1] += dropped
        # while stalled, do not wait at every step: the graph keeps its pace, without spikes
        step = self._stream.next_spikes(timeout_s=0.0 if self.stalled[0] else p["stall_timeout_s"])
        if step is None:
            return self._no_spikes  # the stall itself is seen on the readings below
        self.spike_steps[0] += 1
        return step.spikes

    def run_spk(self):
        if self._pending_error is None and not self._failed:
            try:
                sample = self._step_sample()
            except SensorError as exc:
                self._failed = True
                self._fail(exc)
            else:
                self._last = sample.values
                self.timestamp_us[0] = sample.timestamp_us
                c = self._stream.parser.counts
                self.counts[:] = (c.samples, c.bad_checksum, c.malformed, c.wrong_channels, c.partial,
                                  c.garbage_bytes, c.spike_lines)
        self.s_out.send(self._last)
        self._stalled_msg[0] = self.stalled[0]
        self.stalled_out.send(self._stalled_msg)
        self.spikes_out.send(self._spikes if self._pending_error is None and not self._failed
                             else self._no_spikes)
