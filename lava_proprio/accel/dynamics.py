"""Drop-in replacements for lava-dl 0.6.0's CPU dynamics loops.

Each function has the signature of the lava-dl function it replaces
(``_li_dynamics_fwd``, ``_li_dynamics_bwd``, ``_res_dynamics_fwd``,
``_res_dynamics_bwd``), computes the same values with the numba kernels of
:mod:`lava_proprio.accel.kernels`, and hands anything outside the common case
(CUDA tensors, dtypes other than float32, unusual broadcasting or memory
layouts, tensor thresholds, non-finite resonator gradients) to the original
function, so behaviour there is lava-dl's own, errors included.

The small per-neuron set-up (scaling the states, casting the decays) and
the final decay-gradient reductions are the reference's own torch
expressions, so their rounding and summation order are unchanged.
"""

import numpy as np
import torch

from . import kernels

_P_BITS = 12  # lava-dl's fixed-point parameter scale, 1 << 12

# Stand-in for the (rows, 0) decay-gradient terms of a single time step,
# which the kernels never touch.
_EMPTY_TERMS = torch.empty(1, 0).numpy()

# The original lava-dl functions, filled in by lava_proprio.accel.enable()
# before these replacements are installed.
originals = {}


def _threshold_mode(threshold, w_scale, resets):
    """Kernel threshold arguments for a reference threshold.

    Returns ``None`` when the reference would see a type whose torch
    semantics the kernels do not reproduce.
    """
    if type(threshold) not in (int, float):
        return None
    scaled = threshold * w_scale  # the reference's ``threshold *= w_scale``
    zero = np.float32(0.0)
    if not resets(scaled):
        return kernels.THRESHOLD_NONE, zero, zero, 0
    if type(scaled) is float:
        # int64 tensor >= Python float and int64 tensor * Python float are
        # computed in float32 by torch: pass float32 (not float64) values.
        return (kernels.THRESHOLD_FLOAT, np.float32(scaled),
                np.float32(scaled - 1), 0)
    return kernels.THRESHOLD_INT, zero, zero, scaled


def _rows(shape, *tensors):
    """True if the reference would broadcast ``tensors`` to ``shape``."""
    try:
        return torch.broadcast_shapes(shape, *(t.shape for t in tensors)) \
            == shape
    except RuntimeError:
        return False


def _flat_rows(tensor, shape):
    """``tensor`` broadcast to ``shape``, flattened, contiguous."""
    return tensor.broadcast_to(shape).reshape(-1).contiguous().numpy()


def _cpu_float32(*tensors):
    return all(
        t.device.type == 'cpu' and t.dtype == torch.float32 for t in tensors
    )


def _like(tensor):
    """The reference's ``torch.zeros_like(tensor)`` without the zeros, or
    None where its layout is not plain contiguous."""
    out = torch.empty_like(tensor)
    return out if out.is_contiguous() else None


def li_dynamics_fwd(input, decay, state, threshold, w_scale,
                    dtype=torch.int32):
    """Compiled ``leaky_integrator._li_dynamics_fwd``."""
    original = originals['_li_dynamics_fwd']
    shape = input.shape[:-1]
    mode = _threshold_mode(threshold, w_scale, lambda t: t > 0)
    if (
        dtype != torch.int64 or mode is None or type(w_scale) is not int
        or input.numel() == 0
        or not _cpu_float32(input)
        or decay.device.type != 'cpu' or state.device.type != 'cpu'
        or not _rows(shape, decay, state)
    ):
        return original(input, decay, state, threshold, w_scale, dtype=dtype)
    output = _like(input)
    if output is None:
        return original(input, decay, state, threshold, w_scale, dtype=dtype)

    state_int = (state * w_scale).clone().detach().to(dtype)
    decay_int = (1 << _P_BITS) - decay.clone().detach().to(dtype)
    steps = input.shape[-1]
    kernels.li_forward(
        input.detach().contiguous().reshape(-1, steps).numpy(),
        _flat_rows(decay_int, shape), _flat_rows(state_int, shape),
        mode[0], mode[1], mode[3], w_scale,
        output.view(-1, steps).numpy(),
    )
    return output


def li_dynamics_bwd(grad_output, output, decay, decay_grad=True):
    """Compiled ``leaky_integrator._li_dynamics_bwd``; with
    ``decay_grad=False`` the decay gradient is skipped (returned as None)."""
    original = originals['_li_dynamics_bwd']
    shape = grad_output.shape[:-1]
    if (
        grad_output.numel() == 0
        or not _cpu_float32(grad_output, output, decay)
        or output.shape != grad_output.shape or not output.is_contiguous()
        or not _rows(shape, decay)
    ):
        return original(grad_output, output, decay)
    grad_input = _like(grad_output)
    if grad_input is None:
        return original(grad_output, output, decay)

    decay = 1 - decay / (1 << _P_BITS)
    steps = grad_output.shape[-1]
    with_terms = decay_grad and steps > 1
    terms = torch.empty(*shape, steps - 1 if decay_grad else 0,
                        dtype=grad_output.dtype)
    kernels.li_backward(
        grad_output.detach().contiguous().reshape(-1, steps).numpy(),
        output.detach().reshape(-1, steps).numpy(),
        _flat_rows(decay, shape),
        grad_input.view(-1, steps).numpy(),
        terms.view(-1, steps - 1).numpy() if with_terms else _EMPTY_TERMS,
        with_terms,
    )
    if not decay_grad:
        return grad_input, None
    # The reference's reduction of grad_input[..., 1:] * output[..., :-1].
    if torch.numel(decay) == 1:
        grad_decay = torch.sum(terms.flatten(), dim=0, keepdim=True)
    else:
        grad_decay = torch.sum(terms, dim=[0, -1])
        if len(grad_decay.shape) != 1:
            grad_decay = torch.sum(
                grad_decay.reshape(grad_decay.shape[0], -1), dim=1
            )
    return grad_input, grad_decay


def res_dynamics_fwd(real_input, imag_input, sin_decay, cos_decay,
                     real_state, imag_state, threshold, w_scale,
                     dtype=torch.int32):
    """Compiled ``resonator._res_dynamics_fwd`` (always int64, as there)."""
    original = originals['_res_dynamics_fwd']
    args = (real_input, imag_input, sin_decay, cos_decay,
            real_state, imag_state, threshold, w_scale)
    shape = real_input.shape[:-1]
    mode = _threshold_mode(threshold, w_scale, lambda t: t >= 0)
    if (
        mode is None or type(w_scale) is not int
        or real_input.numel() == 0
        or imag_input.shape != real_input.shape
        or not _cpu_float32(real_input, imag_input)
        or any(t.device.type != 'cpu'
               for t in (sin_decay, cos_decay, real_state, imag_state))
        or not _rows(shape, sin_decay, cos_decay, real_state, imag_state)
    ):
        return original(*args, dtype=dtype)
    real = _like(real_input)
    imag = _like(imag_input)
    if real is None or imag is None:
        return original(*args, dtype=dtype)

    dtype = torch.int64
    real_old = (real_state * w_scale).clone().detach().to(dtype)
    imag_old = (imag_state * w_scale).clone().detach().to(dtype)
    sin_int = sin_decay.clone().detach().to(dtype)
    cos_int = cos_decay.clone().detach().to(dtype)
    steps = real_input.shape[-1]
    kernels.res_forward(
        real_input.detach().contiguous().reshape(-1, steps).numpy(),
        imag_input.detach().contiguous().reshape(-1, steps).numpy(),
        _flat_rows(sin_int, shape), _flat_rows(cos_int, shape),
        _flat_rows(real_old, shape), _flat_rows(imag_old, shape),
        mode[0], mode[1], mode[2], mode[3], w_scale,
        real.view(-1, steps).numpy(), imag.view(-1, steps).numpy(),
    )
    return real, imag


def res_dynamics_bwd(grad_real, grad_imag, real, imag, sin_decay, cos_decay,
                     decay_grad=True):
    """Compiled ``resonator._res_dynamics_bwd``; with ``decay_grad=False``
    the decay gradients are skipped (returned as None)."""
    original = originals['_res_dynamics_bwd']
    args = (grad_real, grad_imag, real, imag, sin_decay, cos_decay)
    shape = grad_real.shape[:-1]
    if (
        grad_real.numel() == 0
        or not _cpu_float32(*args)
        or any(t.shape != grad_real.shape for t in (grad_imag, real, imag))
        or not (real.is_contiguous() and imag.is_contiguous())
        or not _rows(shape, sin_decay, cos_decay)
    ):
        return original(*args)
    grad_real_input = _like(grad_real)
    grad_imag_input = _like(grad_imag)
    if grad_real_input is None or grad_imag_input is None:
        return original(*args)

    cos_decay = cos_decay / (1 << _P_BITS)
    sin_decay = sin_decay / (1 << _P_BITS)
    steps = grad_real.shape[-1]
    with_terms = decay_grad and steps > 1
    terms_shape = (*shape, steps - 1 if decay_grad else 0)
    grad_sin_decay = torch.empty(terms_shape, dtype=grad_real.dtype)
    grad_cos_decay = torch.empty(terms_shape, dtype=grad_real.dtype)
    finite = kernels.res_backward(
        grad_real.detach().contiguous().reshape(-1, steps).numpy(),
        grad_imag.detach().contiguous().reshape(-1, steps).numpy(),
        real.detach().reshape(-1, steps).numpy(),
        imag.detach().reshape(-1, steps).numpy(),
        _flat_rows(sin_decay, shape), _flat_rows(cos_decay, shape),
        grad_real_input.view(-1, steps).numpy(),
        grad_imag_input.view(-1, steps).numpy(),
        grad_sin_decay.view(-1, steps - 1).numpy() if with_terms
        else _EMPTY_TERMS,
        grad_cos_decay.view(-1, steps - 1).numpy() if with_terms
        else _EMPTY_TERMS,
        with_terms,
    )
    if not finite:
        # The reference prints diagnostics and raises here; let it.
        return original(*args)
    if not decay_grad:
        return grad_real_input, grad_imag_input, None, None

    # The reference's reductions.
    if torch.numel(cos_decay) == 1:
        grad_sin_decay = torch.sum(
            grad_sin_decay.flatten(), dim=0, keepdim=True,
        )
        grad_cos_decay = torch.sum(
            grad_cos_decay.flatten(), dim=0, keepdim=True,
        )
    else:
        grad_sin_decay = torch.sum(grad_sin_decay, dim=[0, -1])
        grad_cos_decay = torch.sum(grad_cos_decay, dim=[0, -1])
        if len(grad_sin_decay.shape) != 1:
            grad_sin_decay = torch.sum(
                grad_sin_decay.reshape(grad_sin_decay.shape[0], -1), dim=1,
            )
            grad_cos_decay = torch.sum(
                grad_cos_decay.reshape(grad_cos_decay.shape[0], -1), dim=1,
            )
    return grad_real_input, grad_imag_input, grad_sin_decay, grad_cos_decay


def li_function_backward(ctx, grad_output):
    """Drop-in ``leaky_integrator._LIDynamics.backward``: the same, except
    that the decay gradient is not computed when the decay does not require
    one (lava-dl's neurons by default), as torch's own operators do."""
    from lava.lib.dl.slayer.neuron.dynamics import leaky_integrator
    if ctx.needs_input_grad[1] or leaky_integrator._LIDynamics.DEBUG:
        return originals['_LIDynamics.backward'](ctx, grad_output)
    output, decay = ctx.saved_tensors
    grad_input, _ = leaky_integrator._li_dynamics_bwd(
        grad_output, output, decay, **_decay_grad_kwarg(
            leaky_integrator._li_dynamics_bwd, li_dynamics_bwd))
    return grad_input, None, None, None, None


def res_function_backward(ctx, grad_real, grad_imag):
    """Drop-in ``resonator._ResDynamics.backward``, skipping the decay
    gradients when the decays do not require them."""
    from lava.lib.dl.slayer.neuron.dynamics import resonator
    if (ctx.needs_input_grad[2] or ctx.needs_input_grad[3]
            or resonator._ResDynamics.DEBUG):
        return originals['_ResDynamics.backward'](ctx, grad_real, grad_imag)
    real, imag, sin_decay, cos_decay = ctx.saved_tensors
    grad_real_input, grad_imag_input, _, _ = resonator._res_dynamics_bwd(
        grad_real, grad_imag, real, imag, sin_decay, cos_decay,
        **_decay_grad_kwarg(resonator._res_dynamics_bwd, res_dynamics_bwd))
    return grad_real_input, grad_imag_input, None, None, \
        None, None, None, None


def _decay_grad_kwarg(installed, ours):
    """``decay_grad=False`` if our function is the one installed."""
    return {'decay_grad': False} if installed is ours else {}
