"""``lava-proprio record``: record trials from the sensor board into a dataset file.

Each trial is appended to the file as soon as it is complete (the file is
rebuilt in a temporary file and renamed, see
:func:`lava_proprio.data.append_trial`), so Ctrl-C, an unplugged board or a
crash loses at most the trial in progress. Running it again appends; a new
``--label`` extends the file's class list.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import signal
import sys
import threading
import time
from pathlib import Path

from lava_proprio.data.format import SENSOR_CHANNELS
from lava_proprio.sensors.stream import DEFAULT_BAUD, ENCODINGS
from lava_proprio.timebase import duration_ms


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "record", help="record trials from the sensor board into a dataset file",
        description="Record trials from the sensor stream (docs/serial-protocol.md) and append each one, "
                    "labelled, to a dataset file as soon as it is complete.")
    p.add_argument("--port", required=True,
                   help="pyserial URL of the board: /dev/ttyUSB0, COM3, socket://host:port, a pty path")
    p.add_argument("--label", required=True, help="class name of the trials (new names extend the class list)")
    p.add_argument("--trials", type=int, default=1, help="number of trials to record (default 1)")
    p.add_argument("--duration", type=float, default=6.0, help="seconds per trial (default 6.0, the paper's)")
    p.add_argument("--out", required=True, help="dataset file to create or append to")
    p.add_argument("--channels", type=int, default=None,
                   help="values per line (default: the file's, else 4)")
    p.add_argument("--channel-names", default=None,
                   help="comma-separated channel names for a new file (default thumb,index,middle,ring for 4)")
    p.add_argument("--rate", type=float, default=None,
                   help="the board's sample rate in Hz (default: the file's, else 350)")
    p.add_argument("--baudrate", type=int, default=DEFAULT_BAUD,
                   help=f"UART baud rate (default {DEFAULT_BAUD}; 4 sensors need at least 230400, "
                        f"460800 with device spikes: docs/hardware.md)")
    p.add_argument("--encoding", choices=ENCODINGS, default="pc",
                   help="pc: the board sends readings, spikes are made later by `lava-proprio encode` "
                        "(default); device: the board also sends its own spikes ($LS lines), which are "
                        "stored with the readings, tagged device-encoded")
    p.add_argument("--check-seconds", type=float, default=0.5,
                   help="seconds of stream checked before recording: the kind of stream and whether its "
                        "lines keep up with the rate (default 0.5; 0: no check)")
    p.add_argument("--auto", action="store_true", help="start trials automatically instead of on Enter")
    p.add_argument("--pause", type=float, default=2.0, help="seconds between trials with --auto (default 2)")
    p.add_argument("--stall-timeout", type=float, default=1.0,
                   help="seconds without a valid sample that abort the trial (default 1)")
    p.add_argument("--max-fill", type=float, default=MAX_FILL,
                   help="largest fraction of a trial's samples that may be missing (bad lines, filled with "
                        f"the previous reading); a trial with more is refused (default {MAX_FILL:g})")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


_DEFAULT_NAMES = {len(SENSOR_CHANNELS): list(SENSOR_CHANNELS)}
#: Default --max-fill: a link that loses more than 1 line in 10 is broken, not noisy.
MAX_FILL = 0.1


@contextlib.contextmanager
def _sigint_deferred():
    """Hold Ctrl-C while a trial is being saved, then deliver it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda *a: caught.append(a))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught:
            raise KeyboardInterrupt


def _existing(path):
    from lava_proprio.data import DatasetFile

    if not os.path.exists(path):
        return None
    with DatasetFile(path) as f:
        settings = dict(f.attrs.get("settings") or {})
        device = any(s.get("encoding") == "device" for s in settings.get("sessions", []))
        return {"n_trials": f.n_trials, "n_channels": f.n_channels, "rate": f.sample_rate_hz,
                "channel_names": list(f.channel_names), "settings": settings,
                "encoding": "device" if device else "pc"}


def _on_board_grid(samples, rate, n_samples):
    """Readings (C, n_samples) at the nominal rate, placed by their board timestamps.

    Slot ``j`` (at ``t0 + j / rate``) takes the latest sample taken by then (half a
    period of jitter allowed), so a line lost to a bad checksum or noise leaves
    the previous reading held in its slot instead of shifting the rest of the
    trial earlier. Returns (readings, number of filled slots, measured rate).
    """
    import numpy as np

    ts = np.array([s.timestamp_us for s in samples], dtype=np.float64)
    values = np.stack([s.values for s in samples], axis=1)
    period_us = 1e6 / rate
    slots = ts[0] + np.arange(n_samples) * period_us
    idx = np.clip(np.searchsorted(ts, slots + period_us / 2, side="right") - 1, 0, len(ts) - 1)
    filled = int(np.sum(idx[1:] == idx[:-1]))
    dt = np.diff(ts)
    measured = 1e6 / float(np.median(dt)) if dt.size and np.median(dt) > 0 else float("nan")
    return values[:, idx], filled, measured


class TrialRefused(Exception):
    """A complete trial too damaged to keep."""


def _spikes_on_grid(steps, t_first_us, n_steps):
    """Device spikes (2C, n_steps) of the trial starting at ``t_first_us``, placed by board timestamps.

    Slot ``j`` is the step at ``t0 + j`` ms, ``t0`` the first step at or after the
    trial's first sample; a step lost on the wire leaves its slot without spikes.
    Returns (spikes, number of empty slots).
    """
    import numpy as np

    steps = [s for s in steps if s.timestamp_us >= t_first_us]
    n_aff = steps[0].spikes.shape[0] if steps else 0
    out = np.zeros((n_aff, n_steps), dtype=bool)
    if not steps:
        return out, n_steps
    t0 = steps[0].timestamp_us
    filled = np.zeros(n_steps, dtype=bool)
    for s in steps:
        j = int(round((s.timestamp_us - t0) / 1000.0))
        if 0 <= j < n_steps and not filled[j]:
            out[:, j] = s.spikes
            filled[j] = True
    return out, int(n_steps - filled.sum())


def _device_spikes(spikes, args) -> dict:
    """append_trial's keywords for a trial's device-encoded spikes (none in PC encoding)."""
    if spikes is None:
        return {}
    return {"spikes": spikes, "spike_source": {"port": args.port,
                                               "firmware": "firmware/esp32/lava_proprio_board"}}


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _kept(out, saved: int) -> str:
    """What a stopped recording leaves: the trials the file keeps, or that none was written."""
    return f"{out} keeps {saved} trials" if Path(out).exists() else f"nothing was written to {out}"


def run(args) -> int:
    import numpy as np
    from tqdm import tqdm

    from lava_proprio import __version__
    from lava_proprio.atomic import check_output
    from lava_proprio.data import append_trial
    from lava_proprio.data.format import MAX_TRIAL_S, check_sample_rate
    from lava_proprio.sensors import SensorError, SerialStream
    from lava_proprio.sensors.clock import BoardClock
    from lava_proprio.sensors.stream import live_start

    if args.trials < 1:
        raise ValueError(f"--trials must be at least 1, got {args.trials}")
    if not 0 < args.duration <= MAX_TRIAL_S:
        raise ValueError(f"--duration must be in (0, {MAX_TRIAL_S:g}] s, got {args.duration}")
    if not 0 <= args.max_fill < 1:
        raise ValueError(f"--max-fill must be a fraction in [0, 1), got {args.max_fill}")
    out = args.out
    check_output(out, "--out")  # before the board is touched: a recorded trial must have somewhere to go
    have = _existing(out)
    if have is not None:
        if args.channels is not None and args.channels != have["n_channels"]:
            raise ValueError(f"{out}: has {have['n_channels']} channels, --channels is {args.channels}")
        if args.rate is not None and abs(args.rate - have["rate"]) > 1e-9:
            raise ValueError(f"{out}: is at {have['rate']:g} Hz, --rate is {args.rate:g}")
        n_channels, rate, names = have["n_channels"], have["rate"], have["channel_names"]
        if args.channel_names and args.channel_names.split(",") != names:
            raise ValueError(f"{out}: channels are {names}, --channel-names is {args.channel_names}")
        settings = have["settings"]
        saved = have["n_trials"]
    else:
        n_channels = args.channels if args.channels is not None else 4
        rate = args.rate if args.rate is not None else 350.0
        if args.channel_names:
            names = [s.strip() for s in args.channel_names.split(",")]
            if len(names) != n_channels:
                raise ValueError(f"--channel-names has {len(names)} names for {n_channels} channels")
        else:
            names = _DEFAULT_NAMES.get(n_channels, [f"ch{i}" for i in range(n_channels)])
        settings = {"recorder": "lava-proprio record"}
        saved = 0
    try:
        rate = check_sample_rate(rate)
    except ValueError as exc:
        raise ValueError(f"--rate: {exc.reason}") from None
    n_samples = int(round(args.duration * rate))
    if have is not None:
        stored = have["encoding"]
        if stored != args.encoding and (have["n_trials"] > 0):
            raise ValueError(f"{out}: holds {stored}-encoded trials, --encoding is {args.encoding} "
                             f"(record into another file)")
    session = {"started": _now(), "port": args.port, "label": args.label, "duration_s": args.duration,
               "rate_hz": rate, "baudrate": args.baudrate, "encoding": args.encoding,
               "lava_proprio_version": __version__, "trials": []}
    settings.setdefault("sessions", []).append(session)

    def say(msg):
        print(msg, file=sys.stderr, flush=True)

    stream = None
    k = 0
    in_progress = False  # a trial is being recorded and not yet saved
    try:
        stream = SerialStream(args.port, n_channels, baudrate=args.baudrate, encoding=args.encoding)
        first = stream.wait_first(max(args.stall_timeout, 2.0))
        if args.check_seconds > 0:
            link = stream.check_link(rate, window_s=args.check_seconds)
            session["link"] = {k: (round(v, 1) if isinstance(v, float) else v) for k, v in link.items()}
        say(f"recording from {args.port}: {n_channels} channels at {rate:g} Hz"
            + (" with device-encoded spikes" if args.encoding == "device" else "")
            + f", first reading {np.array2string(first.values, precision=3)}")
        for k in range(args.trials):
            title = f"trial {k + 1}/{args.trials} '{args.label}'"
            if args.auto:
                if k > 0 and args.pause > 0:
                    say(f"next trial in {args.pause:g} s")
                    time.sleep(args.pause)
            else:
                try:
                    input(f"{title}: press Enter to record {args.duration:g} s (Ctrl-C to stop) ")
                except EOFError:
                    raise ValueError("standard input closed before the trial started; use --auto to record "
                                     "without a keyboard") from None
            in_progress = True
            stream.start_capture()
            clock = BoardClock(args.port)
            samples = [stream.next_sample(args.stall_timeout)]
            clock.check(samples[0])
            start = 0
            period_us = 1e6 / rate
            last_slot_us = (n_samples - 1) * period_us
            with tqdm(total=n_samples, desc=title, unit="sample", disable=args.quiet, leave=False,
                      file=sys.stderr) as bar:
                bar.update(1)
                # The trial lasts `duration` on the board's clock (not the host's).
                while samples[-1].timestamp_us - samples[start].timestamp_us < last_slot_us - period_us / 2:
                    samples.append(stream.next_sample(args.stall_timeout))
                    clock.check(samples[-1])
                    start = live_start(samples, start, since=len(samples) - 1)  # buffered lines: stale
                    done = min(n_samples, int((samples[-1].timestamp_us - samples[start].timestamp_us)
                                              / period_us + 0.5) + 1)
                    bar.update(done - bar.n)
            spikes = missing_steps = None
            t_first = samples[start].timestamp_us
            if args.encoding == "device":
                n_steps = duration_ms(n_samples, rate)
                # the trial's last steps come just after its last sample
                stream.wait_spikes_until(t_first + (n_steps - 1) * 1000, args.stall_timeout)
            steps = stream.stop_capture()
            raw, filled, measured = _on_board_grid(samples[start:], rate, n_samples)
            if filled > args.max_fill * n_samples:
                raise TrialRefused(
                    f"{title} refused: {filled} of {n_samples} samples ({100 * filled / n_samples:.0f} %) were "
                    f"missing (bad lines) and would be filled with the previous reading, more than --max-fill "
                    f"{args.max_fill:g}")
            entry = {"index": saved, "measured_rate_hz": round(float(measured), 3),
                     "filled_samples": filled, "counts": stream.counts}
            if args.encoding == "device":
                spikes, missing_steps = _spikes_on_grid(steps, t_first, n_steps)
                entry["missing_spike_steps"] = missing_steps
            session["trials"].append(entry)
            with _sigint_deferred():  # a Ctrl-C now is delivered once the trial is saved
                index = append_trial(out, raw, args.label, sample_rate_hz=rate, channel_names=names,
                                     attrs={"settings": settings}, **_device_spikes(spikes, args))
                saved = index + 1
                in_progress = False
            note = ""
            if filled:
                note += f", {filled} missing samples filled with the previous reading"
            if missing_steps:
                note += f", {missing_steps} spike steps lost on the wire (left without spikes)"
            if np.isfinite(measured) and abs(measured - rate) > 0.05 * rate:
                note += f", board clock says {measured:.1f} Hz (expected {rate:g})"
            say(f"saved {title} as trial {index} of {out} ({n_samples} samples{note}); file has {saved} trials")
    except KeyboardInterrupt:
        what = f"trial {k + 1} discarded" if in_progress else "stopped"
        say(f"interrupted: {what}; {_kept(out, saved)}")
        return 130
    except (SensorError, TrialRefused) as exc:
        what = "the trial in progress was discarded, " if in_progress else ""
        say(f"lava-proprio record: error: {exc}; {what}{_kept(out, saved)}")
        return 1
    finally:
        if stream is not None:
            c = stream.counts
            skipped = c["bad_checksum"] + c["malformed"] + c["wrong_channels"] + c["partial"]
            if skipped or c["garbage_bytes"]:
                say(f"stream: {c['samples']} samples, skipped {c['bad_checksum']} bad-checksum, "
                    f"{c['malformed']} malformed, {c['wrong_channels']} wrong-channel-count and "
                    f"{c['partial']} partial lines, {c['garbage_bytes']} garbage bytes"
                    + (f"; last bad line: {stream.parser.last_error}" if stream.parser.last_error else ""))
            stream.close()
    return 0
