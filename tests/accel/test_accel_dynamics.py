"""The compiled dynamics equal lava-dl's reference loops bit for bit."""

import zlib

import numpy as np
import pytest
import torch

from lava_proprio import accel
from lava_proprio.accel import dynamics, kernels
from lava.lib.dl.slayer.neuron.dynamics import leaky_integrator, resonator
from lava.lib.dl.slayer.utils.int_utils import right_shift_to_zero


@pytest.fixture(scope='module', autouse=True)
def kernels_on():
    accel.enable()
    yield
    accel.disable()


def ref(name):
    return dynamics.originals[name]


# (batch, neurons..., steps): batch 1, a single neuron, one time step, odd
# sizes, and a 5-D NCHWT input.
SHAPES = [(1, 1, 1), (1, 1, 9), (3, 1, 1), (1, 5, 1), (2, 7, 33),
          (5, 13, 64), (2, 3, 2, 2, 11)]


def _seed(*params):
    """A seed that is the same in every run (``hash`` of str is not)."""
    return zlib.crc32(repr(params).encode())


def _decay(kind, shape, gen):
    """A quantized decay: shared, or one per channel."""
    if kind == 'shared' or len(shape) > 3:  # per-channel needs NCT
        return torch.randint(0, 4097, (1,), generator=gen).float()
    return torch.randint(0, 4097, (shape[1],), generator=gen).float()


@pytest.mark.parametrize('shape', SHAPES)
@pytest.mark.parametrize('decay_kind', ['shared', 'per_neuron'])
@pytest.mark.parametrize('threshold', [None, 0.37, 1.25 + 0.01 / 4096, 1])
@pytest.mark.parametrize('w_scale', [4096, 64, 3])
def test_leaky_integrator_forward_backward_equal_reference(
        shape, decay_kind, threshold, w_scale):
    gen = torch.Generator().manual_seed(_seed(shape, decay_kind, threshold,
                                              w_scale))
    x = torch.randn(shape, generator=gen) * 0.6 * max(1.0, threshold or 1.0)
    decay = _decay(decay_kind, shape, gen)
    state = torch.randn(shape[:-1], generator=gen) * 0.5
    thr = -1 if threshold is None else threshold
    expected = ref('_li_dynamics_fwd')(x, decay, state, thr, w_scale,
                                       dtype=torch.int64)
    got = dynamics.li_dynamics_fwd(x, decay, state, thr, w_scale,
                                   dtype=torch.int64)
    assert torch.equal(got, expected)
    if threshold is not None and x.numel() > 50:
        # the reset path was exercised: some state crossed the threshold
        assert (expected >= threshold).any()

    grad = torch.randn(shape, generator=gen)
    exp_in, exp_decay = ref('_li_dynamics_bwd')(grad, expected, decay)
    got_in, got_decay = dynamics.li_dynamics_bwd(grad, got, decay)
    assert torch.equal(got_in, exp_in)
    assert torch.equal(got_decay, exp_decay)
    assert got_decay.shape == exp_decay.shape


def test_leaky_integrator_large_states_round_like_torch():
    """Beyond 2**24 the float32 comparison and output rounding matter."""
    gen = torch.Generator().manual_seed(1)
    x = torch.randn(3, 11, 200, generator=gen) * 3000.0
    decay = torch.tensor([100.0])
    state = torch.zeros(3, 11)
    for thr in (-1, 40000.3, 40000):
        expected = ref('_li_dynamics_fwd')(x, decay, state, thr, 4096,
                                           dtype=torch.int64)
        assert expected.abs().max() * 4096 > 2 ** 24
        assert torch.equal(
            dynamics.li_dynamics_fwd(x, decay, state, thr, 4096,
                                     dtype=torch.int64), expected)


@pytest.mark.parametrize('shape', SHAPES)
@pytest.mark.parametrize('decay_kind', ['shared', 'per_neuron'])
@pytest.mark.parametrize('threshold', [None, 1.0, 0.3, 2])
@pytest.mark.parametrize('w_scale', [4096, 5])
def test_resonator_forward_backward_equal_reference(
        shape, decay_kind, threshold, w_scale):
    gen = torch.Generator().manual_seed(_seed(shape, decay_kind, threshold,
                                              w_scale, 'resonator'))
    amplitude = 0.5 * max(1.0, threshold or 1.0)
    real_in = torch.randn(shape, generator=gen) * amplitude
    imag_in = torch.randn(shape, generator=gen) * amplitude
    n = 1 if decay_kind == 'shared' or len(shape) > 3 else shape[1]
    angle = torch.rand(n, generator=gen) * 1.5 + 0.05
    gain = 4095 * (1 - 0.2 * torch.rand(n, generator=gen))
    sin_decay = torch.round(gain * torch.sin(angle))
    cos_decay = torch.round(gain * torch.cos(angle))
    real_state = torch.randn(shape[:-1], generator=gen) * 0.3
    imag_state = torch.randn(shape[:-1], generator=gen) * 0.3
    thr = -1 if threshold is None else threshold
    args = (real_in, imag_in, sin_decay, cos_decay, real_state, imag_state,
            thr, w_scale)
    exp_re, exp_im = ref('_res_dynamics_fwd')(*args, dtype=torch.int64)
    got_re, got_im = dynamics.res_dynamics_fwd(*args, dtype=torch.int64)
    assert torch.equal(got_re, exp_re)
    assert torch.equal(got_im, exp_im)
    if threshold is not None and real_in.numel() > 50:
        assert (exp_im >= threshold).any()  # Izhikevich resets happened

    grad_re = torch.randn(shape, generator=gen)
    grad_im = torch.randn(shape, generator=gen)
    expected = ref('_res_dynamics_bwd')(grad_re, grad_im, exp_re, exp_im,
                                        sin_decay, cos_decay)
    got = dynamics.res_dynamics_bwd(grad_re, grad_im, got_re, got_im,
                                    sin_decay, cos_decay)
    for g, e in zip(got, expected):
        assert g.shape == e.shape
        assert torch.equal(g, e)


def test_resonator_large_states_round_like_torch():
    """The kept imaginary state is rounded through float32 by the
    reference's reset expression; large states expose it."""
    gen = torch.Generator().manual_seed(3)
    real_in = torch.randn(2, 9, 300, generator=gen) * 4000.0
    imag_in = torch.randn(2, 9, 300, generator=gen) * 4000.0
    sin_decay, cos_decay = torch.tensor([1000.0]), torch.tensor([3900.0])
    zeros = torch.zeros(2, 9)
    args = (real_in, imag_in, sin_decay, cos_decay, zeros, zeros,
            1.0e5, 4096)
    exp_re, exp_im = ref('_res_dynamics_fwd')(*args)
    assert exp_im.abs().max() * 4096 > 2 ** 24
    got_re, got_im = dynamics.res_dynamics_fwd(*args)
    assert torch.equal(got_re, exp_re) and torch.equal(got_im, exp_im)


def test_resonator_backward_with_nan_raises_like_reference(capsys):
    real = torch.randn(2, 3, 10)
    imag = torch.randn(2, 3, 10)
    grad = torch.randn(2, 3, 10)
    grad[1, 2, 4] = float('nan')
    decay = torch.tensor([1000.0])
    with pytest.raises(Exception, match='Stopping here'):
        ref('_res_dynamics_bwd')(grad, grad.clone(), real, imag, decay,
                                 decay)
    with pytest.raises(Exception, match='Stopping here'):
        dynamics.res_dynamics_bwd(grad, grad.clone(), real, imag, decay,
                                  decay)


def test_expanded_and_noncontiguous_gradients():
    """Gradients as autograd hands them over (expanded from a sum) and
    non-contiguous inputs give the reference's values."""
    x = torch.randn(4, 6, 40).transpose(0, 1).contiguous().transpose(0, 1)
    assert not x.is_contiguous()
    decay = torch.tensor([700.0])
    state = torch.zeros(4, 6)
    exp = ref('_li_dynamics_fwd')(x, decay, state, 0.5, 64,
                                  dtype=torch.int64)
    got = dynamics.li_dynamics_fwd(x, decay, state, 0.5, 64,
                                   dtype=torch.int64)
    assert torch.equal(got, exp)
    grad = torch.ones(()).expand(4, 6, 40)
    for a, b in zip(dynamics.li_dynamics_bwd(grad, got, decay),
                    ref('_li_dynamics_bwd')(grad, exp, decay)):
        assert torch.equal(a, b)


def test_shift_to_zero_matches_torch_on_edge_values():
    values = torch.tensor(
        [-2 ** 63, -2 ** 63 + 1, -2 ** 40 - 5, -4097, -4096, -4095, -1, 0,
         1, 4095, 4096, 4097, 2 ** 40 + 5, 2 ** 63 - 1], dtype=torch.int64)
    expected = right_shift_to_zero(values, 12)
    got = [kernels._shift_to_zero(np.int64(v)) for v in values.tolist()]
    assert got == expected.tolist()


@pytest.mark.parametrize('threshold', [None, 1.25])
def test_autograd_functions_dispatch_to_kernels(threshold, monkeypatch):
    """lava-dl's dynamics() calls reach the kernels, and the values through
    autograd (input and decay gradients) equal the reference's."""
    calls = []
    original = kernels.li_forward

    def counting(*args):
        calls.append(1)
        return original(*args)

    x = torch.randn(3, 8, 50, requires_grad=True)
    decay = torch.tensor([1024.0], requires_grad=True)

    def run():
        x.grad = decay.grad = None
        out = leaky_integrator.dynamics(x, decay, torch.zeros(1), 4096,
                                        threshold)
        (out * torch.linspace(-1, 1, 50)).sum().backward()
        return out.detach(), x.grad.clone(), decay.grad.clone()

    with accel.disabled():
        expected = run()
    monkeypatch.setattr(kernels, 'li_forward', counting)
    got = run()
    assert calls, 'the compiled kernel was not used'
    for g, e in zip(got, expected):
        assert torch.equal(g, e)


def test_resonator_autograd_with_decay_gradients():
    re = torch.randn(2, 10, 60, requires_grad=True)
    im = torch.randn(2, 10, 60, requires_grad=True)
    sin_decay = torch.full((10,), 600.0, requires_grad=True)
    cos_decay = torch.full((10,), 3900.0, requires_grad=True)

    def run():
        for t in (re, im, sin_decay, cos_decay):
            t.grad = None
        real, imag = resonator.dynamics(re, im, sin_decay, cos_decay,
                                        torch.zeros(1), torch.zeros(1), 64,
                                        1.0)
        (real.sum() * 0.5 + (imag * imag).sum()).backward()
        return [real.detach(), imag.detach()] + [
            t.grad.clone() for t in (re, im, sin_decay, cos_decay)]

    with accel.disabled():
        expected = run()
    got = run()
    for g, e in zip(got, expected):
        assert torch.equal(g, e)


def test_threshold_compares_in_float32_like_torch():
    """A state equal to float32(threshold) where the threshold was rounded
    down: torch's float32 comparison spikes, a float64 one would not."""
    threshold = float(2 ** 24 + 1)  # float32 rounds it down to 2**24
    x = torch.zeros(1, 2, 4)
    x[0, :, 0] = float(2 ** 24)
    decay = torch.tensor([0.0])
    zeros = torch.zeros(1, 2)
    expected = ref('_li_dynamics_fwd')(x, decay, zeros, threshold, 1,
                                       dtype=torch.int64)
    assert expected[0, 0, 1] == 0  # reset after the spike at step 0
    assert torch.equal(dynamics.li_dynamics_fwd(
        x, decay, zeros, threshold, 1, dtype=torch.int64), expected)
    sin_decay, cos_decay = torch.tensor([0.0]), torch.tensor([4096.0])
    args = (zeros[..., None] + torch.zeros(1, 2, 4), x, sin_decay, cos_decay,
            zeros, zeros, threshold, 1)
    exp_re, exp_im = ref('_res_dynamics_fwd')(*args)
    got_re, got_im = dynamics.res_dynamics_fwd(*args)
    assert exp_im[0, 0, 1] == 2 ** 24  # reset to float32(thr - 1)
    assert torch.equal(got_re, exp_re) and torch.equal(got_im, exp_im)
