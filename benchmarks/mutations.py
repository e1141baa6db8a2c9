"""Mutation check: does the test suite fail when the code is wrong?

Applies each of a fixed list of deliberate mistakes, one at a time, to a COPY of the package
(and of tests/) in a temporary folder, runs the tests that should notice it, and counts the
mutants the tests kill (a test fails). The real tree is never modified. Before the mutants,
the same tests run once on the unmodified copy: they must pass there, or a kill would mean
nothing.

    python benchmarks/mutations.py            # all mutants; prints "mutants_killed: K/N"
    python benchmarks/mutations.py --list     # the mutants and their tests
    python benchmarks/mutations.py --only occlusion-0.5 --only cuba-current-saturates

Not part of `make test` (it runs the relevant tests once per mutant: several minutes).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    name: str
    why: str
    path: str                 # file in the package, relative to the repository root
    old: str                  # text replaced (must occur exactly once)
    new: str
    tests: tuple              # test files (or node ids) that should fail


MUTANTS = [
    Mutant("occlusion-0.5", "spindle occlusion factor S 0.156 -> 0.5 (Ia at rest 69 -> 79 pps)",
           "lava_proprio/encoding/params.py", "occlusion: float = 0.156", "occlusion: float = 0.5",
           ("tests/encoding/test_encoding_reference.py",)),
    Mutant("bag1-gain", "bag1's primary gain G 20000 -> 18000 pps/L0 (a mistyped Table 1 value)",
           "lava_proprio/encoding/params.py",
           "beta_gamma=0.2592, force_gamma=0.0289, g_primary=20000.0",
           "beta_gamma=0.2592, force_gamma=0.0289, g_primary=18000.0",
           ("tests/encoding/test_encoding_reference.py",)),
    Mutant("secondary-x-swapped", "secondary ending: X and 1 - X swapped between the regions (Eq. 8)",
           "lava_proprio/encoding/kernel.py",
           "fib[k, C_X] * (fib[k, C_LSEC] / fib[k, C_L0SR]) * sr",
           "(1.0 - fib[k, C_X]) * (fib[k, C_LSEC] / fib[k, C_L0SR]) * sr",
           ("tests/encoding/test_encoding_reference.py",)),
    Mutant("newton-exit-0.1", "the damping solve's Newton loop exits at 10 % steps instead of 1 %",
           "lava_proprio/encoding/kernel.py", "abs(step) <= 1e-2 * abs(w)", "abs(step) <= 0.1 * abs(w)",
           ("tests/encoding/test_encoding_reference.py::test_newton_early_exit_is_within_4e_5_of_a_full_solve",)),
    Mutant("ia-ii-swapped", "encode's layout: Ia written to the II columns and II to the Ia columns",
           "lava_proprio/encoding/stream.py",
           "np.multiply(ia.T, dt, out=prob[:, 0::2])\n    np.multiply(ii.T, dt, out=prob[:, 1::2])",
           "np.multiply(ia.T, dt, out=prob[:, 1::2])\n    np.multiply(ii.T, dt, out=prob[:, 0::2])",
           ("tests/encoding/test_encoding_layout.py",)),
    Mutant("grid-off-by-one", "the 1 ms grid's zero-order hold shows each step the next reading",
           "lava_proprio/timebase.py",
           "np.floor(np.arange(int(n_steps), dtype=np.float64) * float(fs) / 1000.0)",
           "np.floor(np.arange(1, int(n_steps) + 1, dtype=np.float64) * float(fs) / 1000.0)",
           ("tests/encoding/test_encoding_numerics.py", "tests/encoding/test_encoding_validation.py",
            "tests/encoding/test_encoding_lava.py")),
    Mutant("cuba-current-saturates", "the 24-bit CUBA current saturates instead of wrapping around",
           "lava_proprio/deploy/fixed_point.py",
           "                un -= 2 * MAX_STATE\n            elif un <= -MAX_STATE:\n                un += 2 * MAX_STATE",
           "                un = MAX_STATE - 1\n            elif un <= -MAX_STATE:\n                un = -MAX_STATE + 1",
           ("tests/deploy/test_deploy_fixed_point_limits.py",)),
    Mutant("resonator-unbounded", "the RF-IZ real part is not saturated at 24 bits",
           "lava_proprio/deploy/fixed_point.py",
           "            rn = min(max(rn, -MAX_STATE + 1), MAX_STATE - 1)\n", "",
           ("tests/deploy/test_deploy_fixed_point_limits.py",)),
    Mutant("no-layer-delay", "layers integrate this step's spikes (no one-step synaptic delay)",
           "lava_proprio/deploy/fixed_point.py",
           "        # every neuron integrates what its synapse buffered last step ...",
           "        pre0 = np.asarray(spikes_in).reshape(-1) != 0\n"
           "        for k, st in enumerate(self._state):\n"
           "            _synapse(st.wt, pre0 if k == 0 else self._state[k - 1].s, st.a)\n"
           "            if st.wt_imag is not None:\n"
           "                _synapse(st.wt_imag, pre0 if k == 0 else self._state[k - 1].s, st.a_imag)\n"
           "        # every neuron integrates what its synapse buffered last step ...",
           ("tests/deploy/test_deploy_fixed_point.py",)),
    Mutant("rf-nudge-down", "the export nudges RF-IZ decays down instead of up",
           "lava_proprio/deploy/netx_file.py", "np.float64(value + RF_DECAY_NUDGE)",
           "np.float64(value - RF_DECAY_NUDGE)",
           ("tests/deploy/test_deploy_export.py",)),
    Mutant("json-not-atomic", "JSON and text files written straight into the target",
           "lava_proprio/atomic.py",
           "    def fill(tmp):\n        with open(tmp, \"w\", encoding=encoding) as fh:\n            fh.write(text)\n\n"
           "    return replace_file(path, fill)",
           "    Path(path).write_text(text, encoding=encoding)\n    return Path(path)",
           ("tests/test_writers_killed.py::test_sigkill_mid_write_keeps_the_old_file_and_the_next_write_cleans_up[results_json]",)),
    Mutant("stale-temporaries-kept", "a killed writer's temporary file is never cleaned up",
           "lava_proprio/atomic.py", "    remove_stale_temporaries(path, suffix)\n", "",
           ("tests/test_writers_killed.py::test_sigkill_mid_write_keeps_the_old_file_and_the_next_write_cleans_up[dataset]",)),
    Mutant("resume-without-optimizer", "resume restores the weights but not Adam's state",
           "lava_proprio/models/fitting.py", "        optimizer.load_state_dict(state[\"optimizer\"])\n", "",
           ("tests/training/test_training_protocol.py::test_train_torch_resume_matches_an_uninterrupted_run",
            "tests/test_resume_killed.py")),
    Mutant("resume-repeats-an-epoch", "resume starts again at the checkpoint's own epoch",
           "lava_proprio/models/fitting.py", "start_epoch = int(state[\"epoch\"]) + 1",
           "start_epoch = int(state[\"epoch\"])",
           ("tests/test_resume_killed.py",)),
]


def _copy_tree(dst: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")
    for name in ("lava_proprio", "tests", "firmware"):
        shutil.copytree(ROOT / name, dst / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, dst / name)


def _apply(copy: Path, m: Mutant) -> None:
    f = copy / m.path
    text = f.read_text()
    if text.count(m.old) != 1:
        raise SystemExit(f"mutant {m.name}: expected the text once in {m.path}, found it "
                         f"{text.count(m.old)} times (the code moved: update the mutant)")
    f.write_text(text.replace(m.old, m.new))


def _pytest(copy: Path, tests, timeout: float) -> tuple[int, float, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy)           # the copy's package, not the installed one
    env["NUMBA_CACHE_DIR"] = str(copy / ".numba_cache")
    env.pop("PYTEST_ADDOPTS", None)
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
           "-m", "not slow", *tests]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
        code, out = r.returncode, r.stdout + r.stderr
    except subprocess.TimeoutExpired:
        code, out = -1, "timed out"
    return code, time.perf_counter() - t0, out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--only", action="append", default=[], metavar="NAME", help="run only these")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per pytest run")
    parser.add_argument("--no-baseline", action="store_true", help="skip the run on the unmodified copy")
    args = parser.parse_args(argv)
    mutants = [m for m in MUTANTS if not args.only or m.name in args.only]
    if args.list:
        for m in mutants:
            print(f"{m.name:26s} {m.why}\n{'':26s} {m.path}; tests: {', '.join(m.tests)}")
        return 0
    unknown = set(args.only) - {m.name for m in MUTANTS}
    if unknown:
        parser.error(f"unknown mutants: {', '.join(sorted(unknown))}")
    with tempfile.TemporaryDirectory(prefix="lava-proprio-mutants-") as tmp:
        clean = Path(tmp) / "clean"
        _copy_tree(clean)
        if not args.no_baseline:
            tests = sorted({t for m in mutants for t in m.tests})
            code, secs, out = _pytest(clean, tests, args.timeout)
            if code != 0:
                print(out[-3000:])
                print(f"baseline: the tests fail on the unmodified copy (exit {code}); no mutant counts")
                return 2
            print(f"baseline: {len(tests)} test files pass on the unmodified copy ({secs:.0f} s)")
        killed = 0
        for k, m in enumerate(mutants):
            copy = Path(tmp) / f"m{k}"
            _copy_tree(copy)
            _apply(copy, m)
            code, secs, out = _pytest(copy, m.tests, args.timeout)
            # exit 1: tests failed. 2-5 (interrupted, internal error, usage, nothing collected) and
            # timeouts are not kills.
            dead = code == 1
            killed += dead
            print(f"{'killed  ' if dead else 'SURVIVED'} {m.name:26s} {secs:6.0f} s  {m.why}", flush=True)
            if not dead:
                print("   " + "\n   ".join(out.strip().splitlines()[-5:]))
            shutil.rmtree(copy, ignore_errors=True)
    print(f"mutants_killed: {killed}/{len(mutants)}")
    return 0 if killed == len(mutants) else 1


if __name__ == "__main__":
    sys.exit(main())
