"""Console output of a graph: live lines while it runs (called from the Decision model), the history after."""

from __future__ import annotations

import sys

import numpy as np

from lava_proprio.errors import whole_number

#: History columns that hold a class (-1: none).
_CLASS_FIELDS = ("label", "decision", "early_class")


def history_table(history, class_names=None) -> str:
    """The Decision's finished trials (``graph.results()["history"]``) as a table with named columns.

    One column per :data:`~lava_proprio.deploy.decision.HISTORY_FIELDS` entry;
    with ``class_names`` the class columns show names. ``-`` marks no class
    (no label, no output spike, no early decision) and no early step.
    """
    from lava_proprio.deploy.decision.state import HISTORY_FIELDS

    rows = np.asarray(history, dtype=np.int64).reshape(-1, len(HISTORY_FIELDS))
    names = list(class_names) if class_names is not None else None

    def cell(field, value):
        if value < 0 and (field in _CLASS_FIELDS or field == "early_step"):
            return "-"
        if names is not None and field in _CLASS_FIELDS and value < len(names):
            return names[value]
        return str(value)

    table = [list(HISTORY_FIELDS)] + [[cell(f, int(v)) for f, v in zip(HISTORY_FIELDS, row)] for row in rows]
    widths = [max(len(r[j]) for r in table) for j in range(len(HISTORY_FIELDS))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in table)


class ConsoleReporter:
    """Prints decisions while the graph runs.

    Lava runs each ProcessModel in its own OS process; this object is handed
    to the Decision's model with its parameters and prints from there (stdout
    is inherited), so the host does not have to stop the run to read Vars.

    Parameters
    ----------
    class_names : list of str
    every : int
        Print the current decision every ``every`` steps of a trial (0: never).
    label_names : list of str, optional
        Names of the labels, for file sources (running accuracy).
    stream : file, optional
        Default sys.stdout (looked up when printing).
    """

    def __init__(self, class_names, every: int = 250, label_names=None, stream=None):
        self.class_names = list(class_names)
        self.label_names = list(label_names) if label_names is not None else None
        self.every = whole_number(every, "every", minimum=0)
        self.stream = stream
        self.n_done = 0
        self.n_correct = 0
        self.n_labelled = 0

    def _name(self, k: int) -> str:
        return self.class_names[k] if 0 <= k < len(self.class_names) else "-"

    def _print(self, text: str) -> None:
        print(text, file=self.stream or sys.stdout, flush=True)

    def on_step(self, state) -> None:
        k = state.decision
        flag = " early" if state.early else ""
        self._print(f"trial {state.trial:4d}  t={state.step_in_trial:6d} ms  "
                    f"class={self._name(k):<14s} confidence={state.confidence():.2f}{flag}")

    def on_early(self, rec: dict) -> None:
        self._print(f"trial {rec['trial']:4d}  t={rec['step']:6d} ms  EARLY decision "
                    f"{self._name(rec['class'])} (margin {rec['margin']} spikes)")

    def on_end(self, rec: dict) -> None:
        self.n_done += 1
        k, label = rec["decision"], rec["label"]
        line = (f"trial {rec['trial']:4d}  done after {rec['steps']} ms: "
                f"{self._name(k)} ({rec['spikes']} output spikes)")
        if label >= 0:
            self.n_labelled += 1
            self.n_correct += int(k == label)
            names = self.label_names or self.class_names
            truth = names[label] if label < len(names) else str(label)
            line += (f"  label {truth} {'ok' if k == label else 'WRONG'}  running accuracy "
                     f"{self.n_correct}/{self.n_labelled} = {self.n_correct / self.n_labelled:.3f}")
        self._print(line)
