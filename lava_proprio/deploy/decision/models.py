"""ProcessModel of the Decision, and the per-step runner the DecidingNetwork shares.

The counting is :class:`~lava_proprio.deploy.decision.state.DecisionState`'s,
the numpy object the batch API uses too.
"""

from __future__ import annotations

import time

import numpy as np
from lava.magma.core.decorator import implements, requires, tag
from lava.magma.core.model.py.model import PyLoihiProcessModel
from lava.magma.core.model.py.ports import PyInPort
from lava.magma.core.model.py.type import LavaPyType
from lava.magma.core.resources import CPU
from lava.magma.core.sync.protocols.loihi_protocol import LoihiProtocol

from lava_proprio.deploy.decision.process import Decision
from lava_proprio.deploy.decision.state import DecisionState
from lava_proprio.lava_types import int64_var, trial_in_port


class DecisionVars:
    """The Decision's Vars as a ProcessModel declares them (a mixin of both models that decide)."""

    status: np.ndarray = int64_var()
    history: np.ndarray = int64_var()
    history_counts: np.ndarray = int64_var()
    n_done: np.ndarray = int64_var()


class DecisionRunner:
    """The per-step work of a Decision: count, publish Vars, report, pace.

    Shared by :class:`PyDecisionModel` and :class:`PyDecidingNetworkModel`
    (``model`` is the ProcessModel whose Vars it writes).
    """

    max_lag_s = 0.05  # lateness beyond which the realtime clock restarts

    def __init__(self, p: dict):
        self.state = DecisionState(p["n_classes"], margin=p["margin"], labels=p["labels"],
                                   window=p["window"], max_trials=p["max_trials"],
                                   horizon=p.get("horizon"))
        self.reporter = p["reporter"]
        self.every = int(getattr(self.reporter, "every", 0) or 0)
        self.period = None if p["realtime_hz"] is None else 1.0 / float(p["realtime_hz"])
        self._t0 = None
        self._n = 0

    def restart_clock(self):
        """The next step starts a new 1 kHz schedule (a run ended; the host had the graph)."""
        self._t0, self._n = None, 0

    def _pace(self):
        now = time.perf_counter()
        if self._t0 is None:
            self._t0 = now
        deadline = self._t0 + (self._n + 1) * self.period
        if now < deadline:
            time.sleep(deadline - now)
        else:  # this step finished after its slot on the 1 kHz clock
            self.state.overruns += 1
            if now - deadline > self.max_lag_s:
                # a stall (or the host pausing the run): restart the clock here
                # instead of racing through the backlog
                self._t0, self._n = now, -1
        self._n += 1

    def step(self, model, spikes, trial):
        st = self.state
        events = st.update(spikes, trial)
        if events:
            hist = st.finished()
            n = len(hist[0])
            model.history[:n] = hist[0]
            model.history_counts[:n] = hist[1]
            model.n_done[0] = st.n_done
            if self.reporter is not None:
                for kind, rec in events:
                    (self.reporter.on_end if kind == "end" else self.reporter.on_early)(rec)
        if self.every and st.trial >= 0 and st.step_in_trial % self.every == 0:
            self.reporter.on_step(st)
        if self.period is not None:
            self._pace()
        model.status[:] = st.status


@implements(proc=Decision, protocol=LoihiProtocol)
@requires(CPU)
@tag("fixed_pt", "floating_pt")  # integer counts only: exact under either tag
class PyDecisionModel(DecisionVars, PyLoihiProcessModel):
    """Counts, decides, reports and (optionally) paces to the wall clock."""

    s_in: PyInPort = LavaPyType(PyInPort.VEC_DENSE, np.int32, precision=24)
    trial_in: PyInPort = trial_in_port()

    def __init__(self, proc_params):
        super().__init__(proc_params)
        self.has_trial = proc_params["trial_input"]
        self.runner = DecisionRunner(proc_params)

    @property
    def state(self) -> DecisionState:
        return self.runner.state

    def run_spk(self):
        s = self.s_in.recv()
        trial = int(self.trial_in.recv()[0]) if self.has_trial else None
        self.runner.step(self, s, trial)

    def _host(self):
        # the end of a run (lava-nc 0.10 has no public hook for it): time spent
        # paused by the host is not an overrun
        super()._host()
        self.runner.restart_clock()
