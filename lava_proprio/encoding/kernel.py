"""The compiled spindle kernel: conditioning filter + fibre dynamics + afferents.

Everything that advances a spindle by one 1 ms step lives in one function,
``_integrate``, compiled once by numba (:data:`integrate`, ``nogil``). The
streaming encoder and the Lava process model call it for one step at a time,
the batch :func:`~lava_proprio.encoding.encode` for whole trials, from a few
threads over blocks of spindles (no OpenMP: Lava forks its processes, and
GNU OpenMP does not survive a fork). The uncompiled source
(:data:`integrate_python`) is the plain-Python baseline of
``benchmarks/encoder.py``.

State layout, one row per spindle (``STATE_WIDTH`` columns)::

    0 y1     first low-pass stage of the length (L0)
    1 y2     second stage = the length the fibres see (L0)
    2 v      velocity of y2 at the last step (L0/s)
    3 f_dyn  bag1 activation (gamma_dynamic, low-passed)
    4 f_stat bag2 activation (gamma_static, low-passed)
    5..7     tension T of bag1, bag2, chain (FU)
    8..10    dT/dt of bag1, bag2, chain (FU/s)
    11..13   w_e: last point where the solver evaluated |w|^(1/a), w = sign(u)|u|^a
    14..16   r_e = sign(w_e)|w_e|^(1/a)  (bag1, bag2, chain)
    17..19   s_e = |w_e|^(1/a - 1)       (bag1, bag2, chain)

Tension update (per fibre and sub-step h): backward Euler in (T, dT/dt) with
the damping term solved exactly. With u = L' - T'/K_SR (velocity of the polar
region) the damping force is C*beta*D*sign(u)*|u|^a with D = L - L0_SR - T/K_SR
- R. Its slope in u is unbounded at u = 0, which makes explicit schemes
chatter; here u_new solves u + c*sign(u)*|u|^a = y (monotone, unique), by
Newton's method on w = sign(u)|u|^a, warm-started from the last evaluation.
"""

from __future__ import annotations

import math
import warnings

import numba
import numpy as np

from lava_proprio.encoding.params import FIBRE_COLUMNS, SpindleParams, fibre_table

STATE_WIDTH = 20
_COL = {name: i for i, name in enumerate(FIBRE_COLUMNS)}

# Column indices, as module constants so numba freezes them into the kernel.
C_FREQ, C_P, C_KSR, C_KPR, C_M = (_COL[k] for k in ("freq", "p", "k_sr", "k_pr", "m"))
C_B0, C_BG, C_FG = (_COL[k] for k in ("beta0", "beta_gamma", "force_gamma"))
C_CL, C_CS, C_R, C_A = (_COL[k] for k in ("c_l", "c_s", "r", "a"))
C_L0SR, C_L0PR, C_LNSR, C_LNPR = (_COL[k] for k in ("l0_sr", "l0_pr", "ln_sr", "ln_pr"))
C_GI, C_GII, C_X, C_LSEC = (_COL[k] for k in ("g_primary", "g_secondary", "x", "l_sec"))


def _integrate(lengths, gamma_dyn, gamma_stat, state, fib, tau1, tau2, occlusion,
               substeps, dt, alpha, out_ia, out_ii):  # pragma: no cover - compiled
    """Advance ``n`` spindles through ``T`` steps of ``dt`` seconds.

    Parameters
    ----------
    lengths : (n, T) float64
        Calibrated, clipped fascicle length per step (L0), before smoothing.
    gamma_dyn, gamma_stat : (n,) float64
        Fusimotor drives (pps).
    state : (n, STATE_WIDTH) float64
        Spindle state, updated in place.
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
    out_ia, out_ii : (n, T) float64
        Primary and secondary rates (pps) at the end of each step (written).
    """
    n = lengths.shape[0]
    n_steps = lengths.shape[1]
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
    for i in range(n):
        # Fusimotor activation targets (Eq. 1); chain follows gamma_static at once.
        gd = gamma_dyn[i]
        gs = gamma_stat[i]
        gdp = gd ** fib[0, C_P]
        gsp2 = gs ** fib[1, C_P]
        gsp3 = gs ** fib[2, C_P]
        fd_inf = gdp / (gdp + fib[0, C_FREQ] ** fib[0, C_P])
        fs_inf = gsp2 / (gsp2 + fib[1, C_FREQ] ** fib[1, C_P])
        f_chain = gsp3 / (gsp3 + fib[2, C_FREQ] ** fib[2, C_P])
        y1 = state[i, 0]
        y2 = state[i, 1]
        v_prev = state[i, 2]
        f_dyn = state[i, 3]
        f_stat = state[i, 4]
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
                f_dyn = f_dyn + (fd_inf - f_dyn) * decay1
                f_stat = f_stat + (fs_inf - f_stat) * decay2
                for k in range(3):
                    if k == 0:
                        f = f_dyn
                    elif k == 1:
                        f = f_stat
                    else:
                        f = f_chain
                    beta = fib[k, C_B0] + fib[k, C_BG] * f
                    tension = state[i, 5 + k]
                    dtension = state[i, 8 + k]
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
                        w_e = state[i, 11 + k]
                        r_e = state[i, 14 + k]
                        s_e = state[i, 17 + k]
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
                        state[i, 11 + k] = w_e
                        state[i, 14 + k] = r_e
                        state[i, 17 + k] = s_e
                        u = y - c * w
                    dtension = fib[k, C_KSR] * (vel - u)
                    state[i, 8 + k] = dtension
                    state[i, 5 + k] = tension + h * dtension
            # Afferents (Eqs. 7-8) from the tension at the end of the step.
            ap_dyn = 0.0
            ap_stat = 0.0
            ii = 0.0
            for k in range(3):
                k_sr = fib[k, C_KSR]
                sr = state[i, 5 + k] / k_sr - (fib[k, C_LNSR] - fib[k, C_L0SR])
                ap = fib[k, C_GI] * sr
                if ap < 0.0:
                    ap = 0.0
                if k == 0:
                    ap_dyn = ap
                else:
                    ap_stat += ap
                    sec = fib[k, C_GII] * (
                        fib[k, C_X] * (fib[k, C_LSEC] / fib[k, C_L0SR]) * sr
                        + (1.0 - fib[k, C_X]) * (fib[k, C_LSEC] / fib[k, C_L0PR])
                        * (y2 - state[i, 5 + k] / k_sr - fib[k, C_L0SR] - fib[k, C_LNPR]))
                    if sec > 0.0:
                        ii += sec
            if ap_dyn > ap_stat:
                ia = ap_dyn + occlusion * ap_stat
            else:
                ia = ap_stat + occlusion * ap_dyn
            out_ia[i, t] = ia
            out_ii[i, t] = ii
        state[i, 0] = y1
        state[i, 1] = y2
        state[i, 2] = v_prev
        state[i, 3] = f_dyn
        state[i, 4] = f_stat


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


def activation_targets(gamma_dyn: np.ndarray, gamma_stat: np.ndarray,
                       params: SpindleParams) -> tuple:
    """Steady-state activations (f_dyn, f_stat, f_chain) for the drives (Eq. 1)."""
    def act(g, fibre):
        gp = np.asarray(g, dtype=np.float64) ** fibre.p
        return gp / (gp + fibre.freq ** fibre.p)
    return act(gamma_dyn, params.bag1), act(gamma_stat, params.bag2), act(gamma_stat, params.chain)


def steady_state(length: np.ndarray, gamma_dyn: np.ndarray, gamma_stat: np.ndarray,
                 params: SpindleParams, out: np.ndarray | None = None) -> np.ndarray:
    """State rows of spindles held at ``length`` (L0) for ever, at rest.

    With L' = L'' = 0 and T' = 0 the damping term vanishes and Eq. 6 gives
    T = (K_PR (L - L0_SR - L0_PR) + Gamma) / (1 + K_PR/K_SR) per fibre.
    """
    length = np.asarray(length, dtype=np.float64)
    n = length.shape[0]
    state = np.empty((n, STATE_WIDTH)) if out is None else out
    f_dyn, f_stat, f_chain = activation_targets(gamma_dyn, gamma_stat, params)
    state[:, 0] = length
    state[:, 1] = length
    state[:, 2] = 0.0
    state[:, 3] = f_dyn
    state[:, 4] = f_stat
    for k, (fibre, f) in enumerate(zip(params.fibres, (f_dyn, f_stat, f_chain))):
        state[:, 5 + k] = ((fibre.k_pr * (length - fibre.l0_sr - fibre.l0_pr) + fibre.force_gamma * f)
                           / (1.0 + fibre.k_pr / fibre.k_sr))
        state[:, 8 + k] = 0.0
        state[:, 11 + k] = 0.0
        state[:, 14 + k] = 0.0
        state[:, 17 + k] = 0.0
    return state


def filter_alpha(params: SpindleParams, dt: float) -> float:
    """Smoothing factor of one low-pass stage for a step ``dt`` (1.0 = no smoothing)."""
    if params.filter_tau == 0:
        return 1.0
    return float(1.0 - np.exp(-dt / params.filter_tau))


def kernel_args(params: SpindleParams) -> tuple:
    """(fib table, tau1, tau2, occlusion, substeps) for the kernel."""
    return (fibre_table(params), float(params.bag1.tau), float(params.bag2.tau),
            float(params.occlusion), int(params.substeps))
