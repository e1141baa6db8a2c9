"""Numba kernels for SLAYER's leaky-integrator and resonator dynamics.

Every kernel works on 2-D arrays of shape ``(rows, steps)``: one row per
(batch, neuron) pair, time contiguous within a row, rows processed in
parallel (``prange``). They reproduce lava-dl 0.6.0's reference loops in
``slayer/neuron/dynamics/{leaky_integrator,resonator}.py`` operation for
operation:

* states are int64, ``right_shift_to_zero`` is ``sign(x) * (|x| >> 12)``
  with ``sign(0) = -1`` (which gives 0 anyway);
* ``(w_scale * input).to(int64)`` is a float32 product truncated toward zero;
* comparing an int64 state with a Python-float threshold happens in float32
  in torch (both sides are cast to the default dtype), so it does here;
  a Python-int threshold is compared exactly, as torch does;
* the resonator's Izhikevich reset ``spike * (thr - 1) + (1 - spike) * imag``
  is a float32 expression in torch (int64 tensor times Python float), so the
  kept imaginary state is rounded to float32 and truncated back to int64;
* ``state / w_scale`` is a float32 division of the float32-rounded state
  (a multiplication by the exact reciprocal when ``w_scale`` is a power of
  two, which gives the same bits);
* the backward recurrences are float32 multiply then add, in the reference's
  left-to-right order; no fused multiply-add (numba leaves ``fastmath`` off,
  so LLVM does not contract them).

The decay-gradient products are written out per element so that the caller
can reduce them with the very ``torch.sum`` calls of the reference.
"""

import os
import warnings

import numba
import numba.np.ufunc.parallel
import numpy as np

# numba picks GNU OpenMP for its threads by default on Linux, which kills any
# forked child that later runs a parallel kernel ("fork() called from a
# process already using GNU OpenMP"); Lava and torch's data loaders fork.
# Ask for a fork-safe layer (TBB if installed, else numba's workqueue),
# unless the user chose one or numba's threads are already running.
if ('NUMBA_THREADING_LAYER' not in os.environ
        and not numba.np.ufunc.parallel._is_initialized):
    numba.config.THREADING_LAYER = 'forksafe'

# Threshold handling of the forward kernels, mirroring the Python types the
# reference sees: no reset, a float threshold (float32 comparison) or an int
# threshold (exact int64 comparison).
THRESHOLD_NONE = 0
THRESHOLD_FLOAT = 1
THRESHOLD_INT = 2


def _jit(fn):
    """``numba.njit(parallel=True, cache=True)``, without the cache when no
    cache directory can be written (read-only installs), or when disabled by
    ``LAVA_PROPRIO_ACCEL_CACHE=0``."""
    if os.environ.get('LAVA_PROPRIO_ACCEL_CACHE', '1') != '0':
        try:
            return numba.njit(parallel=True, cache=True, nogil=True)(fn)
        except RuntimeError as err:  # no writable cache locator
            warnings.warn(f'lava_proprio.accel: numba cache unavailable '
                          f'({err}); compiling without cache.')
    return numba.njit(parallel=True, cache=False, nogil=True)(fn)


def _host_has_avx512():
    """Whether numba compiles for this machine's CPU and it has AVX-512."""
    if numba.config.CPU_NAME not in (None, 'host'):
        return False  # a chosen (e.g. portable) target: assume no wide vectors
    try:
        import llvmlite.binding as llvm
        return bool(llvm.get_host_cpu_features().get('avx512f', False))
    except Exception:  # feature query unavailable: the narrow default
        return False


# The recurrences are latency bound along time; interleaving independent rows
# keeps the core busy. The forward kernels process rows in blocks of _BLOCK
# (LLVM vectorizes the int64 arithmetic across them); the backward kernels
# interleave a few rows held in scalars, which measured faster for them. The
# resonator's forward, with two states, gains from longer blocks where AVX-512
# gives 32 vector registers (64 rows: the kernel 1.3x, a cpu-preset hybrid step
# 3-6 % faster; the same bits, since each row's arithmetic does not depend on the block).
_BLOCK = 16
_RES_BLOCK = 64 if _host_has_avx512() else _BLOCK
_INT64_MIN = np.int64(-(2 ** 63))


@numba.njit(inline='always')
def _shift_to_zero(x):
    """lava-dl's ``right_shift_to_zero(x, 12)`` on one int64, branch free:
    ``sign(x) * (|x| >> 12)`` is ``trunc(x / 4096)``, and at INT64_MIN, where
    ``|x|`` wraps around in torch, it is ``2**51``."""
    y = (x + ((x >> 63) & 4095)) >> 12
    return np.int64(2 ** 51) if x == _INT64_MIN else y


@numba.njit(inline='always')
def _descale(value, w_f, inv, pow2):
    """``float32(value) / w_scale``; multiplying by the reciprocal of a power
    of two is exact and gives the same bits as the division."""
    f = np.float32(value)
    return f * inv if pow2 else f / w_f


@_jit
def li_forward(inp, decay_int, state_int, mode, thr_f, thr_i, w_scale,
               out):
    """Leaky integrator forward.

    Parameters
    ----------
    inp : float32 (rows, steps)
        input, unscaled.
    decay_int : int64 (rows,)
        ``(1 << 12) - decay``.
    state_int : int64 (rows,)
        initial state, scaled by ``w_scale``.
    mode : int
        ``THRESHOLD_NONE``, ``THRESHOLD_FLOAT`` or ``THRESHOLD_INT``.
    thr_f : float32
        scaled threshold (float mode).
    thr_i : int64
        scaled threshold (int mode).
    w_scale : int64
        state scale.
    out : float32 (rows, steps)
        output (state / w_scale before reset), written.
    """
    rows, steps = inp.shape
    w_f = np.float32(w_scale)
    inv = np.float32(1.0) / w_f
    pow2 = w_scale > 0 and (w_scale & (w_scale - 1)) == 0
    for blk in numba.prange((rows + _BLOCK - 1) // _BLOCK):
        r0 = blk * _BLOCK
        nb = min(_BLOCK, rows - r0)
        old = np.zeros(_BLOCK, np.int64)
        decay = np.zeros(_BLOCK, np.int64)
        x = np.zeros(_BLOCK, np.float32)
        y = np.zeros(_BLOCK, np.float32)
        for j in range(nb):
            old[j] = state_int[r0 + j]
            decay[j] = decay_int[r0 + j]
        for n in range(steps):
            for j in range(nb):
                x[j] = inp[r0 + j, n]
            for j in range(_BLOCK):
                new = _shift_to_zero(old[j] * decay[j]) + np.int64(w_f * x[j])
                if mode == THRESHOLD_FLOAT:
                    old[j] = 0 if np.float32(new) >= thr_f else new
                elif mode == THRESHOLD_INT:
                    old[j] = 0 if new >= thr_i else new
                else:
                    old[j] = new
                y[j] = _descale(new, w_f, inv, pow2)
            for j in range(nb):
                out[r0 + j, n] = y[j]


@_jit
def li_backward(grad_out, output, decay, grad_in, grad_decay_terms,
                with_terms):
    """Leaky integrator backward.

    Parameters
    ----------
    grad_out, output : float32 (rows, steps)
    decay : float32 (rows,)
        ``1 - decay / (1 << 12)``.
    grad_in : float32 (rows, steps)
        input gradient, written.
    grad_decay_terms : float32 (rows, steps - 1)
        ``grad_in[:, 1:] * output[:, :-1]``, written if ``with_terms``.
    with_terms : bool
        whether the decay gradient is wanted.
    """
    rows, steps = grad_out.shape
    quads = rows // 4
    # Four rows per task, in scalars: four independent multiply-add chains.
    for task in numba.prange(quads + rows % 4):
        if task < quads:
            r = 4 * task
            d0 = decay[r]
            d1 = decay[r + 1]
            d2 = decay[r + 2]
            d3 = decay[r + 3]
            g0 = grad_out[r, steps - 1]
            g1 = grad_out[r + 1, steps - 1]
            g2 = grad_out[r + 2, steps - 1]
            g3 = grad_out[r + 3, steps - 1]
            grad_in[r, steps - 1] = g0
            grad_in[r + 1, steps - 1] = g1
            grad_in[r + 2, steps - 1] = g2
            grad_in[r + 3, steps - 1] = g3
            for n in range(steps - 2, -1, -1):
                if with_terms:
                    grad_decay_terms[r, n] = g0 * output[r, n]
                    grad_decay_terms[r + 1, n] = g1 * output[r + 1, n]
                    grad_decay_terms[r + 2, n] = g2 * output[r + 2, n]
                    grad_decay_terms[r + 3, n] = g3 * output[r + 3, n]
                g0 = d0 * g0 + grad_out[r, n]
                g1 = d1 * g1 + grad_out[r + 1, n]
                g2 = d2 * g2 + grad_out[r + 2, n]
                g3 = d3 * g3 + grad_out[r + 3, n]
                grad_in[r, n] = g0
                grad_in[r + 1, n] = g1
                grad_in[r + 2, n] = g2
                grad_in[r + 3, n] = g3
        else:
            r = 4 * quads + task - quads
            d = decay[r]
            g = grad_out[r, steps - 1]
            grad_in[r, steps - 1] = g
            for n in range(steps - 2, -1, -1):
                if with_terms:
                    grad_decay_terms[r, n] = g * output[r, n]
                g = d * g + grad_out[r, n]
                grad_in[r, n] = g


@_jit
def res_forward(real_in, imag_in, sin_int, cos_int, real_state, imag_state,
                mode, thr_f, thr_m1_f, thr_i, w_scale, real_out, imag_out):
    """Resonator (with optional Izhikevich reset) forward.

    Parameters
    ----------
    real_in, imag_in : float32 (rows, steps)
    sin_int, cos_int : int64 (rows,)
        decays, unscaled integers.
    real_state, imag_state : int64 (rows,)
        initial states scaled by ``w_scale``.
    mode : int
        ``THRESHOLD_NONE``, ``THRESHOLD_FLOAT`` or ``THRESHOLD_INT``.
    thr_f, thr_m1_f : float32
        scaled threshold and scaled threshold - 1 (float mode).
    thr_i : int64
        scaled threshold (int mode).
    w_scale : int64
    real_out, imag_out : float32 (rows, steps)
        written.
    """
    rows, steps = real_in.shape
    w_f = np.float32(w_scale)
    inv = np.float32(1.0) / w_f
    pow2 = w_scale > 0 and (w_scale & (w_scale - 1)) == 0
    reset_f = np.int64(thr_m1_f)
    for blk in numba.prange((rows + _RES_BLOCK - 1) // _RES_BLOCK):
        r0 = blk * _RES_BLOCK
        nb = min(_RES_BLOCK, rows - r0)
        s = np.zeros(_RES_BLOCK, np.int64)
        c = np.zeros(_RES_BLOCK, np.int64)
        re = np.zeros(_RES_BLOCK, np.int64)
        im = np.zeros(_RES_BLOCK, np.int64)
        xr = np.zeros(_RES_BLOCK, np.float32)
        xi = np.zeros(_RES_BLOCK, np.float32)
        yr = np.zeros(_RES_BLOCK, np.float32)
        yi = np.zeros(_RES_BLOCK, np.float32)
        for j in range(nb):
            s[j] = sin_int[r0 + j]
            c[j] = cos_int[r0 + j]
            re[j] = real_state[r0 + j]
            im[j] = imag_state[r0 + j]
        for n in range(steps):
            for j in range(nb):
                xr[j] = real_in[r0 + j, n]
                xi[j] = imag_in[r0 + j, n]
            for j in range(_RES_BLOCK):
                re_new = (_shift_to_zero(c[j] * re[j])
                          - _shift_to_zero(s[j] * im[j])
                          + np.int64(w_f * xr[j]))
                im_new = (_shift_to_zero(s[j] * re[j])
                          + _shift_to_zero(c[j] * im[j])
                          + np.int64(w_f * xi[j]))
                if mode == THRESHOLD_FLOAT:
                    spike = np.float32(im_new) >= thr_f
                    re[j] = 0 if spike else re_new
                    im[j] = reset_f if spike \
                        else np.int64(np.float32(im_new))
                elif mode == THRESHOLD_INT:
                    spike = im_new >= thr_i
                    re[j] = 0 if spike else re_new
                    im[j] = thr_i - 1 if spike else im_new
                else:
                    re[j] = re_new
                    im[j] = im_new
                yr[j] = _descale(re_new, w_f, inv, pow2)
                yi[j] = _descale(im_new, w_f, inv, pow2)
            for j in range(nb):
                real_out[r0 + j, n] = yr[j]
                imag_out[r0 + j, n] = yi[j]


@_jit
def res_backward(grad_real, grad_imag, real, imag, sin_decay, cos_decay,
                 grad_real_in, grad_imag_in, grad_sin_terms, grad_cos_terms,
                 with_terms):
    """Resonator backward.

    Parameters
    ----------
    grad_real, grad_imag, real, imag : float32 (rows, steps)
    sin_decay, cos_decay : float32 (rows,)
        decays divided by ``1 << 12``.
    grad_real_in, grad_imag_in : float32 (rows, steps)
        written.
    grad_sin_terms, grad_cos_terms : float32 (rows, steps - 1)
        per-step decay gradient terms, written if ``with_terms`` (they are
        computed, and checked for NaN, either way).
    with_terms : bool
        whether the decay gradients are wanted.

    Returns
    -------
    bool
        True if no input or output gradient is NaN or infinite and no decay
        gradient term is NaN: the reference raises in some of these cases,
        so the caller reruns it whenever this is False (the test on sums can
        only err towards False).
    """
    rows, steps = grad_real.shape
    bad = 0
    pairs = rows // 2
    # Two rows per task, in scalars (independent chains for the core).
    for task in numba.prange(pairs + rows % 2):
        r = 2 * task if task < pairs else rows - 1
        two = task < pairs
        q = r + 1 if two else r  # the second row (a repeat of r if none)
        s0 = sin_decay[r]
        c0 = cos_decay[r]
        s1 = sin_decay[q]
        c1 = cos_decay[q]
        gr0 = grad_real[r, steps - 1]
        gi0 = grad_imag[r, steps - 1]
        gr1 = grad_real[q, steps - 1]
        gi1 = grad_imag[q, steps - 1]
        grad_real_in[r, steps - 1] = gr0
        grad_imag_in[r, steps - 1] = gi0
        grad_real_in[q, steps - 1] = gr1
        grad_imag_in[q, steps - 1] = gi1
        task_bad = 0 if np.isfinite(gr0 + gi0 + gr1 + gi1) else 1
        for n in range(steps - 2, -1, -1):
            re0 = real[r, n]
            im0 = imag[r, n]
            re1 = real[q, n]
            im1 = imag[q, n]
            ts0 = (-gr0) * im0 + gi0 * re0
            tc0 = gr0 * re0 + gi0 * im0
            ts1 = (-gr1) * im1 + gi1 * re1
            tc1 = gr1 * re1 + gi1 * im1
            if with_terms:
                grad_sin_terms[r, n] = ts0
                grad_cos_terms[r, n] = tc0
                grad_sin_terms[q, n] = ts1
                grad_cos_terms[q, n] = tc1
            new_gr0 = c0 * gr0 + s0 * gi0 + grad_real[r, n]
            gi0 = (-s0) * gr0 + c0 * gi0 + grad_imag[r, n]
            gr0 = new_gr0
            new_gr1 = c1 * gr1 + s1 * gi1 + grad_real[q, n]
            gi1 = (-s1) * gr1 + c1 * gi1 + grad_imag[q, n]
            gr1 = new_gr1
            grad_real_in[r, n] = gr0
            grad_imag_in[r, n] = gi0
            grad_real_in[q, n] = gr1
            grad_imag_in[q, n] = gi1
            # NaN or inf anywhere makes these sums NaN or inf (an overflow
            # of the sum alone only costs a rerun of the reference).
            if (np.isnan(ts0 + tc0 + ts1 + tc1)
                    or not np.isfinite(gr0 + gi0 + gr1 + gi1)):
                task_bad = 1
        bad += task_bad
    return bad == 0
