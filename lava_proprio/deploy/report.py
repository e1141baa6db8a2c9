"""Live console output of a running graph (called from the Decision model)."""

from __future__ import annotations

import sys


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
        self.every = int(every)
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
