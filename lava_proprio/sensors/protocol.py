"""The serial wire protocol of the proprioceptive sensor board (docs/serial-protocol.md).

One ASCII line per sample, NMEA style::

    $LP,<timestamp_us>,<v_0>,...,<v_{C-1}>*<XX>\\r\\n

``timestamp_us`` is the board's microsecond clock (unsigned 32 bit, wraps), the
values are decimal readings, and ``XX`` is the XOR of every byte between ``$``
and ``*`` as two upper-case hex digits. Example (4 channels)::

    $LP,1234567,12.503,13.250,11.875,14.001*0E

A board that encodes spikes itself (firmware/, docs/hardware.md) also sends one
line per 1 ms encoder step, its spikes as a hex mask (bit ``2c``: Ia of sensor
``c``, bit ``2c + 1``: its II), ``ceil(2C / 4)`` digits::

    $LS,<timestamp_us>,<mask>*<XX>\\r\\n

:class:`LineParser` turns a byte stream into samples (and, if asked, spike
steps), resynchronising on ``$`` and counting what it had to skip.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "TAG",
    "SPIKE_TAG",
    "MAX_LINE",
    "MAX_READING",
    "ProtocolError",
    "checksum",
    "format_line",
    "format_spike_line",
    "mask_digits",
    "parse_line",
    "parse_spike_line",
    "LineParser",
    "ParserCounts",
]

TAG = b"LP"
#: Sentence tag of a device-encoded spike step.
SPIKE_TAG = b"LS"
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


def mask_digits(n_channels: int) -> int:
    """Hex digits of the spike mask of ``n_channels`` sensors (2 afferents each)."""
    return (2 * int(n_channels) + 3) // 4


def format_spike_line(timestamp_us: int, spikes) -> bytes:
    """One spike line (with ``\\r\\n``) for a step's (2C,) spikes (Ia_0, II_0, Ia_1, ...)."""
    bits = np.flatnonzero(np.asarray(spikes, dtype=bool).reshape(-1))
    n_ch = np.asarray(spikes).size // 2
    mask = sum(1 << int(j) for j in bits)
    payload = b"%s,%d,%0*X" % (SPIKE_TAG, int(timestamp_us) & 0xFFFFFFFF, mask_digits(n_ch), mask)
    return b"$" + payload + b"*%02X\r\n" % checksum(payload)


def _fields(line: bytes) -> list:
    """The comma-separated fields of a framed, checksummed line, or ProtocolError."""
    if not line.startswith(b"$"):
        raise ProtocolError("malformed", f"line does not start with '$': {line[:40]!r}")
    star = line.rfind(b"*")
    if star < 0 or len(line) - star != 3 or any(b not in _HEX for b in line[star + 1:]):
        raise ProtocolError("malformed", f"line has no '*XX' checksum at its end: {line[:60]!r}")
    payload = line[1:star]
    if checksum(payload) != int(line[star + 1:], 16):
        raise ProtocolError("checksum", f"checksum mismatch: {line[:60]!r}")
    return payload.split(b",")


def _timestamp(field: bytes, line: bytes) -> int:
    try:
        t = int(field)
    except ValueError as exc:
        raise ProtocolError("malformed", f"non-numeric timestamp in {line[:60]!r}") from exc
    if not 0 <= t <= 0xFFFFFFFF:
        raise ProtocolError("malformed", f"timestamp out of range in {line[:60]!r}")
    return t


def parse_line(line: bytes, n_channels: int):
    """Parse one readings line (without its line end) into ``(timestamp_us, values)``.

    Raises
    ------
    ProtocolError
        ``kind='checksum'`` for a checksum mismatch, ``'channels'`` for a well
        formed line with the wrong number of values, ``'malformed'`` otherwise.
    """
    fields = _fields(line)
    if fields[0] != TAG:
        raise ProtocolError("malformed", f"unknown sentence tag {fields[0][:10]!r} (expected {TAG!r})")
    return _readings(fields, line, n_channels)


def _readings(fields, line, n_channels):
    if len(fields) - 2 != n_channels:
        raise ProtocolError("channels", f"line has {len(fields) - 2} values, expected {n_channels}")
    t = _timestamp(fields[1], line)
    try:
        values = np.array([float(x) for x in fields[2:]], dtype=np.float64)
    except ValueError as exc:
        raise ProtocolError("malformed", f"non-numeric field in {line[:60]!r}") from exc
    bad = ~(np.abs(values) <= MAX_READING)  # NaN and inf included
    if bad.any():
        ch = int(np.flatnonzero(bad)[0])
        raise ProtocolError("malformed", f"reading {values[ch]:g} of channel {ch} out of range "
                                         f"(|value| <= {MAX_READING:g}) in {line[:60]!r}")
    return t, values


def parse_spike_line(line: bytes, n_channels: int):
    """Parse one spike line into ``(timestamp_us, spikes)``, spikes (2C,) bool.

    Raises ProtocolError like :func:`parse_line`; ``'channels'`` when the mask
    has another number of digits than ``n_channels`` sensors need.
    """
    fields = _fields(line)
    if fields[0] != SPIKE_TAG:
        raise ProtocolError("malformed", f"unknown sentence tag {fields[0][:10]!r} (expected {SPIKE_TAG!r})")
    return _spikes(fields, line, n_channels)


def _spikes(fields, line, n_channels):
    if len(fields) != 3 or not fields[2] or any(b not in _HEX for b in fields[2]):
        raise ProtocolError("malformed", f"spike line must be $LS,<timestamp>,<hex mask>: {line[:60]!r}")
    if len(fields[2]) != mask_digits(n_channels):
        raise ProtocolError("channels", f"spike mask has {len(fields[2])} hex digits, {n_channels} sensors "
                                        f"need {mask_digits(n_channels)}")
    t = _timestamp(fields[1], line)
    mask = int(fields[2], 16)
    if mask >> (2 * n_channels):
        raise ProtocolError("malformed", f"spike mask sets bits beyond {2 * n_channels} afferents: {line[:60]!r}")
    return t, ((mask >> np.arange(2 * n_channels)) & 1).astype(bool)


@dataclass
class ParserCounts:
    """What a :class:`LineParser` saw (cumulative)."""

    samples: int = 0           # valid lines
    bad_checksum: int = 0      # complete lines whose checksum failed
    malformed: int = 0         # '$'-started lines that do not parse (tag, fields, numbers, '*XX')
    wrong_channels: int = 0    # valid lines with another channel count
    partial: int = 0           # lines cut off by a new '$' or by the line-length limit
    garbage_bytes: int = 0     # bytes outside any '$'-started line
    spike_lines: int = 0       # valid device-encoded spike lines ($LS), kept or not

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

    Spike lines (``$LS``) are always parsed and counted (``spike_lines``); with
    ``spikes=True`` they are also kept, as ``(timestamp_us, spikes)``, until
    :meth:`pop_spikes` takes them. Both kinds share one unwrapped clock.

    Parameters
    ----------
    n_channels : int
        Values per line (sensors).
    spikes : bool
        Keep the spike steps of a device-encoding board.
    """

    n_channels: int
    counts: ParserCounts = field(default_factory=ParserCounts)
    last_error: str | None = None
    spikes: bool = False

    def __post_init__(self):
        if int(self.n_channels) < 1:
            raise ValueError(f"n_channels must be at least 1, got {self.n_channels}")
        self._buf = bytearray()
        self._last_raw_t = None
        self._wraps = 0
        self._spike_steps = []
        #: Bytes of the valid lines of each kind, line ends included (to size the link).
        self.line_bytes = {TAG: 0, SPIKE_TAG: 0}

    def pop_spikes(self) -> list:
        """The spike steps parsed since the last call, ``[(timestamp_us, (2C,) bool), ...]``."""
        out, self._spike_steps = self._spike_steps, []
        return out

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
            fields = _fields(line)
            if fields[0] == SPIKE_TAG:
                t, values = _spikes(fields, line, self.n_channels)
            elif fields[0] == TAG:
                t, values = _readings(fields, line, self.n_channels)
            else:
                raise ProtocolError("malformed", f"unknown sentence tag {fields[0][:10]!r} (expected {TAG!r})")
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
        self.line_bytes[fields[0]] += len(line) + 2
        if fields[0] == SPIKE_TAG:
            self.counts.spike_lines += 1
            if self.spikes:
                self._spike_steps.append((t + (self._wraps << 32), values))
            return None
        self.counts.samples += 1
        return t + (self._wraps << 32), values
