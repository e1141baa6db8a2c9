"""SensorSource: a Lava Process that reads the live sensor stream over pyserial (model in models.py)."""

from __future__ import annotations

import os
import tempfile
import weakref

import numpy as np
from lava.magma.core.process.ports.ports import OutPort
from lava.magma.core.process.variable import Var

__all__ = ["SensorSource", "COUNT_NAMES"]

from lava_proprio.errors import positive_number, whole_number
from lava_proprio.lava_types import CheckedProcess
from lava_proprio.sensors.stream import DEFAULT_BAUD, ENCODINGS

#: Order of the entries of the ``counts`` Var.
COUNT_NAMES = ("samples", "bad_checksum", "malformed", "wrong_channels", "partial", "garbage_bytes",
               "spike_lines")


class SensorSource(CheckedProcess):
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
    encoding : {'pc', 'device'}
        ``'pc'``: the board sends readings (a SpindleEncoder makes the spikes);
        ``'device'``: the board also encodes, and ``spikes_out`` emits one of its
        1 ms spike steps per Lava step, in order: the board's stream paces the
        graph (each step waits up to ``stall_timeout_s`` for the next spike
        step; a stall emits no spikes). A board that sends the other kind
        stops the graph with a clear error.
    rate_hz : float or None
        The board's sample rate. When set, the first step also watches the
        stream for ``check_s`` and stops a board whose lines arrive slower than
        this rate, naming the baud rate it needs (see
        :meth:`~lava_proprio.sensors.SerialStream.check_link`), or one of the
        other kind. None: only the kind is checked, on the first samples.
    check_s : float
        How long that check watches the stream.
    max_lag_steps : int
        Device encoding: spike steps the source may fall behind the board
        before it drops the oldest (counted in ``spike_steps[1]``), so that the
        network's input stays within this many ms of the hand.
    print_error : bool
        Print the message of a failure that stops the graph to stderr (Lava's
        own error says only "1 Exception(s) occurred"). False where the caller
        reports :attr:`error` itself, as :class:`~lava_proprio.deploy.graph.DeployGraph`
        does (it raises it as a SensorError): the message is then printed once.

    Ports
    -----
    s_out : OutPort (C,)
        The latest reading of each channel (float).
    stalled_out : OutPort (1,)
        1 while the stream is stalled, else 0 (int32), for processes downstream
        that should not trust a held value; may be left unconnected.
    spikes_out : OutPort (2C,)
        Device encoding: the board's spikes of the step (Ia_0, II_0, Ia_1, ...,
        bool); all False with PC encoding. May be left unconnected.

    Vars
    ----
    stalled : (1,) int
        1 while the stream is stalled (``on_stall='hold'``).
    stalls : (1,) int
        Number of stalls so far.
    timestamp_us : (1,) int
        Board timestamp of the emitted sample (unwrapped).
    counts : (7,) int
        Parser counters, in the order of :data:`COUNT_NAMES`.
    spike_steps : (2,) int
        Device encoding: board steps emitted, and steps dropped for lag.

    Notes
    -----
    A failure (disconnect, stall with ``'raise'``) stops the graph: Lava raises a
    RuntimeError in the caller of ``run``; the source's own message (for example
    "serial port /dev/pts/3 disconnected: ...") is available afterwards as
    :attr:`error`, and printed to stderr by the model unless ``print_error`` is False.
    """

    def __init__(self, url: str, n_channels: int = 4, baudrate: int = DEFAULT_BAUD, stall_timeout_s: float = 0.5,
                 on_stall: str = "hold", startup_timeout_s: float = 5.0, encoding: str = "pc",
                 rate_hz: float | None = None, check_s: float = 0.5, max_lag_steps: int = 100,
                 print_error: bool = True, name=None, log_config=None):
        n_channels = whole_number(n_channels, "SensorSource: n_channels")
        max_lag_steps = whole_number(max_lag_steps, "SensorSource: max_lag_steps")
        if rate_hz is not None:
            rate_hz = positive_number(rate_hz, "SensorSource: rate_hz")
        stall_timeout_s = positive_number(stall_timeout_s, "SensorSource: stall_timeout_s")
        startup_timeout_s = positive_number(startup_timeout_s, "SensorSource: startup_timeout_s")
        check_s = positive_number(check_s, "SensorSource: check_s")
        super().__init__(url=str(url), n_channels=int(n_channels), baudrate=int(baudrate),
                         stall_timeout_s=float(stall_timeout_s), on_stall=on_stall,
                         startup_timeout_s=float(startup_timeout_s), encoding=encoding,
                         rate_hz=None if rate_hz is None else float(rate_hz), check_s=float(check_s),
                         max_lag_steps=int(max_lag_steps), print_error=bool(print_error), name=name,
                         log_config=log_config)
        if encoding not in ENCODINGS:
            raise ValueError(f"SensorSource: encoding must be one of {ENCODINGS}, got {encoding!r}")
        if on_stall not in ("hold", "raise"):
            raise ValueError(f"SensorSource: on_stall must be 'hold' or 'raise', got {on_stall!r}")
        fd, self._error_path = tempfile.mkstemp(prefix="lava-proprio-sensor-", suffix=".err")
        os.close(fd)
        # removed when the process object goes, or at the latest when Python exits (also after a
        # Ctrl-C, where __del__ never ran); only by this process, not by Lava's forked copies of it
        weakref.finalize(self, _remove_own_file, self._error_path, os.getpid())
        self.proc_params["error_path"] = self._error_path
        self.url = str(url)
        self.s_out = OutPort(shape=(int(n_channels),))
        self.stalled_out = OutPort(shape=(1,))
        self.spikes_out = OutPort(shape=(2 * int(n_channels),))
        self.spike_steps = Var(shape=(2,), init=np.zeros(2, dtype=np.int64))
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


def _remove_own_file(path: str, owner: int) -> None:
    if os.getpid() == owner:
        try:
            os.unlink(path)
        except OSError:
            pass
