"""The serial wire protocol of the proprioceptive sensor board (docs/serial-protocol.md).

One ASCII line per sample, NMEA style::

    $LP,<timestamp_us>,<v_0>,...,<v_{C-1}>*<XX>\\r\\n

``timestamp_us`` is the board's microsecond clock (unsigned 32 bit, wraps), the
values are decimal readings, and ``XX`` is the XOR of every byte between ``$``
and ``*`` as two upper-case hex digits. Example (4 channels)::

    $LP,1234567,12.503,13.250,11.875,14.001*0E

:class:`LineParser` turns a byte stream into samples, resynchronising on ``$``
and counting what it had to skip.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "TAG",
    "MAX_LINE",
    "MAX_READING",
    "ProtocolError",
    "checksum",
    "format_line",
    "parse_line",
    "LineParser",
    "ParserCounts",
]

TAG = b"LP"
#: Longest accepted line in bytes (a 16-channel line is about 150); longer is garbage.
MAX_LINE = 512
#: Largest accepted reading (absolute). No sensor of the board reads beyond it, and a
#: dataset stores float32: a larger value is a corrupt line, refused like a bad checksum.
MAX_READING = 1e9
_HEX = b"0123456789ABCDEFabcdef"


class ProtocolError(ValueError):
    """A line that is not a valid sample; ``kind`` is 'checksum', 'malformed' or 'channels'."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def checksum(payload: bytes) -> int:
    """XOR of all bytes of ``payload`` (the text between ``$`` and ``*``)."""
    c = 0
    for b in payload:
        c ^= b
    return c


def format_line(timestamp_us: int, values, decimals: int = 3) -> bytes:
    """One protocol line (with ``\\r\\n``) for a sample.

    Parameters
    ----------
    timestamp_us : int
        Board clock in microseconds; taken modulo 2**32.
    values : sequence of float
        One reading per channel.
    decimals : int
        Digits after the decimal point.
    """
    fields = [TAG, str(int(timestamp_us) & 0xFFFFFFFF).encode()]
    fields += [f"{float(v):.{decimals}f}".encode() for v in values]
    payload = b",".join(fields)
    return b"$" + payload + b"*%02X\r\n" % checksum(payload)


def parse_line(line: bytes, n_channels: int):
    """Parse one line (without its line end) into ``(timestamp_us, values)``.

    Raises
    ------
    ProtocolError
        ``kind='checksum'`` for a checksum mismatch, ``'channels'`` for a well
        formed line with the wrong number of values, ``'malformed'`` otherwise.
    """
    if not line.startswith(b"$"):
        raise ProtocolError("malformed", f"line does not start with '$': {line[:40]!r}")
    star = line.rfind(b"*")
    if star < 0 or len(line) - star != 3 or any(b not in _HEX for b in line[star + 1:]):
        raise ProtocolError("malformed", f"line has no '*XX' checksum at its end: {line[:60]!r}")
    payload = line[1:star]
    if checksum(payload) != int(line[star + 1:], 16):
        raise ProtocolError("checksum", f"checksum mismatch: {line[:60]!r}")
    fields = payload.split(b",")
    if fields[0] != TAG:
        raise ProtocolError("malformed", f"unknown sentence tag {fields[0][:10]!r} (expected {TAG!r})")
    if len(fields) - 2 != n_channels:
        raise ProtocolError("channels", f"line has {len(fields) - 2} values, expected {n_channels}")
    try:
        t = int(fields[1])
        values = np.array([float(x) for x in fields[2:]], dtype=np.float64)
    except ValueError as exc:
        raise ProtocolError("malformed", f"non-numeric field in {line[:60]!r}") from exc
    if not 0 <= t <= 0xFFFFFFFF:
        raise ProtocolError("malformed", f"timestamp {t} out of range (0..2**32-1) in {line[:60]!r}")
    bad = ~(np.abs(values) <= MAX_READING)  # NaN and inf included
    if bad.any():
        ch = int(np.flatnonzero(bad)[0])
        raise ProtocolError("malformed", f"reading {values[ch]:g} of channel {ch} out of range "
                                         f"(|value| <= {MAX_READING:g}) in {line[:60]!r}")
    return t, values


@dataclass
class ParserCounts:
    """What a :class:`LineParser` saw (cumulative)."""

    samples: int = 0           # valid lines
    bad_checksum: int = 0      # complete lines whose checksum failed
    malformed: int = 0         # '$'-started lines that do not parse (tag, fields, numbers, '*XX')
    wrong_channels: int = 0    # valid lines with another channel count
    partial: int = 0           # lines cut off by a new '$' or by the line-length limit
    garbage_bytes: int = 0     # bytes outside any '$'-started line

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class LineParser:
    """Incremental parser: feed bytes, get ``(timestamp_us, values)`` samples.

    A line is the bytes up to ``\\n`` (a ``\\r`` before it is dropped). Within a
    line only the text from the last ``$`` counts: anything before it is either
    garbage (no ``$``) or a partial line cut off by the next one.
    Timestamps are unwrapped across the 32-bit wrap-around, so the returned
    ``timestamp_us`` increases monotonically over a session.

    Parameters
    ----------
    n_channels : int
        Values per line.
    """

    n_channels: int
    counts: ParserCounts = field(default_factory=ParserCounts)
    last_error: str | None = None

    def __post_init__(self):
        if int(self.n_channels) < 1:
            raise ValueError(f"n_channels must be at least 1, got {self.n_channels}")
        self._buf = bytearray()
        self._last_raw_t = None
        self._wraps = 0

    def feed(self, data: bytes) -> list:
        """Consume bytes; return the complete valid samples they finish."""
        self._buf += data
        out = []
        pos = 0
        while True:
            nl = self._buf.find(b"\n", pos)
            if nl < 0:
                break
            sample = self._line(bytes(self._buf[pos:nl]))
            if sample is not None:
                out.append(sample)
            pos = nl + 1
        del self._buf[:pos]  # once per feed: a chunk of many lines costs linear time
        if len(self._buf) > MAX_LINE:  # a runaway line: drop it, resync on the next '$'
            self._discard(bytes(self._buf))
            self._buf.clear()
        return out

    def _discard(self, text: bytes):
        start = text.find(b"$")
        if start < 0:
            self.counts.garbage_bytes += len(text)
        else:
            self.counts.garbage_bytes += start
            self.counts.partial += text.count(b"$")

    def _line(self, line: bytes):
        start = line.rfind(b"$")
        if start < 0:
            self.counts.garbage_bytes += len(line) + 1  # with its line end
            return None
        if line.endswith(b"\r"):
            line = line[:-1]
        if start > 0:
            self._discard(line[:start])
            line = line[start:]
        if len(line) > MAX_LINE:
            self.counts.partial += 1
            return None
        try:
            t, values = parse_line(line, self.n_channels)
        except ProtocolError as exc:
            self.last_error = str(exc)
            if exc.kind == "checksum":
                self.counts.bad_checksum += 1
            elif exc.kind == "channels":
                self.counts.wrong_channels += 1
            else:
                self.counts.malformed += 1
            return None
        if self._last_raw_t is not None and t < self._last_raw_t and self._last_raw_t - t > 0x80000000:
            self._wraps += 1
        self._last_raw_t = t
        self.counts.samples += 1
        return t + (self._wraps << 32), values
