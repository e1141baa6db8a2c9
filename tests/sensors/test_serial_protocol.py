"""The wire protocol: checksum rule, the documented example line, framing and resync."""

import numpy as np
import pytest

from lava_proprio.sensors.protocol import (
    MAX_LINE,
    LineParser,
    ProtocolError,
    checksum,
    format_line,
    parse_line,
)

DOC_EXAMPLE = b"$LP,1234567,12.503,13.250,11.875,14.001*0E"


def test_documented_example_line_and_checksum_rule():
    payload = DOC_EXAMPLE[1:DOC_EXAMPLE.index(b"*")]
    x = 0
    for b in payload:
        x ^= b
    assert x == 0x0E == checksum(payload)
    assert format_line(1234567, [12.503, 13.25, 11.875, 14.001]) == DOC_EXAMPLE + b"\r\n"
    t, v = parse_line(DOC_EXAMPLE, 4)
    assert t == 1234567
    np.testing.assert_array_equal(v, [12.503, 13.25, 11.875, 14.001])
    assert parse_line(DOC_EXAMPLE[:-2] + b"0e", 4)[0] == 1234567  # hex digits in either case


@pytest.mark.parametrize("line, kind", [
    (DOC_EXAMPLE[:-2] + b"0F", "checksum"),
    (DOC_EXAMPLE.replace(b"12.503", b"12.504"), "checksum"),
    (b"LP,1,2,3,4,5*00", "malformed"),                 # no '$'
    (b"$LP,1,2,3,4,5", "malformed"),                   # no checksum
    (b"$XX,1,2,3,4,5*" + b"%02X" % checksum(b"XX,1,2,3,4,5"), "malformed"),
    (b"$LP,1,a,3,4,5*" + b"%02X" % checksum(b"LP,1,a,3,4,5"), "malformed"),
    (b"$LP,1,2,3*" + b"%02X" % checksum(b"LP,1,2,3"), "channels"),
    (b"$LP,1,nan,3,4,5*" + b"%02X" % checksum(b"LP,1,nan,3,4,5"), "malformed"),
])
def test_bad_lines_are_classified(line, kind):
    with pytest.raises(ProtocolError) as err:
        parse_line(line, 4)
    assert err.value.kind == kind


def test_parser_resyncs_and_counts_everything_skipped():
    good = [format_line(1000 * k, [k, k + 0.5]) for k in range(6)]
    stream = (b"\x00\xffnoise\r\n"                    # garbage: 9 bytes with its line end
              + good[0]
              + good[1][:9]                           # cut off by the next line
              + good[2]
              + good[3][:-4] + b"00\r\n"              # bad checksum
              + format_line(5, [1, 2, 3])             # another board (3 channels)
              + good[4])
    p = LineParser(2)
    # Fed in awkward pieces: framing must not depend on read boundaries.
    out = []
    for i in range(0, len(stream), 7):
        out += p.feed(stream[i:i + 7])
    assert [t for t, _ in out] == [0, 2000, 4000]
    np.testing.assert_array_equal(out[2][1], [4, 4.5])
    c = p.counts
    assert (c.samples, c.partial, c.bad_checksum, c.wrong_channels, c.garbage_bytes) == (3, 1, 1, 1, 9)
    assert p.feed(good[5][:10]) == []                 # incomplete line waits for the rest
    assert p.feed(good[5][10:])[0][0] == 5000


def test_runaway_line_is_dropped_and_stream_recovers():
    p = LineParser(1)
    assert p.feed(b"$LP," + b"1" * (MAX_LINE + 10)) == []
    out = p.feed(b"\r\n" + format_line(7, [1.0]))
    assert [t for t, _ in out] == [7]
    assert p.counts.partial == 1


def test_timestamps_unwrap_across_32_bit_wrap():
    p = LineParser(1)
    ts = [2**32 - 2000, 2**32 - 1, 5, 3000]
    out = p.feed(b"".join(format_line(t, [0.0]) for t in ts))
    assert [t for t, _ in out] == [2**32 - 2000, 2**32 - 1, 2**32 + 5, 2**32 + 3000]


SPIKE_DOC_EXAMPLE = b"$LS,2917000,21*21"  # docs/serial-protocol.md: Ia of sensor 0 and II of sensor 2


def test_documented_spike_line():
    from lava_proprio.sensors.protocol import format_spike_line, parse_spike_line

    spikes = np.zeros(8, dtype=bool)
    spikes[[0, 5]] = True
    assert format_spike_line(2917000, spikes) == SPIKE_DOC_EXAMPLE + b"\r\n"
    t, got = parse_spike_line(SPIKE_DOC_EXAMPLE, 4)
    assert t == 2917000
    np.testing.assert_array_equal(got, spikes)
    # 16 sensors: 8 hex digits, bit 31 = II of sensor 15
    wide = np.zeros(32, dtype=bool)
    wide[31] = True
    line = format_spike_line(5, wide)
    assert line.startswith(b"$LS,5,80000000*")
    np.testing.assert_array_equal(parse_spike_line(line.rstrip(), 16)[1], wide)


@pytest.mark.parametrize("payload, kind", [
    (b"LS,5,2", "channels"),      # 1 digit for 4 sensors (2 needed)
    (b"LS,5,1FF", "channels"),
    (b"LS,5,G1", "malformed"),
    (b"LS,5", "malformed"),
    (b"LS,x,21", "malformed"),
])
def test_bad_spike_lines_are_classified(payload, kind):
    from lava_proprio.sensors.protocol import parse_spike_line

    with pytest.raises(ProtocolError) as err:
        parse_spike_line(b"$" + payload + b"*%02X" % checksum(payload), 4)
    assert err.value.kind == kind


def test_parser_keeps_spike_steps_only_when_asked():
    from lava_proprio.sensors.protocol import format_spike_line

    spikes = np.eye(4, dtype=bool)[[1, 3]].reshape(-1)   # (8,) bits 1 and 7
    stream = (format_line(1000, [1, 2]) + format_spike_line(1000, spikes[:4])
              + format_spike_line(2000, spikes[4:]) + format_line(3857, [3, 4]))
    for keep in (False, True):
        p = LineParser(2, spikes=keep)
        samples = p.feed(stream)
        assert [t for t, _ in samples] == [1000, 3857]
        assert p.counts.spike_lines == 2 and p.counts.malformed == 0
        steps = p.pop_spikes()
        if keep:
            assert [t for t, _ in steps] == [1000, 2000]
            np.testing.assert_array_equal(steps[0][1], spikes[:4])
        else:
            assert steps == []
    assert p.pop_spikes() == []
