"""Event-driven forward pass of SLAYER's dense synapse on binary spikes.

``slayer.synapse.Dense`` applies its weight to ``NCT`` spike tensors as a
1x1x1 ``conv3d``: a dense GEMM, although only a few percent of the inputs
are spikes. When the input is exactly 0/1 and the (quantized) weight lies on
a grid fine enough that every partial sum is a float32 number, every
summation order gives the same, exact result; then :func:`dense_forward`
adds up only the weight columns of the inputs that spiked, which equals
``conv3d``'s output bit for bit. The backward pass is torch's own
``convolution_backward`` called with the very tensors and arguments that
``conv3d``'s autograd node would use, so gradients are identical too.
Anything else (other shapes, a bias, graded inputs, weights off the grid,
CUDA) runs lava-dl's original ``forward``.
"""

import math

import numba
import numpy as np
import torch

from .kernels import _jit

# The original slayer.synapse.layer.Dense.forward, set by accel.enable().
originals = {}

# Time steps accumulated per task. Long tiles make the scan over each input
# row a long contiguous read (the scan is latency bound with short ones).
_TILE = 1024
_MAX_EXACT = float(1 << 24)  # float32 represents every integer up to 2**24


@_jit
def spike_matmul(spikes, weight_t, out, tile):
    """``out[n, :, t] = sum_i weight_t[i, :] * spikes[n, i, t]`` for 0/1
    spikes, accumulating only the spikes.

    Parameters
    ----------
    spikes : float32 (batch, in, steps)
    weight_t : float32 (in, out)
        the transposed weight.
    out : float32 (batch, out, steps)
        written.
    tile : int
        time steps accumulated per parallel task.

    Returns
    -------
    bool
        False if some input is not exactly 0 or 1 (``out`` is then partial).
    """
    batch, n_in, steps = spikes.shape
    n_out = weight_t.shape[1]
    tiles = (steps + tile - 1) // tile
    bad = 0
    for job in numba.prange(batch * tiles):
        n = job // tiles
        t0 = (job % tiles) * tile
        tb = min(tile, steps - t0)
        acc = np.zeros((tile, n_out), np.float32)
        job_bad = 0
        for i in range(n_in):
            for t in range(tb):
                v = spikes[n, i, t0 + t]
                if v != 0:
                    if v != 1:
                        job_bad = 1
                    for o in range(n_out):
                        acc[t, o] += weight_t[i, o]
        for o in range(n_out):
            for t in range(tb):
                out[n, o, t0 + t] = acc[t, o]
        bad += job_bad
    return bad == 0


def exact_weight(weight):
    """True if every sum of a subset of each output's weights is a float32
    number, i.e. ``conv3d`` on 0/1 inputs is exact in any summation order.

    The weights must be integer multiples of ``2**-k`` with every output's
    sum of absolute weights at most ``2**(24 - k)``, for some ``k``.
    """
    w = weight.detach()
    bound = w.abs().sum(dim=1).max().item() if w.numel() else 0.0
    if not math.isfinite(bound):
        return False
    if bound == 0.0:
        return True
    k = math.floor(math.log2(_MAX_EXACT / bound))
    if k > 120:  # keep 2**-k and its multiples clear of subnormals
        k = 120
    scaled = w * (2.0 ** k)  # exact: a power-of-two scaling
    return bool(torch.equal(scaled, torch.round(scaled)))


class _SpikeDense(torch.autograd.Function):
    """Event-driven forward; ``conv3d``'s own backward."""

    @staticmethod
    def forward(ctx, input, weight, conv_args, reference):
        batch, _, steps = input.shape
        out = torch.empty(batch, weight.shape[0], steps, dtype=input.dtype)
        weight_t = weight.detach().reshape(weight.shape[0], -1).t()
        ok = spike_matmul(
            input.detach().contiguous().numpy(),
            weight_t.contiguous().numpy(), out.numpy(), min(_TILE, steps),
        )
        if not ok:  # graded input: lava-dl's dense product instead
            out = reference(input.detach(), weight.detach())
        ctx.conv_args = conv_args
        ctx.save_for_backward(input, weight)
        return out

    @staticmethod
    def backward(ctx, grad_output):
        input, weight = ctx.saved_tensors
        stride, padding, dilation, groups = ctx.conv_args
        batch, channels, steps = input.shape
        # What the reshape and ConvolutionBackward0 nodes of the reference
        # graph receive and do.
        grad_5d = grad_output.reshape(batch, -1, 1, 1, steps)
        input_5d = input.reshape(batch, channels, 1, 1, steps)
        grad_input, grad_weight, _ = torch.ops.aten.convolution_backward(
            grad_5d, input_5d, weight, None,
            stride, padding, dilation, False, [0] * len(stride), groups,
            [ctx.needs_input_grad[0], ctx.needs_input_grad[1], False],
        )
        if grad_input is not None:
            grad_input = grad_input.reshape(input.shape)
        return grad_input, grad_weight, None, None


def _conv(self, input, weight):
    """The reference's product, for a 3-D input."""
    old_shape = input.shape
    return torch.nn.functional.conv3d(
        input.reshape(old_shape[0], -1, 1, 1, old_shape[-1]),
        weight, self.bias,
        self.stride, self.padding, self.dilation, self.groups,
    ).reshape(old_shape[0], -1, old_shape[-1])


def _as_tuple(value):
    return tuple(value) if isinstance(value, (tuple, list)) else (value,) * 3


def dense_forward(self, input):
    """Drop-in ``slayer.synapse.layer.Dense.forward``."""
    if not (
        input.dim() == 3 and input.device.type == 'cpu'
        and input.dtype == torch.float32 and input.numel() > 0
        # another width: lava-dl's conv3d raises for it (the kernel would read past the input)
        and input.shape[1] == self.weight.shape[1]
        and self.bias is None and self.groups == 1
        and tuple(self.weight.shape[2:]) == (1, 1, 1)
        and _as_tuple(self.stride) == (1, 1, 1)
        and _as_tuple(self.padding) == (0, 0, 0)
        and _as_tuple(self.dilation) == (1, 1, 1)
        and self.weight.device.type == 'cpu'
        and self.weight.dtype == torch.float32
    ):
        return originals['Dense.forward'](self, input)
    if self._pre_hook_fx is None:
        weight = self.weight
    else:
        weight = self._pre_hook_fx(self.weight)
    if weight.dtype != torch.float32 or not exact_weight(weight):
        return _conv(self, input, weight)
    conv_args = (list(_as_tuple(self.stride)), list(_as_tuple(self.padding)),
                 list(_as_tuple(self.dilation)), self.groups)
    return _SpikeDense.apply(
        input, weight, conv_args, lambda x, w: _conv(self, x, w),
    )
