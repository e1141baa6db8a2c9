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
