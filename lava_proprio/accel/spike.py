"""Fused CPU passes for SLAYER's spike function and time shift.

``slayer.spike.Spike`` and ``slayer.utils.time.shift`` are vectorized torch,
but on ``NCT`` tensors of a few hundred megabytes each of their elementwise
steps is a separate pass over memory and a fresh allocation (the surrogate
gradient alone takes seven). These replacements do the same float32
operations in fewer passes:

* ``Spike.forward``: ``(voltage >= threshold)`` as float32, in one pass;
* ``Spike.backward``: ``scale_rho / 2 / tau_rho * exp(-|v - th| / tau_rho)
  * grad`` with the exponential still computed by torch (in place), so that
  its rounding is torch's own, and the rest fused around it;
* ``_shift_group``: the one-step axonal delay without zero-filling the
  output twice.

Graded spikes, other dtypes, CUDA tensors and unusual layouts go to
lava-dl's original code.
"""

import numba
import numpy as np
import torch

from .kernels import _jit

# Originals, set by accel.enable(): 'Spike.forward', 'Spike.backward',
# '_shift_group'.
originals = {}

_CHUNK = 1 << 16  # elements per parallel task of the flat kernels
# Each task loops over slices of its chunk: LLVM vectorizes that loop, not one
# indexed over range(c * _CHUNK, min(size, ...)) (seven times slower).


@_jit
def heaviside(voltage, threshold, out):
    """``out = float32(voltage >= threshold)`` (1-D, float32 threshold)."""
    size = voltage.shape[0]
    for c in numba.prange((size + _CHUNK - 1) // _CHUNK):
        lo = c * _CHUNK
        v = voltage[lo:min(size, lo + _CHUNK)]
        o = out[lo:lo + v.shape[0]]
        for k in range(v.shape[0]):
            o[k] = np.float32(v[k] >= threshold)


@_jit
def surrogate_exponent(voltage, threshold, tau, out):
    """``out = -|voltage - threshold| / tau`` (1-D, float32)."""
    size = voltage.shape[0]
    for c in numba.prange((size + _CHUNK - 1) // _CHUNK):
        lo = c * _CHUNK
        v = voltage[lo:min(size, lo + _CHUNK)]
        o = out[lo:lo + v.shape[0]]
        for k in range(v.shape[0]):
            o[k] = -abs(v[k] - threshold) / tau


@_jit
def scale_by(values, scale, grad):
    """``values = scale * values * grad`` in place (1-D, float32)."""
    size = values.shape[0]
    for c in numba.prange((size + _CHUNK - 1) // _CHUNK):
        lo = c * _CHUNK
        v = values[lo:min(size, lo + _CHUNK)]
        g = grad[lo:lo + v.shape[0]]
        for k in range(v.shape[0]):
            v[k] = scale * v[k] * g[k]


def _plain(tensor):
    return (tensor.device.type == 'cpu' and tensor.dtype == torch.float32
            and tensor.is_contiguous())


def spike_forward(ctx, voltage, threshold, tau_rho, scale_rho,
                  graded_spike, voltage_last, scale):
    """Drop-in ``slayer.spike.spike.Spike.forward``."""
    if (graded_spike is True or type(threshold) not in (int, float)
            or not _plain(voltage) or voltage.numel() == 0):
        return originals['Spike.forward'](
            ctx, voltage, threshold, tau_rho, scale_rho, graded_spike,
            voltage_last, scale,
        )
    device = voltage.device
    dtype = voltage.dtype
    spikes = torch.empty_like(voltage)
    # float32 tensor >= Python number compares in float32.
    heaviside(voltage.detach().view(-1).numpy(), np.float32(threshold),
              spikes.view(-1).numpy())
    # The rest as in the original forward.
    threshold = torch.tensor(threshold, device=device, dtype=dtype)
    ctx.save_for_backward(
        voltage,
        torch.autograd.Variable(threshold, requires_grad=False),
        torch.autograd.Variable(
            torch.tensor(tau_rho, device=device, dtype=dtype),
            requires_grad=False
        ),
        torch.autograd.Variable(
            torch.tensor(scale_rho, device=device, dtype=dtype),
            requires_grad=False
        ),
        torch.autograd.Variable(
            torch.tensor(0, device=device, dtype=dtype),
            requires_grad=False
        ),
    )
    return spikes


def spike_backward(ctx, grad_spikes):
    """Drop-in ``slayer.spike.spike.Spike.backward``."""
    voltage, threshold, tau_rho, scale_rho, graded_spike = ctx.saved_tensors
    grad = grad_spikes
    if grad is not None and not grad.is_contiguous() \
            and grad.shape == voltage.shape and all(
                s == 0 for s in grad.stride()):
        grad = grad.contiguous()  # an expanded scalar, as from .sum()
    if (
        graded_spike > 0.5 or grad is None or not _plain(voltage)
        or not _plain(grad) or grad.shape != voltage.shape
        or voltage.numel() == 0
        or any(t.numel() != 1 or t.dtype != torch.float32
               for t in (threshold, tau_rho, scale_rho))
    ):
        from lava.lib.dl.slayer.spike import spike as spike_module
        return (
            spike_module._spike_backward(
                voltage, threshold, tau_rho, scale_rho, graded_spike > 0.5
            ) * grad_spikes,
            None, None, None, None, None, None
        )
    out = torch.empty_like(voltage)
    flat = out.view(-1)
    surrogate_exponent(voltage.detach().view(-1).numpy(),
                       np.float32(threshold.item()), np.float32(tau_rho.item()),
                       flat.numpy())
    torch.exp_(flat)  # torch's own exp, so its rounding is the reference's
    scale = (scale_rho / 2 / tau_rho).item()  # the reference's 0-dim ops
    scale_by(flat.numpy(), np.float32(scale), grad.detach().view(-1).numpy())
    return out, None, None, None, None, None, None


def shift_group(input, shift_val, sampling_time=1):
    """Drop-in ``slayer.utils.time.shift._shift_group``: the same slices
    copied, the rest zeroed, each element written once."""
    if len(input.shape) <= 1:
        return originals['_shift_group'](input, shift_val, sampling_time)
    if hasattr(shift_val, 'grad'):
        shift_val = shift_val.item()
    shift_blocks = int(shift_val / sampling_time)
    out_shape = input.shape
    input = input.reshape(-1, input.shape[-1])
    if shift_blocks == 0:
        return input.reshape(out_shape)
    output = torch.empty_like(input)
    if shift_blocks > 0:
        output[..., :shift_blocks] = 0
        output[..., shift_blocks:] = input[..., :-shift_blocks]
    else:
        output[..., shift_blocks:] = 0
        output[..., :shift_blocks] = input[..., -shift_blocks:]
    return output.reshape(out_shape)
