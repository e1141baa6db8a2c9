"""A sensor board that misbehaves on purpose, over a real TCP socket or pseudo-terminal.

The project's emulator (:mod:`lava_proprio.sensors.emulator`) injects the faults of
a noisy link (garbage, bad checksums, partial lines, stalls). The faults here are
those of a broken board or firmware: a clock that is stuck, counts milliseconds or
resets, a reading out of any sensible range, huge garbage lines, a burst of lines
buffered long before the reader looked, a link that only ever sends bad lines.

A board plays a *script*: ``line(k) -> bytes`` gives what the board sends as its
``k``-th line (written at ``k / rate_hz`` seconds after the reader connects);
:func:`sample_line` builds a correct line that a fault then bends.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
import tty

import numpy as np

from lava_proprio.sensors.protocol import format_line

RATE_HZ = 350.0
N_CHANNELS = 4


def reading(k: int, n_channels: int = N_CHANNELS) -> np.ndarray:
    """The board's ``k``-th reading: a slow wave per channel, in sensor units (10..30)."""
    t = k / RATE_HZ
    return 20.0 + 10.0 * np.sin(2 * np.pi * (0.5 * t + np.arange(n_channels) / n_channels))


def sample_line(k: int, timestamp_us=None, values=None, n_channels: int = N_CHANNELS) -> bytes:
    """A correct protocol line for sample ``k`` (its time and readings can be bent)."""
    ts = int(round(k * 1e6 / RATE_HZ)) if timestamp_us is None else int(timestamp_us)
    return format_line(ts, reading(k, n_channels) if values is None else values)


def bad_checksum(line: bytes) -> bytes:
    """The same line with its checksum corrupted."""
    good = int(line[-4:-2], 16)
    return line[:-4] + b"%02X\r\n" % (good ^ 0x5A)


class FaultyBoard:
    """Plays ``line(k)`` at ``rate_hz`` to one reader over TCP (``kind='tcp'``) or a pty.

    Parameters
    ----------
    line : callable(k) -> bytes or None
        What the board sends as line ``k``; ``None`` hangs up (a disconnect).
    kind : {'tcp', 'pty'}
        The link: ``socket://127.0.0.1:PORT`` or a pseudo-terminal's device path.
    rate_hz : float
        Lines per second.
    backlog : bytes
        Written into the pty before any reader opens it (lines the board had
        buffered long before a trial started); pty only.
    duration_s : float
        The board stops (and hangs up) after playing this long.
    connect_timeout_s : float
        How long a TCP board waits for its reader to connect. It is separate from
        ``duration_s`` because a reader may take long to get there (a CLI that loads
        Lava and calibrates before it opens the port, on a slow machine).
    """

    def __init__(self, line, kind: str = "tcp", rate_hz: float = RATE_HZ, backlog: bytes = b"",
                 duration_s: float = 30.0, connect_timeout_s: float = 600.0):
        self.line = line
        self.connect_timeout_s = float(connect_timeout_s)
        self.kind = kind
        self.rate_hz = float(rate_hz)
        self.duration_s = float(duration_s)
        self._stop = threading.Event()
        self._conn = None
        self.lines_sent = 0
        if kind == "tcp":
            self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._server.bind(("127.0.0.1", 0))
            self._server.listen(1)
            self.url = f"socket://127.0.0.1:{self._server.getsockname()[1]}"
        elif kind == "pty":
            self.master, self._slave = os.openpty()
            tty.setraw(self._slave)
            self.url = os.ttyname(self._slave)
        else:
            raise ValueError(f"kind must be 'tcp' or 'pty', got {kind!r}")
        self.backlog = backlog
        self._thread = threading.Thread(target=self._serve, name="FaultyBoard", daemon=True)
        self._thread.start()

    def _write(self, data: bytes):
        if self.kind == "tcp":
            self._conn.sendall(data)
        else:
            view = memoryview(data)
            while view:
                view = view[os.write(self.master, view):]

    def _serve(self):
        try:
            if self.kind == "tcp":
                self._server.settimeout(self.connect_timeout_s)
                self._conn, _ = self._server.accept()
                time.sleep(0.1)  # pyserial's socket:// drops what arrives while it opens
            if self.backlog:  # what the pty buffers fills it; the rest follows as the reader drains it
                self._write(self.backlog)
            t0 = time.monotonic()
            k = 0
            while not self._stop.is_set() and time.monotonic() - t0 < self.duration_s:
                due = int((time.monotonic() - t0) * self.rate_hz) + 1
                chunk = b""
                while k < due:
                    data = self.line(k)
                    if data is None:
                        if chunk:
                            self._write(chunk)
                        time.sleep(0.05)
                        return
                    chunk += data
                    k += 1
                if chunk:
                    self._write(chunk)
                    self.lines_sent = k
                time.sleep(0.001)
        except OSError:  # the reader went away
            pass
        finally:
            self._hang_up()

    def _hang_up(self):
        """Close the link: the reader sees the board unplugged (EOF on TCP, EIO on the pty)."""
        closers = ([s.close for s in (self._conn, self._server) if s is not None] if self.kind == "tcp"
                   else [lambda fd=fd: os.close(fd) for fd in (self.master, self._slave)])
        if self.kind == "tcp" and self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.shutdown(socket.SHUT_RDWR)
        for close in closers:
            with contextlib.suppress(OSError):
                close()

    def close(self):
        self._stop.set()
        if self.kind == "tcp" and self._conn is None:  # no reader came: unblock the pending accept
            with contextlib.suppress(OSError):
                self._server.shutdown(socket.SHUT_RDWR)
        self._thread.join(timeout=3.0)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
