"""Every fault case of docs/reliability.md: a hostile input, the command it is given to, and
what surviving it means.

Each case builds its input in a fresh folder (a misbehaving board, a corrupt file),
runs one ``lava-proprio`` command in a subprocess with a timeout, and returns a
:class:`Verdict`. A case is survived when the command did not hang, printed no
traceback, exited with the expected code, said what is wrong in a message that names
the cause, and left every file the user already had intact (no stray temporary file).

The test suite (tests/faults/test_faults.py) asserts each verdict;
``benchmarks/faults.py`` runs them all and prints the table.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from faulty_board import RATE_HZ, FaultyBoard, bad_checksum, reading, sample_line

REPO = Path(__file__).resolve().parents[2]
#: Longest a case's command may take before it counts as hung.
TIMEOUT_S = 60.0


# --------------------------------------------------------------------------- running
@dataclass
class Result:
    rc: int | None          # None: killed after the timeout (hung)
    out: str
    err: str
    seconds: float
    left: list = field(default_factory=list)   # processes of the command still running after it ended
    tmp_files: list = field(default_factory=list)  # files it left in its temporary folder ($TMPDIR)


#: How long the processes a command started (Lava's) may outlive it.
LEFT_TIMEOUT_S = 10.0


def _group_members(pgid: int) -> list:
    """Pids of the live (not zombie) processes in process group ``pgid``."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()   # after "pid (comm) "
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(entry))
    return found


def _left_behind(pgid: int, timeout_s: float = LEFT_TIMEOUT_S) -> list:
    """The command's processes still alive ``timeout_s`` after it ended (then killed)."""
    deadline = time.monotonic() + timeout_s
    while (left := _group_members(pgid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    if left:
        cmdlines = [Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")[:120]
                    if Path(f"/proc/{pid}/cmdline").exists() else "?" for pid in left]
        try:
            os.killpg(pgid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        return [f"{pid} {cmd}" for pid, cmd in zip(left, cmdlines)]
    return []


def _ctrl_c_as_in_a_terminal():
    # A job started in the background (``cmd &``) inherits SIGINT ignored, and Python keeps it
    # ignored; a user's command in a terminal has it at its default.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def cli(tmp: Path, *args, timeout: float = TIMEOUT_S, interrupt_when=None, watch: str = "err",
        to_group: bool = False) -> Result:
    """Run ``python -m lava_proprio ARGS`` in ``tmp``, in a process group of its own.

    ``interrupt_when(output_so_far) -> bool`` is polled while it runs (``watch``:
    its stderr, or ``"all"``: stdout and stderr); once it is true the process
    gets SIGINT, as from Ctrl-C; ``to_group``: the whole process group gets it,
    as a terminal sends Ctrl-C (Lava's processes included). After it ended,
    :attr:`Result.left` lists its processes still running.
    """
    tmpdir = tmp / "_tmpdir"   # its own $TMPDIR: what it leaves there is seen
    tmpdir.mkdir(exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1", TMPDIR=str(tmpdir))
    out_path, err_path = tmp / "_stdout.txt", tmp / "_stderr.txt"
    t0 = time.monotonic()
    with open(out_path, "w") as fo, open(err_path, "w") as fe:
        p = subprocess.Popen([sys.executable, "-m", "lava_proprio", *map(str, args)], cwd=tmp, env=env,
                             stdin=subprocess.DEVNULL, stdout=fo, stderr=fe, start_new_session=True,
                             preexec_fn=_ctrl_c_as_in_a_terminal)
        if interrupt_when is not None:
            while p.poll() is None and time.monotonic() - t0 < timeout:
                seen = err_path.read_text(errors="replace")
                if watch == "all":
                    seen = out_path.read_text(errors="replace") + seen
                if interrupt_when(seen):
                    if to_group:
                        os.killpg(p.pid, signal.SIGINT)
                    else:
                        p.send_signal(signal.SIGINT)
                    break
                time.sleep(0.005)
        try:
            rc = p.wait(timeout=max(0.1, timeout - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            rc = None
        seconds = time.monotonic() - t0
        left = _left_behind(p.pid)
    res = Result(rc, out_path.read_text(errors="replace"), err_path.read_text(errors="replace"), seconds, left,
                 sorted(str(p.relative_to(tmpdir)) for p in tmpdir.rglob("*")))
    out_path.unlink()
    err_path.unlink()
    import shutil

    shutil.rmtree(tmpdir, ignore_errors=True)
    return res


@dataclass
class Verdict:
    result: Result
    expect_rc: int
    message: str                      # a regular expression the output must match
    intact: list = field(default_factory=list)   # (what, ok) pairs: earlier data unharmed

    @property
    def hung(self) -> bool:
        return self.result.rc is None

    @property
    def traceback(self) -> bool:
        text = self.result.out + self.result.err
        return "Traceback (most recent call last)" in text or "Exception(s) occurred" in text

    @property
    def rc_ok(self) -> bool:
        return self.result.rc == self.expect_rc

    @property
    def message_ok(self) -> bool:
        return re.search(self.message, self.result.out + self.result.err, re.S) is not None

    @property
    def intact_ok(self) -> bool:
        return all(ok for _, ok in self.intact)

    @property
    def nothing_left(self) -> bool:
        return not self.result.left

    @property
    def survived(self) -> bool:
        return (not self.hung and not self.traceback and self.rc_ok and self.message_ok and self.intact_ok
                and self.nothing_left)

    def explain(self) -> str:
        r = self.result
        bad = [k for k, ok in (("hung", not self.hung), ("traceback", not self.traceback),
                               (f"rc {r.rc} != {self.expect_rc}", self.rc_ok),
                               (f"no message /{self.message}/", self.message_ok),
                               (f"processes left running: {r.left}", self.nothing_left)) if not ok]
        bad += [f"lost: {what}" for what, ok in self.intact if not ok]
        return f"{'; '.join(bad) or 'ok'}\n--- stdout\n{r.out[-3000:]}\n--- stderr\n{r.err[-3000:]}"


@dataclass(frozen=True)
class Case:
    name: str
    group: str        # board, dataset, model, run, interrupt, output
    fault: str        # what is wrong, in words
    run: object       # callable(tmp: Path) -> Verdict
    slow: bool = False  # left out of the default test run (the benchmark runs every case)


CASES: list = []


def case(group: str, fault: str, slow: bool = False):
    def register(fn):
        CASES.append(Case(fn.__name__, group, fault, fn, slow))
        return fn
    return register


# --------------------------------------------------------------------------- helpers
def no_temporaries(folder: Path):
    """('no temporary files', ok): nothing like ``.NAME.XXXX.tmp`` left in ``folder``."""
    left = sorted(p.name for p in Path(folder).iterdir() if p.name.startswith(".") and p.name.endswith(".tmp"))
    return (f"no temporary files (found {left})", not left)


def no_temporaries_under(folder: Path):
    """('no temporary files under FOLDER', ok), in every folder below it too."""
    left = sorted(str(p.relative_to(folder)) for p in Path(folder).rglob(".*.tmp"))
    return (f"no temporary files under {Path(folder).name} (found {left})", not left)


def tree(folder: Path) -> dict:
    """Every file below ``folder``: relative path -> bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(Path(folder).rglob("*")) if p.is_file()}


def tree_kept(folder: Path, before: dict, only=None) -> tuple:
    """(what, ok): the files of ``before`` (those under ``only``, if given) are still there, unchanged."""
    now = tree(folder)
    keys = [k for k in before if only is None or k.startswith(only)]
    changed = [k for k in keys if now.get(k) != before[k]]
    return (f"{Path(folder).name}/{only or ''} unchanged (changed or lost: {changed})", bool(keys) and not changed)


def nothing_in_tmpdir(res: Result) -> tuple:
    """(what, ok): the command left no file in its temporary folder (the SensorSource's error file)."""
    return (f"no file left in $TMPDIR (found {res.tmp_files})", not res.tmp_files)


def printed_once(res: Result, text: str) -> tuple:
    n = sum(text in line for line in (res.out + res.err).splitlines())
    return (f"the message printed once (on {n} lines)", n == 1)


def good_dataset(path: Path, n_trials: int = 2, samples: int = 140, n_classes: int = 2) -> Path:
    """A valid 4-channel 350 Hz dataset of ``n_trials`` trials."""
    from lava_proprio.data import write_dataset

    raw = np.stack([np.stack([reading(k + 37 * i) for k in range(samples)], axis=1) for i in range(n_trials)])
    labels = np.arange(n_trials) % n_classes
    write_dataset(path, raw.astype(np.float32), labels, RATE_HZ, [f"class{j}" for j in range(n_classes)],
                  channel_names=["thumb", "index", "middle", "ring"], attrs={"kind": "recorded"})
    return path


def attempt(check, path: Path) -> bool:
    """``check(dataset)`` on the dataset at ``path``; False when it does not read."""
    from lava_proprio.data import read_dataset

    try:
        return bool(check(read_dataset(path)))
    except (ValueError, OSError, IndexError):
        return False


def fingerprint(path: Path):
    return Path(path).read_bytes() if Path(path).exists() else None


def unchanged(path: Path, before) -> tuple:
    return (f"{Path(path).name} unchanged", fingerprint(path) == before)


def still_valid(path: Path, n_trials: int) -> tuple:
    """(what, ok): the dataset still reads, with its ``n_trials`` first trials as they were."""
    ok = attempt(lambda d: d.n_trials >= n_trials and bool(np.all(np.isfinite(d.calibration))), path)
    return (f"{Path(path).name} keeps its {n_trials} trials", ok)


def record(tmp: Path, board: FaultyBoard, out: Path, *extra, duration="0.5", timeout=TIMEOUT_S) -> Result:
    with board:
        return cli(tmp, "record", "--port", board.url, "--label", "class0", "--trials", "1", "--duration",
                   duration, "--auto", "--quiet", "--out", out, *extra, timeout=timeout)


def record_case(tmp: Path, line, message: str, kind="tcp", expect_rc=1, duration="0.5", extra=(),
                **board) -> Verdict:
    """Record one trial from a board playing ``line`` onto a file that has 2 trials."""
    out = good_dataset(tmp / "rec.h5")
    res = record(tmp, FaultyBoard(line, kind=kind, **board), out, *extra, duration=duration)
    return Verdict(res, expect_rc, message, [still_valid(out, 2), no_temporaries(tmp)])


# --------------------------------------------------------------------------- board faults
@case("board", "one reading of 1e39 (overflows float32) in the trial")
def overflow_value(tmp):
    def line(k):
        if k == 60:
            v = reading(k)
            v[2] = 1e39
            return sample_line(k, values=v)
        return sample_line(k)
    v = record_case(tmp, line, r"out of range", expect_rc=0)
    v.intact.append(("the new trial holds only readings the board sent in range",
                     attempt(lambda d: d.n_trials == 3 and float(np.abs(d.raw).max()) < 100, tmp / "rec.h5")))
    return v


@case("board", "the board clock resets to 0 in the middle of a trial")
def clock_reset(tmp):
    # At 1 s: after the link check (0.5 s), inside the 2 s trial.
    return record_case(tmp, lambda k: sample_line(k, timestamp_us=(k if k < 350 else k - 350) * 1e6 / RATE_HZ),
                       r"clock went back", duration="2.0")


@case("board", "the board clock is stuck (every line has the same timestamp)")
def stuck_clock(tmp):
    return record_case(tmp, lambda k: sample_line(k, timestamp_us=123456), r"clock .*(stuck|does not advance)")


@case("board", "the board clock counts milliseconds instead of microseconds")
def millisecond_clock(tmp):
    return record_case(tmp, lambda k: sample_line(k, timestamp_us=k * 1e3 / RATE_HZ),
                       r"clock .*(millisecond|slow)")


@case("board", "every other line is 100 kB of garbage")
def long_garbage_lines(tmp):
    rng = np.random.default_rng(0)
    junk = rng.integers(33, 127, size=100_000).astype(np.uint8).tobytes().replace(b"$", b"#") + b"\r\n"
    v = record_case(tmp, lambda k: junk + sample_line(k) if k % 2 == 0 else sample_line(k), r"garbage",
                    expect_rc=0, rate_hz=RATE_HZ)
    return v


@case("board", "the board sends only lines longer than any valid line ('$' included)")
def only_long_lines(tmp):
    junk = b"$LP," + b"1," * 50_000 + b"*00\r\n"
    return record_case(tmp, lambda k: junk, r"no valid sample")


@case("board", "the board is unplugged in the middle of the trial")
def disconnect_mid_trial(tmp):
    return record_case(tmp, lambda k: sample_line(k) if k < 100 else None, r"disconnected")


def _stale_case(tmp, *extra) -> Verdict:
    # 3 s of lines (readings 10..30) wait in the pty; the board's clock ran on while nobody read,
    # and its live lines (readings 60..80) carry the current time. The trial must hold live ones only.
    backlog = b"".join(sample_line(k) for k in range(1050))
    out = good_dataset(tmp / "rec.h5")
    board = FaultyBoard(lambda k: sample_line(k + 5000, values=reading(k) + 50), kind="pty", backlog=backlog)
    res = record(tmp, board, out, *extra, duration="1.0")
    fresh = attempt(lambda d: d.n_trials == 3 and float(d.trial(2).min()) > 40, out)
    return Verdict(res, 0, r"saved trial", [still_valid(out, 2), ("no buffered (stale) line in the trial", fresh),
                                            (f"the 1 s trial took 1 s or more ({res.seconds:.2f} s)",
                                             res.seconds > 1.0)])


@case("board", "a pty holds 3 s of lines buffered before the trial starts")
def stale_buffered_lines(tmp):
    return _stale_case(tmp)


@case("board", "the same, without the link check before the first trial (--check-seconds 0)")
def stale_buffered_lines_unchecked(tmp):
    return _stale_case(tmp, "--check-seconds", "0")


@case("board", "the link degrades mid-trial: 2 of 3 lines with bad checksums (over --max-fill)")
def too_many_bad_checksums(tmp):
    # Good through the link check (0.5 s), bad from 1 s on, inside the 1 s trial.
    return record_case(tmp, lambda k: sample_line(k) if k < 350 or k % 3 == 0 else bad_checksum(sample_line(k)),
                       r"refused: .* more than --max-fill 0\.1", duration="1.0")


@case("board", "2 of 3 lines have bad checksums from the start (the link check refuses it)")
def bad_link_from_the_start(tmp):
    return record_case(tmp, lambda k: sample_line(k) if k % 3 == 0 else bad_checksum(sample_line(k)),
                       r"lines arrive slower than the board makes them.*bad-checksum")


@case("board", "record --rate 0.001 (outside the supported sample rates)")
def record_rate_too_low(tmp):
    out = tmp / "new.h5"
    res = record(tmp, FaultyBoard(sample_line), out, "--rate", "0.001")
    return Verdict(res, 1, r"rate.*0\.001", [("no file created", not out.exists())])


@case("output", "record --out in a folder that does not exist")
def record_out_missing_folder(tmp):
    res = record(tmp, FaultyBoard(sample_line), tmp / "nowhere" / "rec.h5", duration="2.0")
    return Verdict(res, 1, r"nowhere.*(does not exist|No such)", [("failed before recording", "recording from" not in res.err)])


@case("output", "record --out where a file is in the way of the folder")
def record_out_not_writable(tmp):
    (tmp / "afile").write_text("x")
    res = record(tmp, FaultyBoard(sample_line), tmp / "afile" / "rec.h5", duration="2.0")
    return Verdict(res, 1, r"afile.*not a (folder|directory)", [("failed before recording", "recording from" not in res.err)])


@case("output", "record --out where writing is not permitted (/sys)")
def record_out_permission_denied(tmp):
    res = record(tmp, FaultyBoard(sample_line), "/sys/rec.h5", duration="2.0")
    return Verdict(res, 1, r"/sys.*(ermission|not writable)", [("failed before recording", "recording from" not in res.err)])


# --------------------------------------------------------------------------- corrupt datasets
def corrupt(path: Path, change) -> Path:
    """Apply ``change(h5py.File)`` to a good dataset file, bypassing every writer check."""
    with h5py.File(path, "r+") as h:
        change(h)
    return path


def info_case(tmp, change, message: str, command="info") -> Verdict:
    path = corrupt(good_dataset(tmp / "bad.h5"), change)
    before = fingerprint(path)
    res = cli(tmp, command, path, *(["--quiet"] if command == "encode" else []))
    return Verdict(res, 1, message, [unchanged(path, before), no_temporaries(tmp)])


def _attr(name, value):
    def change(h):
        h.attrs[name] = value
    return change


def _spikes_with_encoder(text):
    def change(h):
        n, c, _ = h["raw"].shape
        g = h.create_group("spikes")
        g.create_dataset("packed", data=np.zeros((n, 2 * c, 50), dtype=np.uint8))
        g.create_dataset("lengths", data=np.full(n, 400, dtype=np.int64))
        g.attrs["n_steps"] = 400
        g.attrs["encoder"] = text
    return change


@case("dataset", "sample rate 0.001 Hz in the file (each trial would last 39 hours of 1 ms steps)")
def rate_too_low_in_file(tmp):
    return info_case(tmp, _attr("sample_rate_hz", 0.001), r"bad\.h5: field 'sample_rate_hz'.*1\.\.100000.*0\.001",
                     command="encode")


@case("dataset", "sample rate 1e9 Hz in the file")
def rate_too_high_in_file(tmp):
    return info_case(tmp, _attr("sample_rate_hz", 1e9), r"bad\.h5: field 'sample_rate_hz'.*1e\+09", command="encode")


@case("dataset", "sample rate attribute is the string 'fast'")
def rate_not_a_number(tmp):
    return info_case(tmp, _attr("sample_rate_hz", "fast"), r"bad\.h5: field 'sample_rate_hz'.*'fast'")


@case("dataset", "label names stored as integers")
def label_names_integers(tmp):
    def change(h):
        del h["label_names"]
        h.create_dataset("label_names", data=np.array([0, 1]))
    return info_case(tmp, change, r"bad\.h5: field 'label_names' must hold strings")


@case("dataset", "duplicate label names")
def label_names_duplicate(tmp):
    return info_case(tmp, lambda h: h["label_names"].__setitem__(1, "class0"),
                     r"bad\.h5: field 'label_names' has duplicate names: \['class0'\]")


@case("dataset", "a NaN reading in trial 1")
def nan_reading(tmp):
    def change(h):
        raw = h["raw"][()]
        raw[1, 2, 17] = np.nan
        h["raw"][...] = raw
    return info_case(tmp, change, r"bad\.h5: field 'raw', trial 1, channel 2: non-finite reading \(nan\) at sample 17")


@case("dataset", "invalid JSON in the spikes' encoder attribute")
def encoder_attribute_not_json(tmp):
    return info_case(tmp, _spikes_with_encoder("{not json"), r"bad\.h5: attribute 'spikes/encoder' is not a valid JSON")


@case("dataset", "write_dataset (Python API) at 0.001 Hz")
def write_rate_too_low(tmp):
    return python_case(tmp, """
        import numpy as np
        from lava_proprio.data import write_dataset
        write_dataset("slow.h5", np.ones((2, 4, 7), np.float32), [0, 1], 0.001, ["a", "b"])
    """, r"slow\.h5: field 'sample_rate_hz'.*0\.001", [("no file written", lambda: not (tmp / "slow.h5").exists())])


def python_case(tmp, code: str, message: str, checks=()) -> Verdict:
    """Run ``code`` as a user's script would: a ValueError/OSError becomes one line and exit 1."""
    import textwrap

    script = tmp / "user_script.py"
    script.write_text("import sys\ntry:\n" + textwrap.indent(textwrap.dedent(code), "    ")
                      + "\nexcept (ValueError, OSError) as exc:\n    print(f'error: {exc}', file=sys.stderr)\n"
                        "    sys.exit(1)\n")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    t0 = time.monotonic()
    try:
        p = subprocess.run([sys.executable, str(script)], cwd=tmp, env=env, capture_output=True, text=True,
                           timeout=TIMEOUT_S)
        res = Result(p.returncode, p.stdout, p.stderr, time.monotonic() - t0)
    except subprocess.TimeoutExpired as exc:
        res = Result(None, str(exc.stdout or ""), str(exc.stderr or ""), time.monotonic() - t0)
    return Verdict(res, 1, message, [(what, check()) for what, check in checks] + [no_temporaries(tmp)])


# --------------------------------------------------------------------------- corrupt runs and models
_TEMPLATE: dict = {}


def trained(tmp: Path) -> tuple:
    """A tiny trained hybrid run, its dataset and its exported model, copied into ``tmp``.

    Trained once per process (about 10 s on 2 cores) by the project's own protocol.
    Returns ``(data.h5, run_dir, model.net)`` in ``tmp``.
    """
    import shutil
    import tempfile

    if "dir" not in _TEMPLATE:
        from lava_proprio.deploy.export import export_netx
        from lava_proprio.training.protocol import run_protocol
        from lava_proprio.training.synthetic import write_synthetic_dataset

        import atexit

        base = Path(tempfile.mkdtemp(prefix="lava-proprio-faults-"))
        atexit.register(shutil.rmtree, base, True)  # the template goes with the process that made it
        data = write_synthetic_dataset(base / "data.h5", n_per_class=4, n_classes=3, n_sensors=4, steps=200,
                                       seed=0)
        run_protocol(data, base / "run", models="hybrid", epochs=1, repeats=1, hidden=(12, 12), progress=False,
                     report=False, log=lambda *a, **k: None)
        export_netx(base / "run", base / "model.net")
        _TEMPLATE["dir"] = base
    base = _TEMPLATE["dir"]
    shutil.copy(base / "data.h5", tmp / "data.h5")
    shutil.copytree(base / "run", tmp / "run")
    shutil.copy(base / "model.net", tmp / "model.net")
    return tmp / "data.h5", tmp / "run", tmp / "model.net"


def _edit_model(path: Path, edit):
    import torch

    payload = torch.load(path, weights_only=True)
    edit(payload["state_dict"])
    torch.save(payload, path)


def _first_weight(state: dict) -> str:
    return next(k for k, v in state.items() if k.endswith("weight") and v.ndim >= 2)


def export_case(tmp, edit_run, message: str) -> Verdict:
    data, run, net = trained(tmp)
    edit_run(run)
    out = tmp / "out.net"
    res = cli(tmp, "export", run, "--out", out)
    return Verdict(res, 1, message, [("no model file written", not out.exists()), no_temporaries(tmp)])


@case("model", "model.pt with a weight of the wrong shape")
def model_wrong_shape(tmp):
    import torch

    def edit(run):
        def wrong(state):
            k = _first_weight(state)
            state[k] = torch.zeros(tuple(s + 1 for s in state[k].shape))
        _edit_model(run / "hybrid" / "repeat_0" / "model.pt", wrong)
    return export_case(tmp, edit, r"model\.pt: .*(shape|size)")


@case("model", "model.pt with NaN weights")
def model_nan_weights(tmp):
    def edit(run):
        def nan(state):
            state[_first_weight(state)].fill_(float("nan"))
        _edit_model(run / "hybrid" / "repeat_0" / "model.pt", nan)
    return export_case(tmp, edit, r"model\.pt: .*(NaN|non-finite)")


@case("model", "config.json of the run is not valid JSON")
def config_invalid_json(tmp):
    return export_case(tmp, lambda run: (run / "hybrid" / "repeat_0" / "config.json").write_text("{oops"),
                       r"config\.json.*(not valid JSON|JSON)")


@case("output", "export --out where writing is not permitted (/sys)")
def export_out_permission_denied(tmp):
    data, run, net = trained(tmp)
    res = cli(tmp, "export", run, "--out", "/sys/m.net")
    return Verdict(res, 1, r"/sys/m\.net: cannot write", [no_temporaries(tmp)])


@case("model", "a corrupt last.pt when training resumes")
def corrupt_checkpoint(tmp):
    data, run, net = trained(tmp)
    ck = run / "hybrid" / "repeat_0" / "last.pt"
    ck.write_bytes(ck.read_bytes()[:200])
    before = fingerprint(run / "hybrid" / "repeat_0" / "model.pt")
    res = cli(tmp, "train", data, "--out", run, "--model", "hybrid", "--epochs", "2", "--repeats", "1",
              "--hidden", "12,12", "--quiet")
    return Verdict(res, 1, r"last\.pt.*--no-resume", [unchanged(run / "hybrid" / "repeat_0" / "model.pt", before)])


@case("model", "split.json names a test trial the dataset does not have")
def split_out_of_range(tmp):
    data, run, net = trained(tmp)
    split = json.loads((run / "split.json").read_text())
    split["test"] = list(split["test"]) + [999]
    (run / "split.json").write_text(json.dumps(split))
    res = cli(tmp, "verify", net, run, data)
    return Verdict(res, 1, r"split\.json.*999.*(12 trials|out of range)")


def other_dataset(tmp: Path, like_the_run: bool = False, spikes: bool = False) -> Path:
    """Another synthetic dataset: of other classes and trial counts, or (``like_the_run``) of the
    run's classes, trial counts and lengths, with other readings (another seed)."""
    from lava_proprio.training.synthetic import write_synthetic_dataset

    shape = dict(n_per_class=4, n_classes=3) if like_the_run else dict(n_per_class=2, n_classes=2)
    return Path(write_synthetic_dataset(tmp / "other.h5", n_sensors=4, steps=200, with_spikes=spikes, seed=5,
                                        **shape))


#: The one line that refuses a dataset other than the run's: both files and what differs.
OTHER_DATASET = r"other\.h5: not the dataset the run was trained on \(\S*split\.json records \S*data\.h5\): "


@case("model", "verify given another dataset than the run's (other classes and trial counts)")
def verify_other_dataset(tmp):
    data, run, net = trained(tmp)
    res = cli(tmp, "verify", net, run, other_dataset(tmp))
    return Verdict(res, 1, OTHER_DATASET + r"4 trials, not 12; .*classes \['object0', 'object1'\], not ")


@case("model", "verify given another dataset with the run's classes, trial counts and lengths")
def verify_other_readings(tmp):
    data, run, net = trained(tmp)
    res = cli(tmp, "verify", net, run, other_dataset(tmp, like_the_run=True))
    return Verdict(res, 1, OTHER_DATASET + r"other labels, lengths or readings \(.*sha256 [0-9a-f]{12}, not [0-9a-f]{12}\)")


def _without_fingerprint(run: Path):
    # a run directory written before training recorded the dataset's fingerprint
    split = json.loads((run / "split.json").read_text())
    del split["dataset_fingerprint"]
    (run / "split.json").write_text(json.dumps(split))


@case("model", "verify of a run from before fingerprints (split.json without one), its own dataset", slow=True)
def old_run_verifies(tmp):
    data, run, net = trained(tmp)
    _without_fingerprint(run)
    res = cli(tmp, "verify", net, run, data)
    return Verdict(res, 0, r"(?m)^agreement: 1\.0000$")


@case("model", "verify of a run from before fingerprints, given another dataset (the class check)", slow=True)
def old_run_other_dataset(tmp):
    data, run, net = trained(tmp)
    _without_fingerprint(run)
    res = cli(tmp, "verify", net, run, other_dataset(tmp))
    return Verdict(res, 1, r"other\.h5: classes \['object0', 'object1'\] are not the run's")


@case("model", "train resuming a run directory with another dataset (same classes and split)")
def train_resume_other_dataset(tmp):
    data, run, net = trained(tmp)
    before = tree(run)
    res = cli(tmp, "train", other_dataset(tmp, like_the_run=True, spikes=True), "--out", run, "--model", "hybrid", "--epochs",
              "1", "--hidden", "12,12", "--quiet")
    return Verdict(res, 1, OTHER_DATASET + r"other labels, .*; use a new --out", [tree_kept(run, before)])


@case("run", "run --source file:OTHER.h5:test (the test trials of the run, from another dataset)", slow=True)
def run_test_trials_other_dataset(tmp):
    data, run, net = trained(tmp)
    res = cli(tmp, "run", net, "--source", f"file:{other_dataset(tmp)}:test")
    return Verdict(res, 1, OTHER_DATASET + r"4 trials, not 12")


def _net_case(tmp, change, message: str) -> Verdict:
    data, run, net = trained(tmp)
    change(net)
    res = cli(tmp, "run", net, "--source", f"file:{data}:0")
    return Verdict(res, 1, message)


@case("model", ".net file missing a layer")
def netx_missing_layer(tmp):
    def change(net):
        with h5py.File(net, "r+") as h:
            del h["layer"][str(len(h["layer"]) - 1)]
    return _net_case(tmp, change, r"model\.net: .*layer")


@case("model", ".net file cut off in the middle (truncated copy)")
def netx_truncated(tmp):
    return _net_case(tmp, lambda net: net.write_bytes(net.read_bytes()[: net.stat().st_size // 2]),
                     r"model\.net: .*(truncated|not .*netx|cannot be (read|opened))")


@case("model", ".net file with fewer class names than outputs")
def netx_too_few_class_names(tmp):
    def change(net):
        with h5py.File(net, "r+") as h:
            info = json.loads(h["lava_proprio"].attrs["info"])
            info["class_names"] = info["class_names"][:1]
            h["lava_proprio"].attrs["info"] = json.dumps(info)
    return _net_case(tmp, change, r"model\.net: .*class names")


@case("run", "run --source file:DATA.h5:-1")
def run_source_negative_trial(tmp):
    data, run, net = trained(tmp)
    res = cli(tmp, "run", net, "--source", f"file:{data}:-1")
    return Verdict(res, 1, r"-1.*(trial|TRIALS)")


@case("run", "run --source file:DATA.h5:abc")
def run_source_not_trials(tmp):
    data, run, net = trained(tmp)
    res = cli(tmp, "run", net, "--source", f"file:{data}:abc")
    return Verdict(res, 1, r"abc.*(trial|TRIALS)")


@case("run", "run on a serial board that is unplugged after 0.3 s")
def run_serial_disconnect(tmp):
    data, run, net = trained(tmp)
    with FaultyBoard(lambda k: sample_line(k) if k < 100 else None) as board:
        res = cli(tmp, "run", net, "--source", f"serial:{board.url}", "--seconds", "5")
    return Verdict(res, 1, r"(?m)^lava-proprio run: error: SensorSource\(.*disconnected",
                   [printed_once(res, "disconnected"), nothing_in_tmpdir(res)])


@case("run", "run on a serial board that sends only bad-checksum lines", slow=True)
def run_serial_only_bad_lines(tmp):
    data, run, net = trained(tmp)
    with FaultyBoard(lambda k: bad_checksum(sample_line(k))) as board:
        res = cli(tmp, "run", net, "--source", f"serial:{board.url}", "--seconds", "5")
    return Verdict(res, 1, r"(?m)^lava-proprio run: error: .*no valid sample.*bad-checksum",
                   [printed_once(res, "no valid sample"), nothing_in_tmpdir(res)])


# --------------------------------------------------------------------------- Ctrl-C and outputs
def _temporaries(folder: Path) -> list:
    return [p for p in Path(folder).iterdir() if p.name.startswith(".") and p.name.endswith(".tmp")]


def big_dataset(path: Path) -> Path:
    """A dataset whose encoding takes a few seconds (120 trials of 6 s)."""
    from lava_proprio.training.synthetic import write_synthetic_dataset

    return Path(write_synthetic_dataset(path, n_per_class=40, n_classes=3, n_sensors=4, steps=6000,
                                        with_spikes=False, seed=1))


@case("interrupt", "Ctrl-C while encode is encoding")
def interrupt_encoding(tmp):
    path = big_dataset(tmp / "data.h5")
    before = fingerprint(path)
    res = cli(tmp, "encode", path, interrupt_when=lambda err: "encode " in err)
    return Verdict(res, 130, r"(?m)^lava-proprio encode: interrupted$", [unchanged(path, before), no_temporaries(tmp)])


@case("interrupt", "Ctrl-C while encode writes the file")
def interrupt_writing(tmp):
    path = big_dataset(tmp / "data.h5")
    res = cli(tmp, "encode", path, "--quiet", interrupt_when=lambda err: bool(_temporaries(tmp)))
    # The write had begun: it is finished (the file is the encoded one), then the command stops.
    whole = attempt(lambda d: d.n_trials == 120 and d.spikes is not None, path)
    return Verdict(res, 130, r"(?m)^lava-proprio encode: interrupted$",
                   [("data.h5 is whole: the write that had begun finished", whole), no_temporaries(tmp)])


@case("interrupt", "Ctrl-C while record records its second trial")
def interrupt_recording(tmp):
    out = good_dataset(tmp / "rec.h5")
    with FaultyBoard(sample_line) as board:
        res = cli(tmp, "record", "--port", board.url, "--label", "class0", "--trials", "3", "--duration", "1.0",
                  "--auto", "--pause", "0", "--quiet", "--out", out,
                  interrupt_when=lambda err: "saved trial 1/3" in err)
    return Verdict(res, 130, r"interrupted: trial 2 discarded; .*keeps 3 trials",
                   [still_valid(out, 3), no_temporaries(tmp)])


@case("interrupt", "Ctrl-C (to the process group, as a terminal sends it) while run plays a file in the Lava graph")
def interrupt_run(tmp):
    data, run, net = trained(tmp)
    before = {p: fingerprint(p) for p in (data, net)}
    # 10 s between trials: the graph is still running when the first trial's decision is printed
    # (all 12 trials would take 2 minutes, past the timeout: a lost Ctrl-C counts as hung)
    res = cli(tmp, "run", net, "--source", f"file:{data}", "--pause-ms", "10000", watch="all", to_group=True,
              interrupt_when=lambda out: re.search(r"trial +0 +done", out) is not None)
    return Verdict(res, 130, r"(?m)^lava-proprio run: interrupted$",
                   [unchanged(p, b) for p, b in before.items()]
                   + [printed_once(res, "interrupted"), ("stopped within the second trial",
                                                          re.search(r"trial +2 ", res.out) is None),
                      no_temporaries(tmp)])


@case("interrupt", "Ctrl-C (to the process group) while run decides live on a serial board", slow=True)
def interrupt_run_serial(tmp):
    data, run, net = trained(tmp)
    with FaultyBoard(sample_line) as board:
        # a live source runs until stopped: Ctrl-C is how a user ends it
        res = cli(tmp, "run", net, "--source", f"serial:{board.url}", "--seconds", "120", watch="all",
                  to_group=True, interrupt_when=lambda out: re.search(r"t= +\d+ ms", out) is not None)
    return Verdict(res, 130, r"(?m)^lava-proprio run: interrupted$", [printed_once(res, "interrupted"),
                                                                       nothing_in_tmpdir(res)])


@case("interrupt", "Ctrl-C (to the process group) while verify runs the Lava graph")
def interrupt_verify(tmp):
    data, run, net = trained(tmp)
    before, data_before = tree(run), fingerprint(data)
    # --pause-ms 10000: about 20 s of graph steps; interrupted once its progress bar has moved
    res = cli(tmp, "verify", net, run, data, "--pause-ms", "10000", "--plot", tmp / "verify.png", to_group=True,
              interrupt_when=lambda err: re.search(r"lava: .*\| [1-9]\d*/\d+", err) is not None)
    return Verdict(res, 130, r"(?m)^lava-proprio verify: interrupted$",
                   [tree_kept(run, before), unchanged(data, data_before), printed_once(res, "interrupted"),
                    ("no plot written", not (tmp / "verify.png").exists()), no_temporaries(tmp)])


def _interrupted_training(tmp, resume: bool) -> Verdict:
    import torch

    data, run, net = trained(tmp)
    before = tree(run)
    ck = run / "cuba" / "repeat_0" / "last.pt"
    args = ("train", data, "--out", run, "--model", "cuba", "--epochs", "8", "--hidden", "12,12",
            "--batch-size", "1", "--quiet")
    # last.pt is renamed into place as epoch 0's last act: the Ctrl-C lands in epoch 1's 9 batches
    res = cli(tmp, *args, to_group=True, interrupt_when=lambda _: ck.exists())
    checks = [tree_kept(run, before, only="hybrid"), printed_once(res, "interrupted"), no_temporaries_under(run)]
    try:
        state = torch.load(ck, weights_only=True)
        checks.append((f"last.pt holds a finished epoch before the last ({state['epoch']})",
                       0 <= int(state["epoch"]) < 7 and len(state["history"]) == int(state["epoch"]) + 1))
        kept = json.loads((run / "results.json").read_text())
        checks.append(("results.json is whole and keeps the hybrid's results",
                       kept["model_keys"] == ["hybrid"] and kept["hybrid"] == json.loads(before["results.json"])["hybrid"]))
    except Exception as exc:  # noqa: BLE001 - a checkpoint or results file that does not read
        checks.append((f"last.pt and results.json read ({type(exc).__name__}: {exc})", False))
    if resume:
        # the same command again goes on from last.pt and finishes
        again = cli(tmp, *args)
        history = run / "cuba" / "repeat_0" / "history.json"
        checks.append((f"the resumed run finished (rc {again.rc}: {again.err.strip()[-300:]})",
                       again.rc == 0 and history.exists() and len(json.loads(history.read_text())) == 8))
        checks.append(tree_kept(run, before, only="hybrid"))
    return Verdict(res, 130, r"(?m)^lava-proprio train: interrupted$", checks)


@case("interrupt", "Ctrl-C (to the process group) mid-epoch while train adds a model to a run")
def interrupt_training(tmp):
    return _interrupted_training(tmp, resume=False)


@case("interrupt", "the same, then the same command again: it resumes from last.pt and finishes", slow=True)
def interrupted_training_resumes(tmp):
    return _interrupted_training(tmp, resume=True)


@case("interrupt", "temporary files left by a killed writer")
def stale_temporaries(tmp):
    path = good_dataset(tmp / "data.h5")
    dead = tmp / ".data.h5.999999999.k3j4h5g6.tmp"   # no such process
    old = tmp / ".data.h5.a8f3k2m1.tmp"              # an older version's name, a day old
    live = tmp / f".data.h5.{os.getpid()}.q1w2e3r4.tmp"  # a writer that is still running
    for p in (dead, old, live):
        p.write_bytes(b"half a file")
    os.utime(old, (time.time() - 86400, time.time() - 86400))
    res = cli(tmp, "encode", path, "--quiet")
    checks = [("the dead writer's temporary file removed", not dead.exists()),
              ("the old temporary file removed", not old.exists()),
              ("a running writer's temporary file kept", live.exists())]
    live.unlink()
    return Verdict(res, 0, r"encoded", checks + [no_temporaries(tmp)])


@case("output", "encode --out in a folder that does not exist")
def encode_out_missing_folder(tmp):
    path = big_dataset(tmp / "data.h5")
    before = fingerprint(path)
    res = cli(tmp, "encode", path, "--out", tmp / "nowhere" / "enc.h5")
    return Verdict(res, 1, r"nowhere/enc\.h5: folder .*nowhere does not exist",
                   [unchanged(path, before), ("failed before encoding", "encode " not in res.err)])


@case("output", "simulate --out where writing is not permitted (/sys)")
def simulate_out_permission_denied(tmp):
    res = cli(tmp, "simulate", "--out", "/sys/sim.h5", "--trials-per-object", "50", timeout=30)
    return Verdict(res, 1, r"/sys/sim\.h5: cannot write")


@case("output", "simulate_dataset (Python quick start) into a folder that does not exist")
def simulate_dataset_missing_folder(tmp):
    return python_case(tmp, """
        from lava_proprio.sim import simulate_dataset
        simulate_dataset("nowhere/sim.h5", trials_per_object=50, progress=False)
    """, r"nowhere/sim\.h5: folder nowhere does not exist")
