"""An emulator of the ESP32 sensor board: writes the wire protocol at 350 Hz.

For tests, for the recorder's tests and for a loop-back demo without hardware::

    python -m lava_proprio.sensors.emulator --pty          # prints a device path to record from
    python -m lava_proprio.sensors.emulator --tcp 5555     # serves socket://127.0.0.1:5555

It can inject the faults a real serial link shows: garbage bytes, lines cut off
by the next one, bad checksums, a stall and a disconnect, each on a fixed line
schedule so tests know exactly what to expect (``injected`` counts them).
"""

from __future__ import annotations

import argparse
import collections
import os
import socket
import sys
import threading
import time
import tty

import numpy as np

from lava_proprio.sensors.protocol import format_line

__all__ = ["SensorEmulator", "PtyEmulator", "TcpEmulator", "grasp_signal"]


def grasp_signal(n_channels: int = 4, period_s: float = 6.0, seed: int = 0):
    """A realistic stretch-sensor signal: a light grasp, release, strong grasp, lift and weigh.

    Returns a function ``t -> values (C,)`` in sensor units (about 10..40 for the
    Bend Labs stretch sensors' mm scale), periodic in ``period_s``, with a little
    sensor noise.
    """
    rng = np.random.default_rng(seed)
    base = 10.0 + 2.0 * rng.random(n_channels)
    gain = 15.0 + 10.0 * rng.random(n_channels)
    noise = np.random.default_rng(seed + 1)

    def smooth(x):
        x = np.clip(x, 0.0, 1.0)
        return x * x * (3 - 2 * x)

    def envelope(p):  # p in [0, 1): phase of the exploration
        light = 0.4 * (smooth((p - 0.05) / 0.08) - smooth((p - 0.22) / 0.08))
        strong = smooth((p - 0.33) / 0.1) - smooth((p - 0.9) / 0.08)
        weigh = 0.08 * np.sin(2 * np.pi * (p - 0.6) / 0.12) * ((p > 0.6) & (p < 0.84))
        return light + strong + weigh

    def signal(t):
        p = (t / period_s) % 1.0
        return base + gain * envelope(p) + 0.02 * noise.standard_normal(n_channels)

    return signal


class SensorEmulator:
    """Writes protocol lines to ``write`` at ``rate_hz`` like the ESP32 firmware.

    Parameters
    ----------
    write : callable(bytes)
        Sends bytes (a pty master, a socket, a pyserial port).
    n_channels : int
        Values per line.
    rate_hz : float
        Lines per second (the paper's board: 350).
    signal : callable(t_s) -> (C,) values, optional
        The readings; default :func:`grasp_signal`.
    garbage_every, partial_every, bad_checksum_every : int, optional
        Before every k-th line write garbage bytes; cut every k-th line off
        (no line end) so the next one starts in its middle; corrupt every k-th
        line's checksum.
    stall_after_s, stall_s : float, optional
        Stop writing for ``stall_s`` seconds once ``stall_after_s`` have passed.
    disconnect_after_s : float, optional
        Close the link after this long.
    duration_s : float, optional
        Stop (cleanly) after this long; default until :meth:`stop`.
    start_timestamp_us : int
        Board clock at the first line (to test the 32-bit wrap).
    close : callable(), optional
        Closes the link (for the disconnect and :meth:`stop`).
    seed : int
        For the garbage bytes.
    """

    def __init__(self, write, n_channels=4, rate_hz=350.0, signal=None, garbage_every=None,
                 partial_every=None, bad_checksum_every=None, stall_after_s=None, stall_s=0.0,
                 disconnect_after_s=None, duration_s=None, start_timestamp_us=0, close=None, seed=0):
        self._write = write
        self._close = close
        self.n_channels = int(n_channels)
        self.rate_hz = float(rate_hz)
        self.signal = signal or grasp_signal(self.n_channels, seed=seed)
        self.garbage_every = garbage_every
        self.partial_every = partial_every
        self.bad_checksum_every = bad_checksum_every
        self.stall_after_s = stall_after_s
        self.stall_s = float(stall_s)
        self.disconnect_after_s = disconnect_after_s
        self.duration_s = duration_s
        self.start_timestamp_us = int(start_timestamp_us)
        self._rng = np.random.default_rng(seed)
        self._stop = threading.Event()
        self._thread = None
        self.injected = collections.Counter()
        self.lines_written = 0
        self.values_written = []   # (timestamp_us, values) of every intact line, for tests
        self.error = None
        self.disconnected = threading.Event()
        self._held = threading.Event()

    def hold(self, on: bool = True):
        """Stall now (stop writing) until ``hold(False)``; the board clock runs on."""
        if on and not self._held.is_set():
            self.injected["stall"] += 1
        (self._held.set if on else self._held.clear)()

    def _garbage(self) -> bytes:
        n = int(self._rng.integers(3, 20))
        b = self._rng.integers(0, 256, size=n).astype(np.uint8).tobytes()
        return b.replace(b"$", b"#").replace(b"\n", b" ") + b"\r\n"

    def _line(self, k: int, t_s: float) -> bytes:
        values = np.asarray(self.signal(t_s), dtype=np.float64)
        ts = self.start_timestamp_us + int(round(t_s * 1e6))
        line = format_line(ts, values)
        out = b""
        if self.garbage_every and k % self.garbage_every == self.garbage_every - 1:
            g = self._garbage()
            self.injected["garbage_bytes"] += len(g)
            out += g
        if self.bad_checksum_every and k % self.bad_checksum_every == self.bad_checksum_every - 1:
            good = int(line[-4:-2], 16)
            line = line[:-4] + b"%02X\r\n" % (good ^ 0x5A)
            self.injected["bad_checksum"] += 1
        elif self.partial_every and k % self.partial_every == self.partial_every - 1:
            line = line[: len(line) // 2]
            self.injected["partial"] += 1
        else:
            self.values_written.append((ts & 0xFFFFFFFF, np.round(values, 3)))
        return out + line

    def run(self):
        """Write lines until stopped, ``duration_s`` is over, or the disconnect (blocking)."""
        t0 = time.monotonic()
        k = 0
        stalled = False
        try:
            while not self._stop.is_set():
                elapsed = time.monotonic() - t0
                if self.duration_s is not None and elapsed >= self.duration_s:
                    break
                if self.disconnect_after_s is not None and elapsed >= self.disconnect_after_s:
                    self.injected["disconnect"] += 1
                    time.sleep(0.05)  # let the last lines reach the reader (a pty hang-up drops them)
                    if self._close:
                        self._close()
                    self.disconnected.set()
                    return
                if self._held.is_set() or (self.stall_after_s is not None and
                                           self.stall_after_s <= elapsed < self.stall_after_s + self.stall_s):
                    if not stalled:
                        if not self._held.is_set():
                            self.injected["stall"] += 1
                        stalled = True
                    time.sleep(0.002)
                    continue
                due = int(elapsed * self.rate_hz) + 1
                if stalled:  # the board's clock ran on: lines resume at the current time
                    k = max(k, due - 1)
                    stalled = False
                chunk = b""
                while k < due:
                    chunk += self._line(k, k / self.rate_hz)
                    k += 1
                if chunk:
                    self._write(chunk)
                    self.lines_written = k
                time.sleep(0.001)
        except OSError as exc:  # the reader went away
            self.error = exc

    def start(self) -> "SensorEmulator":
        """Run in a daemon thread."""
        self._thread = threading.Thread(target=self.run, name="SensorEmulator", daemon=True)
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)


# Pty fds of live emulators. A forked child (a Lava ProcessModel, a DataLoader worker)
# must not keep a copy of the master: the device would never hang up when the emulator
# closes it, and a disconnect could not be seen.
_PTY_FDS: set = set()


def _close_pty_fds_in_child():
    for fd in list(_PTY_FDS):
        try:
            os.close(fd)
        except OSError:
            pass
    _PTY_FDS.clear()


os.register_at_fork(after_in_child=_close_pty_fds_in_child)


class PtyEmulator:
    """A pseudo-terminal with a :class:`SensorEmulator` on its master side.

    ``url`` is the slave device path, to be opened by pyserial like a USB serial
    port. Use as a context manager; :meth:`start` begins writing; :meth:`close`
    hangs the device up (readers get EIO, as when a USB board is unplugged).
    Processes forked while it is open do not inherit its descriptors.
    """

    def __init__(self, **emulator_kwargs):
        self.master, self._slave = os.openpty()
        _PTY_FDS.update((self.master, self._slave))
        tty.setraw(self._slave)  # no echo, no line-end translation before pyserial opens it
        self.url = os.ttyname(self._slave)
        self._closed = False
        self.emulator = SensorEmulator(self._write_all, close=self.close, **emulator_kwargs)

    def _write_all(self, data: bytes):
        view = memoryview(data)
        while view:
            n = os.write(self.master, view)
            view = view[n:]

    def start(self) -> "PtyEmulator":
        self.emulator.start()
        return self

    def wait(self, timeout=None):
        """Block until the emulator stops writing (its ``duration_s``, or a disconnect)."""
        if self.emulator._thread is not None:
            self.emulator._thread.join(timeout)

    def close(self):
        """Close both ends: readers see the device disappear (EIO)."""
        if not self._closed:
            self._closed = True
            for fd in (self.master, self._slave):
                _PTY_FDS.discard(fd)
                try:
                    os.close(fd)
                except OSError:
                    pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.emulator.stop()
        self.close()


class TcpEmulator:
    """A TCP server on 127.0.0.1 that streams a :class:`SensorEmulator` to one client.

    ``url`` is ``socket://127.0.0.1:<port>`` for pyserial. Writing starts
    ``connect_delay_s`` after a client connects (after :meth:`start`): pyserial's
    ``socket://`` discards whatever arrived while it was still opening.
    """

    def __init__(self, port: int = 0, connect_delay_s: float = 0.1, **emulator_kwargs):
        self.connect_delay_s = float(connect_delay_s)
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._server.bind(("127.0.0.1", port))
        self._server.listen(1)
        self.port = self._server.getsockname()[1]
        self.url = f"socket://127.0.0.1:{self.port}"
        self._conn = None
        self._thread = None
        self.emulator = SensorEmulator(self._send, close=self.close, **emulator_kwargs)
        self.connected = threading.Event()

    def _send(self, data: bytes):
        self._conn.sendall(data)

    def _serve(self):
        try:
            self._conn, _ = self._server.accept()
        except OSError:
            return
        self._conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.connected.set()
        time.sleep(self.connect_delay_s)
        self.emulator.run()

    def start(self) -> "TcpEmulator":
        self._thread = threading.Thread(target=self._serve, name="TcpEmulator", daemon=True)
        self._thread.start()
        return self

    def wait(self, timeout=None):
        """Block until a client has been served for ``duration_s`` (or disconnected)."""
        if self._thread is not None:
            self._thread.join(timeout)

    def close(self):
        for s in (self._conn, self._server):
            if s is not None:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.emulator.stop()
        self.close()
        if self._thread is not None:
            self._thread.join(timeout=2.0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m lava_proprio.sensors.emulator",
                                description="Emulate the ESP32 sensor board (lava-proprio wire protocol).")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--pty", action="store_true", help="create a pseudo-terminal and print its path")
    where.add_argument("--tcp", type=int, metavar="PORT",
                       help="serve socket://127.0.0.1:PORT (one client after another until Ctrl-C; "
                            "with --duration, one client)")
    p.add_argument("--channels", type=int, default=4)
    p.add_argument("--rate", type=float, default=350.0, help="lines per second (default 350)")
    p.add_argument("--bad-checksum-every", type=int, default=None, metavar="K")
    p.add_argument("--garbage-every", type=int, default=None, metavar="K")
    p.add_argument("--duration", type=float, default=None, help="seconds, default until Ctrl-C")
    a = p.parse_args(argv)
    kw = dict(n_channels=a.channels, rate_hz=a.rate, bad_checksum_every=a.bad_checksum_every,
              garbage_every=a.garbage_every, duration_s=a.duration)
    link = PtyEmulator(**kw) if a.pty else TcpEmulator(port=a.tcp, **kw)
    print(f"emulating {a.channels} channels at {a.rate:g} Hz on {link.url}", flush=True)
    try:
        while True:
            with link:
                link.start()
                while _running(link) or (a.pty and a.duration is None):  # until Ctrl-C or --duration
                    link.wait(0.2)
            if a.pty or a.duration is not None:
                break
            # A TCP client hung up: serve the next one on the same port, so `record` and
            # then `run` can use one emulator, like one board that stays plugged in.
            link = TcpEmulator(port=link.port, **kw)
    except KeyboardInterrupt:
        pass
    return 0


def _running(link) -> bool:
    thread = link._thread if isinstance(link, TcpEmulator) else link.emulator._thread
    return thread is not None and thread.is_alive()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
