"""Fault survival: every fault case of docs/reliability.md against the real command line.

    PYTHONPATH=$PWD .venv/bin/python benchmarks/faults.py [CASE ...]

Each case (tests/faults/fault_cases.py: a misbehaving TCP/pty board, a corrupt
dataset, model, run or netx file, a Ctrl-C, an output that cannot be written) runs
one ``lava-proprio`` command in a subprocess (its own process group) with a
timeout. It is survived when the command did not hang, printed no traceback,
exited with the expected code, named the cause in its message, left earlier data
intact, and left no process running. Every case runs, also those the test suite
marks slow. The table shows each case; the last line is ``faults_survived: K/N``.
"""

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "faults"))

import fault_cases  # noqa: E402


def main(names) -> int:
    cases = [c for c in fault_cases.CASES if not names or c.name in names]
    rows = []
    for c in cases:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.monotonic()
            try:
                v = c.run(Path(tmp))
                ok, why, rc = v.survived, v.explain().splitlines()[0], v.result.rc
            except Exception as exc:  # noqa: BLE001 - a case that breaks counts as not survived
                ok, why, rc = False, f"case failed: {type(exc).__name__}: {exc}", None
            rows.append((c.group, c.name, rc, time.monotonic() - t0, ok, why))
        g, n, rc, dt, ok, why = rows[-1]
        print(f"{g:<10} {n:<34} rc={str(rc):<5} {dt:6.1f} s  {'survived' if ok else 'FAILED: ' + why}",
              flush=True)
    print()
    print("| group | case | exit code | seconds | survived |")
    print("|---|---|---|---|---|")
    for g, n, rc, dt, ok, why in rows:
        print(f"| {g} | {n} | {rc} | {dt:.1f} | {'yes' if ok else 'NO: ' + why} |")
    print(f"faults_survived: {sum(r[4] for r in rows)}/{len(rows)}")
    return 0 if all(r[4] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
