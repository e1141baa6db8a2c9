"""A non-blocking reader of the sensor stream over any pyserial URL.

A background thread reads whatever bytes the port has, parses them with
:class:`~lava_proprio.sensors.protocol.LineParser` and keeps the latest complete
sample (and, while capturing, every sample in a queue for the recorder). The
consumer never blocks on the port: it asks for the latest sample, and checks for
stalls and disconnects, which the thread reports instead of hanging.

A board that encodes spikes itself (``encoding='device'``) also sends a spike
line per 1 ms step; the stream queues those steps for a consumer that takes one
per step, and captures them beside the samples. :meth:`SerialStream.check_link`
stops a board that sends the other kind of stream, or whose lines arrive
slower than its sample rate (a baud rate too low for the stream), with the
baud rate it needs.
"""

from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass

import numpy as np

from lava_proprio.errors import whole_number
from lava_proprio.sensors.protocol import SPIKE_TAG, TAG, LineParser

__all__ = ["Sample", "SpikeStep", "SerialStream", "SensorError", "SensorDisconnected", "SensorStalled",
           "WrongStreamKind", "LinkTooSlow", "DEFAULT_BAUD", "ENCODINGS", "STALE_S", "live_start", "required_baud"]

#: Default UART baud rate: 4 sensors of readings need >= 230400, with device spikes >= 460800
#: (docs/hardware.md); 921600 leaves room for both and for 16 sensors of readings.
DEFAULT_BAUD = 921600
#: Where the spikes are made: on the PC (the board sends readings) or on the board.
ENCODINGS = ("pc", "device")
#: Standard UART rates, for the advice of :class:`LinkTooSlow`.
STANDARD_BAUDS = (115200, 230400, 460800, 921600, 1500000, 2000000)
#: Share of a link's bytes/s a stream may use (start/stop bits aside: 8N1 is counted exactly).
LINK_HEADROOM = 0.9


class SensorError(OSError):
    """The sensor stream failed (a subclass of OSError: the CLI prints it as one line)."""


class SensorDisconnected(SensorError, ConnectionError):
    """The port closed or failed while reading."""


class SensorStalled(SensorError, TimeoutError):
    """No valid sample arrived within the stall timeout."""


class WrongStreamKind(SensorError):
    """The board sends device-encoded spikes where readings only were expected, or the reverse."""


class LinkTooSlow(SensorError):
    """The board's lines arrive slower than its sample rate (usually: the baud rate is too low)."""


def required_baud(bytes_per_s: float) -> int | None:
    """The smallest standard baud rate that carries ``bytes_per_s`` (8N1, with headroom); None if none does."""
    for baud in STANDARD_BAUDS:
        if baud / 10.0 * LINK_HEADROOM >= bytes_per_s:
            return baud
    return None


@dataclass(frozen=True)
class Sample:
    """One parsed sample."""

    timestamp_us: int      # board clock, unwrapped
    values: np.ndarray     # (C,) float64
    arrival: float         # time.monotonic() when the line was complete
    index: int             # count of valid samples before this one


@dataclass(frozen=True)
class SpikeStep:
    """One 1 ms step of a device-encoding board."""

    timestamp_us: int      # board clock, unwrapped
    spikes: np.ndarray     # (2C,) bool: Ia_0, II_0, Ia_1, ...
    arrival: float         # time.monotonic() when the line was complete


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
    encoding : {'pc', 'device'}
        ``'device'``: the board also sends spike lines; keep them (:meth:`next_spikes`,
        and captured with the samples).
    **serial_kwargs
        Passed to ``serial.serial_for_url``.
    """

    #: Spike steps held for :meth:`next_spikes` (10 s); older ones are dropped and counted.
    SPIKE_QUEUE = 10000

    def __init__(self, url, n_channels: int, baudrate: int = DEFAULT_BAUD, read_timeout_s: float = 0.02,
                 capture: bool = False, encoding: str = "pc", **serial_kwargs):
        if encoding not in ENCODINGS:
            raise ValueError(f"encoding must be one of {ENCODINGS}, got {encoding!r}")
        self.url = url if isinstance(url, str) else getattr(url, "name", None) or repr(url)
        self.n_channels = whole_number(n_channels, "n_channels")
        self.encoding = encoding
        self.baudrate = int(baudrate)
        self.parser = LineParser(self.n_channels, spikes=encoding == "device")
        self._spike_queue: collections.deque = collections.deque()
        self._spike_capture: list | None = [] if capture else None
        #: Spike steps dropped from a full :meth:`next_spikes` queue (the consumer fell behind).
        self.spikes_dropped = 0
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
            steps = self.parser.pop_spikes() if self.parser.spikes else ()
            if samples or steps:
                with self._lock:
                    first = self.parser.counts.samples - len(samples)
                    for i, (t, values) in enumerate(samples):
                        s = Sample(t, values, now, first + i)
                        self._latest = s
                        if self._capture is not None:
                            self._capture.append(s)
                    for t, spikes in steps:
                        step = SpikeStep(t, spikes, now)
                        if len(self._spike_queue) >= self.SPIKE_QUEUE:
                            self._spike_queue.popleft()
                            self.spikes_dropped += 1
                        self._spike_queue.append(step)
                        if self._spike_capture is not None:
                            self._spike_capture.append(step)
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
        """Start queueing every new sample, and spike step (earlier ones are discarded)."""
        with self._lock:
            self._capture = collections.deque()
            self._spike_capture = []

    def stop_capture(self) -> list:
        """Stop capturing; returns the spike steps captured since :meth:`start_capture`."""
        with self._lock:
            self._capture = None
            steps, self._spike_capture = self._spike_capture or [], None
            return steps

    def wait_spikes_until(self, timestamp_us: int, timeout_s: float) -> bool:
        """Wait until a captured spike step at or after ``timestamp_us`` arrived; False on timeout."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while not (self._spike_capture and self._spike_capture[-1].timestamp_us >= timestamp_us):
                self._raise_if_failed()
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._new.wait(left)
            return True

    def next_spikes(self, timeout_s: float = 0.0) -> SpikeStep | None:
        """The oldest spike step not taken yet, waiting up to ``timeout_s``; None if none came."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while not self._spike_queue:
                self._raise_if_failed()
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._new.wait(left)
            return self._spike_queue.popleft()

    def trim_spikes(self, max_lag: int) -> int:
        """Drop the oldest queued spike steps beyond ``max_lag``; returns how many were dropped."""
        with self._lock:
            n = max(0, len(self._spike_queue) - int(max_lag))
            for _ in range(n):
                self._spike_queue.popleft()
            return n

    def drop_spikes(self) -> int:
        """Empty the spike queue (steps made before the consumer started); returns how many."""
        return self.trim_spikes(0)

    def check_kind(self, wait_s: float = 0.05) -> None:
        """WrongStreamKind if the board sends the other kind of stream than ``encoding``.

        Call after :meth:`wait_first`. A device-encoding board sends a spike line
        within 1 ms of each sample, so ``encoding='device'`` waits up to
        ``wait_s`` for the first one.
        """
        c = self.parser.counts
        if self.encoding == "pc" and c.spike_lines:
            raise WrongStreamKind(
                f"{self.url}: the board sends device-encoded spikes ($LS lines) beside its readings; "
                f"pass --encoding device (or flash it with LP_DEVICE_ENCODING 0 for readings only)")
        if self.encoding == "device":
            deadline = time.monotonic() + wait_s
            while c.spike_lines == 0 and time.monotonic() < deadline:
                time.sleep(0.005)
                self.check()
            if c.spike_lines == 0 and c.samples:
                raise WrongStreamKind(
                    f"{self.url}: the board sends readings only, no device-encoded spikes ($LS lines); "
                    f"pass --encoding pc (or flash it with LP_DEVICE_ENCODING 1)")

    def check_link(self, rate_hz: float, window_s: float = 1.0) -> dict:
        """Watch the stream for ``window_s`` and stop a board that cannot be used as configured.

        Raises :class:`WrongStreamKind` as :meth:`check_kind`; :class:`LinkTooSlow` when fewer than 90 % of the
        lines the board's clock says it made in the window arrived (counted on
        the board's timestamps, so a busy PC does not matter), naming the baud
        rate the stream needs. Call after :meth:`wait_first`. Returns what it
        measured: ``lines_per_s`` (on the board's clock), ``bytes_per_s`` the
        stream needs, ``baud`` (the smallest standard rate that carries it).
        """
        self.start_capture()
        deadline = time.monotonic() + window_s
        while time.monotonic() < deadline:
            time.sleep(min(0.05, max(0.0, deadline - time.monotonic())))
            self.check()
        with self._lock:
            samples = list(self._capture)
        samples = samples[live_start(samples):] if samples else samples  # not a backlog read in a burst
        steps = self.stop_capture()
        self.check_kind()
        c = self.parser.counts
        ts = np.array([x.timestamp_us for x in samples], dtype=np.float64)
        n = max(len(ts) - 1, 0)
        span_us = float(ts[-1] - ts[0]) if n else 0.0
        lp_bytes = self.parser.line_bytes[TAG] / max(c.samples, 1)
        ls_bytes = self.parser.line_bytes[SPIKE_TAG] / max(c.spike_lines, 1)
        need = rate_hz * lp_bytes + (1000.0 * ls_bytes if self.encoding == "device" else 0.0)
        baud = required_baud(need)
        out = {"lines_per_s": n / span_us * 1e6 if span_us > 0 else float("nan"),
               "bytes_per_s": need, "baud": baud}
        if n < 2 or span_us <= 0:
            return out
        # A board sampling at rate_hz stamps its lines on that rate's grid, also when lines are lost.
        phase = (ts - ts[0]) * rate_hz * 1e-6
        on_grid = np.mean(np.abs(phase - np.round(phase)) < 0.1) >= 0.9
        median = float(np.median(np.diff(ts)))
        board_hz = 1e6 / median if median > 0 else float("inf")
        if not on_grid and abs(board_hz - rate_hz) > 0.1 * rate_hz:
            link = (f"at least {baud} baud" if baud else f"more than {STANDARD_BAUDS[-1]} baud")
            raise SensorError(
                f"{self.url}: the board's clock says it sends {board_hz:.0f} readings/s (median spacing of "
                f"its timestamps), not {rate_hz:g}: set --rate to the board's LP_SAMPLE_HZ, or, if the "
                f"board waits on a slow UART, raise the baud rate (the stream needs {need / 1000:.1f} kB/s, "
                f"{link}; this port is opened at {self.baudrate})")
        made = span_us * 1e-6 * rate_hz  # lines the board made in the window at its sample rate
        slow_readings = n < 0.9 * made
        # spike steps in the readings' span, on the board's clock (the lines interleave, so all are parsed)
        spike_lines = sum(1 for x in steps if ts[0] <= x.timestamp_us <= ts[-1])
        slow_spikes = self.encoding == "device" and spike_lines < 0.9 * span_us * 1e-3
        if slow_readings or slow_spikes:
            what = (f"{n / (span_us * 1e-6):.0f} readings/s" if slow_readings
                    else f"{spike_lines / (span_us * 1e-6):.0f} spike lines/s (of 1000)")
            kind = "readings and spikes" if self.encoding == "device" else "readings"
            advice = (f"at least {baud} baud" if baud else
                      f"more than {STANDARD_BAUDS[-1]} baud: fewer sensors or a lower rate")
            raise LinkTooSlow(
                f"{self.url}: lines arrive slower than the board makes them: {what} on the board's clock, "
                f"for a {rate_hz:g} Hz sample rate. At {lp_bytes:.0f} bytes a reading line"
                + (f" and {ls_bytes:.0f} a spike line" if self.encoding == "device" else "")
                + f" the {kind} need {need / 1000:.1f} kB/s, which needs {advice} (8N1; this port is "
                f"opened at {self.baudrate}); set LP_BAUD in firmware/esp32/lava_proprio_board/"
                f"lp_board_config.h and --baudrate to it (921600 carries every 4-sensor stream)")
        return out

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


#: A sample that arrived this much later (against its board time) than a newer one was
#: buffered (by the board, the port or the kernel) before the reader looked.
STALE_S = 0.1


def live_start(samples, start: int = 0, since: int | None = None) -> int:
    """Index of the first live sample: the ones before it were buffered, stale.

    A sample's lateness is its arrival on the host minus its board time. Lines
    buffered while nobody read arrive in a burst, each one period less late than
    the one before; live lines arrive equally late. So the live part starts at a
    sample once the current start is ``STALE_S`` later than it. ``start`` is the
    start found so far and ``since`` the first sample not yet looked at (default
    ``start + 1``), so a recorder can apply it sample by sample.
    """
    def late(x):
        return x.arrival - x.timestamp_us / 1e6

    ref = late(samples[start])
    for j in range(start + 1 if since is None else since, len(samples)):
        now = late(samples[j])
        if ref - now > STALE_S:
            start, ref = j, now
    return start
