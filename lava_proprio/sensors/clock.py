"""Checking the board's clock while a trial is recorded.

A trial lasts its duration on the board's clock (docs/serial-protocol.md), so a
clock that does not advance would make the recorder wait forever, and one that
counts milliseconds instead of microseconds a thousand times too long. A clock
that goes back (the board reset) would join two pieces of recording into one
trial. :class:`BoardClock` watches the timestamps against the host's clock and
raises :class:`BoardClockError`, naming the fault, as soon as one shows.
"""

from __future__ import annotations

from lava_proprio.sensors.stream import SensorError

__all__ = ["BoardClock", "BoardClockError", "MIN_CLOCK_RATIO", "MAX_ARRIVAL_GAP_S"]

#: Slowest accepted board clock, as board seconds per host second over ``window_s``.
MIN_CLOCK_RATIO = 0.5
#: Host seconds between two samples' arrivals after which the pace is judged afresh: a board
#: streaming at hundreds of Hz never leaves such a gap, so the host stopped reading (its process
#: stalled, the lines waited in the buffer) or the board paused, and the arrival times since the
#: first sample no longer measure the board's clock.
MAX_ARRIVAL_GAP_S = 0.2


class BoardClockError(SensorError):
    """The board's timestamps cannot time a trial: stuck, too slow, or going back."""


class BoardClock:
    """Checks each sample's board timestamp against the host clock.

    Parameters
    ----------
    url : str
        The stream, for the messages.
    window_s : float
        Host seconds after the first sample at which the clock's pace is judged
        (a clock must then have advanced at least ``MIN_CLOCK_RATIO`` times as far).
        A gap of more than ``MAX_ARRIVAL_GAP_S`` between two arrivals starts the
        window again at the later sample.
    """

    def __init__(self, url: str, window_s: float = 0.5):
        self.url = url
        self.window_s = float(window_s)
        self._first = None
        self._last = None

    def check(self, sample) -> None:
        """Raise :class:`BoardClockError` if ``sample`` shows a clock fault."""
        if self._first is None:
            self._first = self._last = sample
            return
        last, self._last = self._last, sample
        if sample.timestamp_us < last.timestamp_us:
            raise BoardClockError(
                f"board clock went back from {last.timestamp_us} us to {sample.timestamp_us} us at sample "
                f"{sample.index} of {self.url} (did the board reset?)")
        if sample.arrival - last.arrival > MAX_ARRIVAL_GAP_S:
            self._first = sample  # a stalled host or a paused board: start the window again here
            return
        host = sample.arrival - self._first.arrival
        if host < self.window_s:
            return
        board = (sample.timestamp_us - self._first.timestamp_us) / 1e6
        if board == 0:
            raise BoardClockError(f"board clock of {self.url} is stuck at {sample.timestamp_us} us: it did not "
                                  f"advance in {host:.2f} s of samples")
        ratio = board / host
        if ratio < MIN_CLOCK_RATIO:
            unit = " (does it count milliseconds instead of microseconds?)" if ratio < 0.01 else ""
            raise BoardClockError(
                f"board clock of {self.url} is too slow: it advanced {board * 1e3:.3f} ms in {host:.2f} s of "
                f"samples, {ratio:.4f} of real time{unit}; timestamps must count microseconds")
