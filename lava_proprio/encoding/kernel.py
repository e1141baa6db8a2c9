"""The compiled spindle kernel: conditioning filter + fibre dynamics + afferents.

Everything that advances spindles by one 1 ms step lives in one function,
``_integrate``, compiled once by numba (:data:`integrate`, ``nogil``). The
streaming encoder and the Lava process model call it for one step at a time,
the batch :func:`~lava_proprio.encoding.encode` for whole trials, from a few
threads over blocks of sensors (no OpenMP: Lava forks its processes, and
GNU OpenMP does not survive a fork). The uncompiled source
(:data:`integrate_python`) is the plain-Python baseline of
``benchmarks/encoder.py``.

One row per sensor: a sensor drives a population of ``N`` spindles (see
:mod:`lava_proprio.encoding.population`) whose fibres sit on ``D`` dynamic and
``G`` static drive levels. The length filter runs once per sensor; each of the
``U = D + 2 G`` fibre units (bag1 at each dynamic level, bag2 and chain at each
static level) is integrated once and shared by the spindles that use it (a
spindle's fibres are independent given the length; they meet only in the
afferent sums). With ``N = D = G = 1`` this is the single-spindle model.

State (:class:`KernelState`), per sensor row ``i``::

    filt[i]        y1, y2 (two low-pass stages of the length; y2 is what the
                   fibres see, L0), v (velocity of y2 at the last step, L0/s)
    act[i, :D]     bag1 activation per dynamic level (low-passed)
    act[i, D:]     bag2 activation per static level (low-passed)
    fibre[i, u]    T (FU), dT/dt (FU/s), w_e, r_e, s_e (the solver's last
                   evaluation point, below) of unit u: u < D bag1 at dynamic
                   level u; u = D + 2g bag2 and D + 2g + 1 chain at static level g

Tension update (per fibre and sub-step h): backward Euler in (T, dT/dt) with
the damping term solved exactly. With u = L' - T'/K_SR (velocity of the polar
region) the damping force is C*beta*D*sign(u)*|u|^a with D = L - L0_SR - T/K_SR
- R. Its slope in u is unbounded at u = 0, which makes explicit schemes
chatter; here u_new solves u + c*sign(u)*|u|^a = y (monotone, unique), by
Newton's method on w = sign(u)|u|^a, warm-started from the last evaluation
(w_e, r_e = sign(w_e)|w_e|^(1/a), s_e = |w_e|^(1/a - 1)).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numba
import numpy as np

from lava_proprio.encoding.params import FIBRE_COLUMNS, SpindleParams, fibre_table

#: Values per fibre unit in ``KernelState.fibre``: T, dT/dt, w_e, r_e, s_e.
FIBRE_WIDTH = 5
_COL = {name: i for i, name in enumerate(FIBRE_COLUMNS)}

# Column indices, as module constants so numba freezes them into the kernel.
C_FREQ, C_P, C_KSR, C_KPR, C_M = (_COL[k] for k in ("freq", "p", "k_sr", "k_pr", "m"))
C_B0, C_BG, C_FG = (_COL[k] for k in ("beta0", "beta_gamma", "force_gamma"))
C_CL, C_CS, C_R, C_A = (_COL[k] for k in ("c_l", "c_s", "r", "a"))
C_L0SR, C_L0PR, C_LNSR, C_LNPR = (_COL[k] for k in ("l0_sr", "l0_pr", "ln_sr", "ln_pr"))
C_GI, C_GII, C_X, C_LSEC = (_COL[k] for k in ("g_primary", "g_secondary", "x", "l_sec"))


def _integrate(lengths, gamma_dyn, gamma_stat, pairs, filt, act, fibre, fib, tau1, tau2,
               occlusion, substeps, dt, alpha, out_ia, out_ii):  # pragma: no cover - compiled
    """Advance ``n`` sensors' spindle populations through ``T`` steps of ``dt`` seconds.

    Parameters
    ----------
    lengths : (n, T) float64
        Calibrated, clipped fascicle length per sensor and step (L0), before smoothing.
    gamma_dyn : (n, D) float64
        Dynamic fusimotor drive levels (pps).
    gamma_stat : (n, G) float64
        Static fusimotor drive levels (pps).
    pairs : (N, 2) int64
        (dynamic level, static level) of each of a sensor's N spindles.
    filt, act, fibre : float64 arrays of a :class:`KernelState`
        State, updated in place.
    fib : (3, len(FIBRE_COLUMNS)) float64
        bag1, bag2, chain parameters (see ``params.FIBRE_COLUMNS``).
    tau1, tau2 : float
        Activation time constants of bag1 and bag2 (s).
    occlusion : float
        Occlusion factor S.
    substeps : int
        Sub-steps per step.
    dt : float
        Step (s).
    alpha : float
        Smoothing factor of each low-pass stage, 1 - exp(-dt/tau) (1: none).
    out_ia, out_ii : (n, N, T) float64
        Primary and secondary rates (pps) of each spindle at the end of each step (written).
    """
    n = lengths.shape[0]
    n_steps = lengths.shape[1]
    n_dyn = gamma_dyn.shape[1]
    n_stat = gamma_stat.shape[1]
    n_units = n_dyn + 2 * n_stat
    n_act = n_dyn + n_stat
    n_spindles = pairs.shape[0]
    h = dt / substeps
    decay1 = 1.0 - math.exp(-h / tau1)
    decay2 = 1.0 - math.exp(-h / tau2)
    # Per-fibre constants of the sub-step (divisions hoisted out of the loops).
    inv_ksr = np.empty(3)
    h_over_m = np.empty(3)
    inv_q = np.empty(3)
    damp_l = np.empty(3)
    damp_s = np.empty(3)
    lever0 = np.empty(3)
    rest0 = np.empty(3)
    inv_a = np.empty(3)
    for k in range(3):
        k_sr = fib[k, C_KSR]
        m = fib[k, C_M]
        q = 1.0 + h * h * (k_sr + fib[k, C_KPR]) / m
        inv_ksr[k] = 1.0 / k_sr
        h_over_m[k] = h / m
        inv_q[k] = 1.0 / q
        damp_l[k] = h * fib[k, C_CL] / (m * q)
        damp_s[k] = h * fib[k, C_CS] / (m * q)
        lever0[k] = fib[k, C_L0SR] + fib[k, C_R]
        rest0[k] = fib[k, C_L0SR] + fib[k, C_L0PR]
        inv_a[k] = 1.0 / fib[k, C_A]
    # Fibre kind (0 bag1, 1 bag2, 2 chain) and activation index of each unit.
    kind = np.empty(n_units, dtype=np.int64)
    level = np.empty(n_units, dtype=np.int64)
    for d in range(n_dyn):
        kind[d] = 0
        level[d] = d
    for g in range(n_stat):
        kind[n_dyn + 2 * g] = 1
        level[n_dyn + 2 * g] = n_dyn + g
        kind[n_dyn + 2 * g + 1] = 2
        level[n_dyn + 2 * g + 1] = g
    target = np.empty(n_act)
    decay = np.empty(n_act)
    f_chain = np.empty(n_stat)
    ap_u = np.empty(n_units)
    sec_u = np.empty(n_units)
    for i in range(n):
        # Fusimotor activation targets (Eq. 1); chain follows gamma_static at once.
        for d in range(n_dyn):
            gdp = gamma_dyn[i, d] ** fib[0, C_P]
            target[d] = gdp / (gdp + fib[0, C_FREQ] ** fib[0, C_P])
            decay[d] = decay1
        for g in range(n_stat):
            gs = gamma_stat[i, g]
            gsp2 = gs ** fib[1, C_P]
            gsp3 = gs ** fib[2, C_P]
            target[n_dyn + g] = gsp2 / (gsp2 + fib[1, C_FREQ] ** fib[1, C_P])
            decay[n_dyn + g] = decay2
            f_chain[g] = gsp3 / (gsp3 + fib[2, C_FREQ] ** fib[2, C_P])
        y1 = filt[i, 0]
        y2 = filt[i, 1]
        v_prev = filt[i, 2]
        for t in range(n_steps):
            # Causal smoothing: two first-order stages, then differences.
            x = lengths[i, t]
            l_prev = y2
            y1 = y1 + alpha * (x - y1)
            y2 = y2 + alpha * (y1 - y2)
            vel = (y2 - l_prev) / dt
            acc = (vel - v_prev) / dt
            v_prev = vel
            for j in range(1, substeps + 1):
                # Length linear within the step, so its slope is exactly vel.
                l_sub = l_prev + (y2 - l_prev) * (j / substeps)
                for a_i in range(n_act):
                    act[i, a_i] = act[i, a_i] + (target[a_i] - act[i, a_i]) * decay[a_i]
                for u_i in range(n_units):
                    k = kind[u_i]
                    if k == 2:
                        f = f_chain[level[u_i]]
                    else:
                        f = act[i, level[u_i]]
                    beta = fib[k, C_B0] + fib[k, C_BG] * f
                    tension = fibre[i, u_i, 0]
                    dtension = fibre[i, u_i, 1]
                    # Eq. 6 with the spring terms implicit in T and the
                    # damping term implicit in u (see module docstring).
                    stretch = tension * inv_ksr[k]
                    lever = l_sub - stretch - lever0[k]
                    if lever < 0.0:
                        lever = 0.0
                    f0 = (fib[k, C_KPR] * (l_sub - stretch - rest0[k])
                          + fib[k, C_M] * acc + fib[k, C_FG] * f - tension)
                    y = vel - (dtension * inv_ksr[k] + h_over_m[k] * f0) * inv_q[k]
                    if y > 0.0:
                        c = damp_l[k] * beta * lever
                    else:
                        c = damp_s[k] * beta * lever
                    # Solve u + c*sign(u)*|u|^a = y by Newton on w = sign(u)|u|^a:
                    # g(w) = sign(w)|w|^(1/a) + c*w - y is smooth and increasing
                    # (also where u changes sign). The state keeps the last point
                    # where |w|^(1/a) was evaluated (w_e, r_e = sign(w_e)|w_e|^(1/a),
                    # s_e = |w_e|^(1/a - 1)), so the first Newton step of a sub-step
                    # needs no power; a new evaluation is made only while the step
                    # is larger than 1e-2 |w| (the error after such a step is ~1e-4 |w|;
                    # the rates then agree with a full solve to 4e-5, measured 3.1e-5).
                    if c <= 0.0:
                        u = y
                    else:
                        p_k = inv_a[k]
                        w_e = fibre[i, u_i, 2]
                        r_e = fibre[i, u_i, 3]
                        s_e = fibre[i, u_i, 4]
                        for _ in range(60):
                            step = (r_e + c * w_e - y) / (p_k * s_e + c)
                            w = w_e - step
                            if abs(step) <= 1e-2 * abs(w):
                                break
                            w_e = w
                            aw = abs(w)
                            if aw > 0.0:
                                s_e = math.exp((p_k - 1.0) * math.log(aw))
                            else:
                                s_e = 0.0
                            if w >= 0.0:
                                r_e = s_e * aw
                            else:
                                r_e = -s_e * aw
                        fibre[i, u_i, 2] = w_e
                        fibre[i, u_i, 3] = r_e
                        fibre[i, u_i, 4] = s_e
                        u = y - c * w
                    dtension = fib[k, C_KSR] * (vel - u)
                    fibre[i, u_i, 1] = dtension
                    fibre[i, u_i, 0] = tension + h * dtension
            # Afferents (Eqs. 7-8) from the tension at the end of the step:
            # each unit's clipped primary part and its secondary part ...
            for u_i in range(n_units):
                k = kind[u_i]
                k_sr = fib[k, C_KSR]
                sr = fibre[i, u_i, 0] / k_sr - (fib[k, C_LNSR] - fib[k, C_L0SR])
                ap = fib[k, C_GI] * sr
                if ap < 0.0:
                    ap = 0.0
                ap_u[u_i] = ap
                if k == 0:
                    sec_u[u_i] = 0.0
                else:
                    sec_u[u_i] = fib[k, C_GII] * (
                        fib[k, C_X] * (fib[k, C_LSEC] / fib[k, C_L0SR]) * sr
                        + (1.0 - fib[k, C_X]) * (fib[k, C_LSEC] / fib[k, C_L0PR])
                        * (y2 - fibre[i, u_i, 0] / k_sr - fib[k, C_L0SR] - fib[k, C_LNPR]))
            # ... summed per spindle (bag1 at its dynamic level, bag2 + chain at its static one).
            for s_i in range(n_spindles):
                ap_dyn = ap_u[pairs[s_i, 0]]
                u2 = n_dyn + 2 * pairs[s_i, 1]
                ap_stat = 0.0
                ap_stat += ap_u[u2]
                ap_stat += ap_u[u2 + 1]
                ii = 0.0
                if sec_u[u2] > 0.0:
                    ii += sec_u[u2]
                if sec_u[u2 + 1] > 0.0:
                    ii += sec_u[u2 + 1]
                if ap_dyn > ap_stat:
                    ia = ap_dyn + occlusion * ap_stat
                else:
                    ia = ap_stat + occlusion * ap_dyn
                out_ia[i, s_i, t] = ia
                out_ii[i, s_i, t] = ii
        filt[i, 0] = y1
        filt[i, 1] = y2
        filt[i, 2] = v_prev


def _compile(fn):
    options = dict(nogil=True, error_model="numpy", fastmath=False)
    try:
        return numba.njit(cache=True, **options)(fn)
    except RuntimeError as err:  # no writable cache directory (read-only install)
        warnings.warn(f"lava_proprio.encoding: numba cache unavailable ({err}); compiling without it")
        return numba.njit(cache=False, **options)(fn)


#: The compiled kernel (releases the GIL, so blocks of spindles can run in threads).
integrate = _compile(_integrate)
#: The uncompiled source: the plain-Python baseline of benchmarks/encoder.py.
integrate_python = _integrate


def activation_targets(gamma_dynamic: np.ndarray, gamma_static: np.ndarray,
                       params: SpindleParams) -> tuple:
    """Steady-state activations (f_dyn, f_stat, f_chain) for the drives (Eq. 1)."""
    def act(g, fibre):
        gp = np.asarray(g, dtype=np.float64) ** fibre.p
        return gp / (gp + fibre.freq ** fibre.p)
    return act(gamma_dynamic, params.bag1), act(gamma_static, params.bag2), act(gamma_static, params.chain)


@dataclass
class KernelState:
    """State of ``n`` sensors' spindle populations (layout: module docstring)."""

    filt: np.ndarray   # (n, 3)
    act: np.ndarray    # (n, D + G)
    fibre: np.ndarray  # (n, D + 2 G, FIBRE_WIDTH)

    def copy(self) -> "KernelState":
        return KernelState(self.filt.copy(), self.act.copy(), self.fibre.copy())

    def __getitem__(self, rows) -> "KernelState":
        """The state of some sensor rows (views: the kernel updates them in place)."""
        return KernelState(self.filt[rows], self.act[rows], self.fibre[rows])


def steady_state(length: np.ndarray, gamma_dyn: np.ndarray, gamma_stat: np.ndarray,
                 params: SpindleParams, out: KernelState | None = None) -> KernelState:
    """State of spindles held at ``length`` (L0) for ever, at rest.

    ``gamma_dyn`` (n, D) and ``gamma_stat`` (n, G) are the drive levels of each
    sensor row (1-D arrays: one level). With L' = L'' = 0 and T' = 0 the damping
    term vanishes and Eq. 6 gives T = (K_PR (L - L0_SR - L0_PR) + Gamma) /
    (1 + K_PR/K_SR) per fibre.
    """
    length = np.asarray(length, dtype=np.float64)
    gamma_dyn = np.asarray(gamma_dyn, dtype=np.float64).reshape(length.shape[0], -1)
    gamma_stat = np.asarray(gamma_stat, dtype=np.float64).reshape(length.shape[0], -1)
    n, n_dyn = gamma_dyn.shape
    n_stat = gamma_stat.shape[1]
    if out is None:
        out = KernelState(np.empty((n, 3)), np.empty((n, n_dyn + n_stat)),
                          np.empty((n, n_dyn + 2 * n_stat, FIBRE_WIDTH)))
    f_dyn, f_stat, f_chain = activation_targets(gamma_dyn, gamma_stat, params)
    out.filt[:, 0] = length
    out.filt[:, 1] = length
    out.filt[:, 2] = 0.0
    out.act[:, :n_dyn] = f_dyn
    out.act[:, n_dyn:] = f_stat
    l_col = length[:, None]

    def tension(fibre, f):
        return (fibre.k_pr * (l_col - fibre.l0_sr - fibre.l0_pr) + fibre.force_gamma * f) \
            / (1.0 + fibre.k_pr / fibre.k_sr)

    out.fibre[:, :, 1:] = 0.0
    out.fibre[:, :n_dyn, 0] = tension(params.bag1, f_dyn)
    out.fibre[:, n_dyn::2, 0] = tension(params.bag2, f_stat)
    out.fibre[:, n_dyn + 1::2, 0] = tension(params.chain, f_chain)
    return out


def run(lengths: np.ndarray, gamma_dyn: np.ndarray, gamma_stat: np.ndarray, pairs: np.ndarray,
        state: KernelState, args: tuple, dt: float, alpha: float, out_ia: np.ndarray,
        out_ii: np.ndarray, kernel=None) -> None:
    """Call the compiled kernel (or ``kernel``) with a :class:`KernelState` and :func:`kernel_args`."""
    fib, tau1, tau2, occlusion, substeps = args
    (integrate if kernel is None else kernel)(
        lengths, gamma_dyn, gamma_stat, pairs, state.filt, state.act, state.fibre, fib, tau1, tau2,
        occlusion, substeps, dt, alpha, out_ia, out_ii)


#: (N, 2) spindle pairs of a single spindle per sensor.
SINGLE = np.zeros((1, 2), dtype=np.int64)


def filter_alpha(params: SpindleParams, dt: float) -> float:
    """Smoothing factor of one low-pass stage for a step ``dt`` (1.0 = no smoothing)."""
    if params.filter_tau == 0:
        return 1.0
    return float(1.0 - np.exp(-dt / params.filter_tau))


def kernel_args(params: SpindleParams) -> tuple:
    """(fib table, tau1, tau2, occlusion, substeps) for the kernel."""
    return (fibre_table(params), float(params.bag1.tau), float(params.bag2.tau),
            float(params.occlusion), int(params.substeps))
