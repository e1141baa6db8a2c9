"""``SpindleEncoder``: the spindle encoder as a Lava Process (ports and Vars).

Its process model (:mod:`lava_proprio.encoding.models`) runs the same
:class:`~lava_proprio.encoding.stream.SpindleStream` as the batch encoder.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from lava.magma.core.process.ports.ports import InPort, OutPort
from lava.magma.core.process.variable import Var

from lava_proprio.encoding.conditioning import check_calibration
from lava_proprio.encoding.params import SpindleParams
from lava_proprio.encoding.population import Population
from lava_proprio.encoding.stream import check_index, check_gamma
from lava_proprio.lava_types import CheckedProcess
from lava_proprio.time_cells import TimeCells


class SpindleEncoder(CheckedProcess):
    """Muscle-spindle encoder for ``C`` sensors x ``N`` spindles, one 1 ms step per time step.

    Parameters
    ----------
    calibration : array (C, 2)
        (min, max) reading per channel, mapped onto [0.95, 1.08] L0 (a stream
        cannot look ahead, so it must be given; use the dataset's).
    gamma_dynamic, gamma_static : float or array (C,)
        Fusimotor drives (pps).
    seed : int
        Base seed: trial ``k`` draws from ``trial_rng(seed, k)``, as in
        :func:`~lava_proprio.encoding.encode`.
    trial : int
        Trial index used while ``trial_in`` is not connected (the encoder
        then starts at the first step in the steady state of the first
        reading and plays one trial, like ``encode(..., trial_offset=trial)``).
    params : SpindleParams, optional
        Model parameters.
    afferents_per_sensor : int
        Spindles per sensor, N (population coding), as in ``encode``.
    gamma_spread : float or (float, float)
        Half-width (pps) of the population's drive grid, as in ``encode``.
    time_cells : TimeCells or dict, optional
        Elapsed-time afferents (:mod:`lava_proprio.time_cells`) appended after
        the spindle channels, counted from each trial's first step: what a
        network trained with ``time_cells`` reads (its exported file records
        them).
    clock_window : int, optional
        With ``trial_in`` unconnected (a live stream), restart the time cells
        every ``clock_window`` steps, the Decision's window; default never.

    Ports
    -----
    a_in : InPort (C,)
        Readings on the 1 ms grid (e.g. ``FileSource.s_out``).
    trial_in : InPort (1,), optional
        Index of the trial being played, -1 between trials. When it changes
        the encoder restarts from the steady state of the current reading and
        re-seeds for (seed, index); while it is -1 no spikes are sent.
    s_out : OutPort (2CN + K,)
        Spikes (bool): ``2 * (c * N + j)`` = Ia of spindle ``j`` of sensor ``c``,
        the next channel its II (N = 1: ``2c`` Ia, ``2c + 1`` II); then the
        K time cells, if any.

    Vars
    ----
    calibration (C, 2), gamma_dynamic (C,), gamma_static (C,), seed (1,),
    trial (1,) (the trial being encoded, -1 when none), clipped (C,) (clipped
    steps per channel in the current trial).
    """

    def __init__(self, *, calibration, gamma_dynamic=70.0, gamma_static=70.0, seed: int = 0,
                 trial: int = 0, params: Optional[SpindleParams] = None,
                 afferents_per_sensor: int = 1, gamma_spread=0.0,
                 time_cells=None, clock_window: Optional[int] = None,
                 name: Optional[str] = None) -> None:
        cal = np.asarray(calibration, dtype=np.float64)
        n_ch = cal.shape[0] if cal.ndim == 2 else -1
        cal = check_calibration(cal, n_ch)
        gd = check_gamma(gamma_dynamic, n_ch, "gamma_dynamic")
        gs = check_gamma(gamma_static, n_ch, "gamma_static")
        seed = check_index(seed, "seed")
        trial = check_index(trial, "trial")
        params = SpindleParams() if params is None else params
        if not isinstance(params, SpindleParams):
            raise ValueError(f"params must be a SpindleParams, got {type(params).__name__}")
        population = Population(afferents_per_sensor, gamma_spread)
        population.drive_levels(gd, gs)  # a spread that makes a drive negative: error now
        clock = TimeCells.from_dict(time_cells) if isinstance(time_cells, dict) else time_cells
        if clock is not None and not isinstance(clock, TimeCells):
            raise ValueError(f"time_cells must be a TimeCells or its dict, got {type(time_cells).__name__}")
        if clock_window is not None:
            clock_window = check_index(clock_window, "clock_window")
        super().__init__(n_channels=n_ch, params=params.to_dict(), name=name,
                         afferents_per_sensor=population.n, gamma_spread=population.gamma_spread,
                         time_cells=None if clock is None else clock.to_dict(), clock_window=clock_window)
        self.n_channels = n_ch
        self.population = population
        self.time_cells = clock
        self.n_outputs = population.n_outputs(n_ch) + (0 if clock is None else clock.n_cells)
        self.a_in = InPort(shape=(n_ch,))
        self.trial_in = InPort(shape=(1,))
        self.s_out = OutPort(shape=(self.n_outputs,))
        self.calibration = Var(shape=(n_ch, 2), init=cal)
        self.gamma_dynamic = Var(shape=(n_ch,), init=gd)
        self.gamma_static = Var(shape=(n_ch,), init=gs)
        self.seed = Var(shape=(1,), init=np.array([seed]))
        self.trial = Var(shape=(1,), init=np.array([trial]))
        self.clipped = Var(shape=(n_ch,), init=np.zeros(n_ch, dtype=np.int64))
