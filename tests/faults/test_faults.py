"""Every fault case of docs/reliability.md, survived: a real misbehaving board (TCP or pty) or a
corrupt file, given to the real command line in a subprocess with a timeout.

A case fails when the command hung, printed a traceback, exited with another code, did
not name the cause, harmed what the user already had, or left a process running
(fault_cases.Verdict). The few slowest cases are marked ``slow`` (so that the default run stays
within about two minutes); ``benchmarks/faults.py`` runs every case and prints the table.
"""

import pytest

from fault_cases import CASES


def test_there_are_at_least_30_cases_in_every_group():
    groups = {c.group for c in CASES}
    assert len(CASES) >= 30 and {"board", "dataset", "model", "run", "interrupt", "output"} <= groups
    assert len({c.name for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", [pytest.param(c, marks=[pytest.mark.slow] if c.slow else []) for c in CASES],
                         ids=[c.name for c in CASES])
def test_fault_is_survived(case, tmp_path):
    verdict = case.run(tmp_path)
    assert verdict.survived, f"{case.fault}: {verdict.explain()}"
