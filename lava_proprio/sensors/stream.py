"""A non-blocking reader of the sensor stream over any pyserial URL.

A background thread reads whatever bytes the port has, parses them with
:class:`~lava_proprio.sensors.protocol.LineParser` and keeps the latest complete
sample (and, while capturing, every sample in a queue for the recorder). The
consumer never blocks on the port: it asks for the latest sample, and checks for
stalls and disconnects, which the thread reports instead of hanging.
"""

from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass

import numpy as np

from lava_proprio.sensors.protocol import LineParser

__all__ = ["Sample", "SerialStream", "SensorError", "SensorDisconnected", "SensorStalled"]


class SensorError(OSError):
    """The sensor stream failed (a subclass of OSError: the CLI prints it as one line)."""


class SensorDisconnected(SensorError, ConnectionError):
    """The port closed or failed while reading."""


class SensorStalled(SensorError, TimeoutError):
    """No valid sample arrived within the stall timeout."""


@dataclass(frozen=True)
class Sample:
    """One parsed sample."""

    timestamp_us: int      # board clock, unwrapped
    values: np.ndarray     # (C,) float64
    arrival: float         # time.monotonic() when the line was complete
    index: int             # count of valid samples before this one


class SerialStream:
    """Reads the wire protocol from a pyserial URL in a background thread.

    Parameters
    ----------
    url : str or serial.SerialBase
        Any pyserial URL (``/dev/ttyUSB0``, ``socket://host:port``, ``loop://``,
        a pty path) or an already open port object.
    n_channels : int
        Values per line.
    baudrate : int
        For real UARTs; ignored by sockets and ptys.
    read_timeout_s : float
        How long one read waits for the first byte; bounds how fast :meth:`close`
        returns.
    capture : bool
        Queue every sample from the first one on (as :meth:`start_capture`).
    **serial_kwargs
        Passed to ``serial.serial_for_url``.
    """

    def __init__(self, url, n_channels: int, baudrate: int = 115200, read_timeout_s: float = 0.02,
                 capture: bool = False, **serial_kwargs):
        self.url = url if isinstance(url, str) else getattr(url, "name", None) or repr(url)
        self.n_channels = int(n_channels)
        self.parser = LineParser(self.n_channels)
        self._lock = threading.Lock()
        self._new = threading.Condition(self._lock)
        self._latest: Sample | None = None
        self._capture: collections.deque | None = collections.deque() if capture else None
        self._error: BaseException | None = None
        self._stop = threading.Event()
        self.opened_at = time.monotonic()
        if isinstance(url, str):
            import serial

            try:
                self._port = serial.serial_for_url(url, baudrate=baudrate, timeout=read_timeout_s,
                                                   **serial_kwargs)
            except (serial.SerialException, OSError, ValueError) as exc:
                raise SensorDisconnected(f"cannot open serial port {url}: {exc}") from exc
            self._own_port = True
        else:
            self._port = url
            self._port.timeout = read_timeout_s
            self._own_port = False
        self._thread = threading.Thread(target=self._read_loop, name=f"SerialStream({self.url})", daemon=True)
        self._thread.start()

    # reader thread --------------------------------------------------------------------------
    def _read_loop(self):
        port = self._port
        while not self._stop.is_set():
            try:
                waiting = port.in_waiting
                data = port.read(waiting if waiting else 1)
                if data and waiting <= 1:
                    data += _drain_socket(port)
            except BaseException as exc:  # noqa: BLE001 - any failure of the port ends the stream
                if not self._stop.is_set():
                    with self._lock:
                        self._error = exc
                        self._new.notify_all()
                return
            if not data:
                continue
            now = time.monotonic()
            samples = self.parser.feed(data)
            if samples:
                with self._lock:
                    for t, values in samples:
                        s = Sample(t, values, now, self.parser.counts.samples - 1)
                        self._latest = s
                        if self._capture is not None:
                            self._capture.append(s)
                    self._new.notify_all()

    # consumer API ---------------------------------------------------------------------------
    @property
    def counts(self) -> dict:
        """Parser counters: samples, bad_checksum, malformed, wrong_channels, partial, garbage_bytes."""
        return self.parser.counts.as_dict()

    def _raise_if_failed(self):
        if self._error is not None:
            raise SensorDisconnected(f"serial port {self.url} disconnected: {self._error}") from self._error

    def check(self):
        """Raise :class:`SensorDisconnected` if the reader thread has stopped on an error."""
        with self._lock:
            self._raise_if_failed()

    def latest(self) -> Sample | None:
        """The latest complete sample (None before the first); raises if disconnected."""
        with self._lock:
            self._raise_if_failed()
            return self._latest

    def wait_first(self, timeout_s: float) -> Sample:
        """Block until a first valid sample arrives; raise SensorStalled after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while self._latest is None:
                self._raise_if_failed()
                left = deadline - time.monotonic()
                if left <= 0:
                    c = self.parser.counts
                    why = f" (last bad line: {self.parser.last_error})" if self.parser.last_error else ""
                    raise SensorStalled(
                        f"no valid sample from {self.url} within {timeout_s:g} s: {c.garbage_bytes} garbage "
                        f"bytes, {c.malformed} malformed, {c.bad_checksum} bad-checksum, {c.wrong_channels} "
                        f"lines with another channel count than {self.n_channels}{why}")
                self._new.wait(left)
            return self._latest

    def start_capture(self):
        """Start queueing every new sample (earlier ones are discarded)."""
        with self._lock:
            self._capture = collections.deque()

    def stop_capture(self):
        with self._lock:
            self._capture = None

    def next_sample(self, timeout_s: float) -> Sample:
        """The next captured sample, waiting at most ``timeout_s`` (then SensorStalled)."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            if self._capture is None:
                raise RuntimeError("next_sample() needs start_capture() first")
            while not self._capture:
                self._raise_if_failed()
                left = deadline - time.monotonic()
                if left <= 0:
                    raise SensorStalled(f"no valid sample from {self.url} for {timeout_s:g} s (stalled)")
                self._new.wait(left)
            return self._capture.popleft()

    def close(self):
        """Stop the reader thread and close the port (if this stream opened it)."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        if self._own_port:
            try:
                self._port.close()
            except Exception:  # noqa: BLE001 - closing a port that already failed
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _drain_socket(port) -> bytes:
    """What a ``socket://`` port holds beyond its first byte, without waiting.

    pyserial's socket ``in_waiting`` says only 0 or 1, so reading ``in_waiting``
    bytes would take the stream one byte per call (about 200 kB/s: long garbage
    lines would starve the valid ones). Serial ports and ptys report their real
    count and need nothing more.
    """
    import serial

    sock = getattr(port, "_socket", None)
    if sock is None:
        return b""
    try:
        data = sock.recv(1 << 16)
    except (BlockingIOError, InterruptedError):
        return b""
    except OSError as exc:
        raise serial.SerialException(f"read failed: {exc}") from exc
    if not data:
        raise serial.SerialException("socket disconnected")
    return data
