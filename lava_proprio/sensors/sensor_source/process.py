"""SensorSource: a Lava Process that reads the live sensor stream over pyserial (model in models.py)."""

from __future__ import annotations

import os
import tempfile

import numpy as np
from lava.magma.core.process.ports.ports import OutPort
from lava.magma.core.process.process import AbstractProcess
from lava.magma.core.process.variable import Var

__all__ = ["SensorSource", "COUNT_NAMES"]

#: Order of the entries of the ``counts`` Var.
COUNT_NAMES = ("samples", "bad_checksum", "malformed", "wrong_channels", "partial", "garbage_bytes")


class SensorSource(AbstractProcess):
    """Emits the latest sample of the sensor board at every step, never blocking on the port.

    The port (any pyserial URL: ``/dev/ttyUSB0``, ``socket://host:port``, a pty
    path; ``loop://`` opens an empty loop-back inside the Lava process) is opened
    by the ProcessModel when the graph starts, and read by a background thread
    (:class:`~lava_proprio.sensors.SerialStream`). The first step waits up to
    ``startup_timeout_s`` for a first valid sample; after that each step takes
    the latest complete sample. Lines that fail the protocol are skipped and
    counted (``counts``).

    Parameters
    ----------
    url : str
        pyserial URL of the board.
    n_channels : int
        Values per line (the paper's hand: 4).
    baudrate : int
        For real UARTs.
    stall_timeout_s : float
        No new sample for this long is a stall.
    on_stall : {'hold', 'raise'}
        ``'hold'``: keep emitting the last sample and set ``stalled`` to 1 until
        samples come again; ``'raise'``: stop the graph with
        :class:`~lava_proprio.sensors.SensorStalled`.
    startup_timeout_s : float
        How long the first step waits for a first valid sample.

    Ports
    -----
    s_out : OutPort (C,)
        The latest reading of each channel (float).
    stalled_out : OutPort (1,)
        1 while the stream is stalled, else 0 (int32), for processes downstream
        that should not trust a held value; may be left unconnected.

    Vars
    ----
    stalled : (1,) int
        1 while the stream is stalled (``on_stall='hold'``).
    stalls : (1,) int
        Number of stalls so far.
    timestamp_us : (1,) int
        Board timestamp of the emitted sample (unwrapped).
    counts : (6,) int
        Parser counters, in the order of :data:`COUNT_NAMES`.

    Notes
    -----
    A failure (disconnect, stall with ``'raise'``) stops the graph: Lava raises a
    RuntimeError in the caller of ``run``; the source's own message (for example
    "serial port /dev/pts/3 disconnected: ...") is printed to stderr by the model
    and is available afterwards as :attr:`error`.
    """

    def __init__(self, url: str, n_channels: int = 4, baudrate: int = 115200, stall_timeout_s: float = 0.5,
                 on_stall: str = "hold", startup_timeout_s: float = 5.0, name=None, log_config=None):
        super().__init__(url=str(url), n_channels=int(n_channels), baudrate=int(baudrate),
                         stall_timeout_s=float(stall_timeout_s), on_stall=on_stall,
                         startup_timeout_s=float(startup_timeout_s), name=name, log_config=log_config)
        if on_stall not in ("hold", "raise"):
            raise ValueError(f"SensorSource: on_stall must be 'hold' or 'raise', got {on_stall!r}")
        if int(n_channels) < 1:
            raise ValueError(f"SensorSource: n_channels must be >= 1, got {n_channels}")
        if not stall_timeout_s > 0 or not startup_timeout_s > 0:
            raise ValueError("SensorSource: stall_timeout_s and startup_timeout_s must be positive")
        fd, self._error_path = tempfile.mkstemp(prefix="lava-proprio-sensor-", suffix=".err")
        os.close(fd)
        self.proc_params["error_path"] = self._error_path
        self.url = str(url)
        self.s_out = OutPort(shape=(int(n_channels),))
        self.stalled_out = OutPort(shape=(1,))
        self.stalled = Var(shape=(1,), init=np.zeros(1, dtype=np.int64))
        self.stalls = Var(shape=(1,), init=np.zeros(1, dtype=np.int64))
        self.timestamp_us = Var(shape=(1,), init=np.full(1, -1, dtype=np.int64))
        self.counts = Var(shape=(len(COUNT_NAMES),), init=np.zeros(len(COUNT_NAMES), dtype=np.int64))

    @property
    def error(self) -> str | None:
        """The message of the failure that stopped the graph, if any."""
        try:
            with open(self._error_path, encoding="utf-8") as fh:
                text = fh.read().strip()
        except OSError:
            return None
        return text or None

    def count_dict(self) -> dict:
        """``counts`` as a dict keyed by :data:`COUNT_NAMES` (reads the Var)."""
        return dict(zip(COUNT_NAMES, (int(x) for x in self.counts.get())))

    def __del__(self):
        try:
            os.unlink(self._error_path)
        except (OSError, AttributeError):
            pass
