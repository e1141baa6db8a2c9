"""SLAYER blocks, spike functions and synapses with the kernels equal
lava-dl's own CPU path, and training with them ends on identical weights."""

import copy
import importlib.util
import os
import subprocess
import sys
import warnings

import pytest
import torch

import lava.lib.dl.slayer as slayer
from lava.lib.dl.slayer.neuron.dynamics import leaky_integrator, resonator
from lava.lib.dl.slayer.spike import spike as spike_module
from lava.lib.dl.slayer.synapse import layer as synapse_layer
import importlib
shift_module = importlib.import_module("lava.lib.dl.slayer.utils.time.shift")

from lava_proprio import accel
from lava_proprio.accel import kernels, spike, synapse

RF_IZ = {'threshold': 1.0, 'period': 10, 'decay': 0.02}
CUBA = {'threshold': 1.25, 'current_decay': 0.25, 'voltage_decay': 0.03}


@pytest.fixture(autouse=True)
def kernels_on():
    accel.enable()
    yield
    accel.disable()


def spikes(shape, rate=0.08, seed=0):
    gen = torch.Generator().manual_seed(seed)
    return (torch.rand(shape, generator=gen) < rate).float()


def forward_backward(net, x):
    """Output, loss-weighted backward, and every parameter gradient."""
    net.zero_grad(set_to_none=True)
    out = net(x)
    weights = torch.linspace(-1.0, 1.0, out.shape[-1])
    (out * weights).sum().backward()
    return [out.detach()] + [p.grad.clone() for p in net.parameters()
                             if p.grad is not None]


def assert_same_with_and_without(net, x):
    with accel.disabled():
        expected = forward_backward(net, x)
    got = forward_backward(net, x)
    assert len(got) == len(expected)
    for g, e in zip(got, expected):
        assert torch.equal(g, e)
    return got


def _patch_points() -> dict:
    """The lava-dl objects accel replaces, as they are now."""
    return {
        'fwd': leaky_integrator._li_dynamics_fwd,
        'bwd': leaky_integrator._li_dynamics_bwd,
        'rfwd': resonator._res_dynamics_fwd,
        'rbwd': resonator._res_dynamics_bwd,
        'dense': synapse_layer.Dense.__dict__['forward'],
        'sfwd': spike_module.Spike.__dict__['forward'],
        'sbwd': spike_module.Spike.__dict__['backward'],
        'shift': shift_module._shift_group,
    }


def test_enable_disable_restore_originals_exactly():
    accel.disable()
    before = _patch_points()
    assert not accel.is_enabled()
    assert accel.enable() and accel.enable()  # idempotent
    assert accel.is_enabled()
    assert leaky_integrator._li_dynamics_fwd is not before['fwd']
    assert resonator._res_dynamics_bwd is not before['rbwd']
    assert synapse_layer.Dense.__dict__['forward'] is not before['dense']
    with accel.disabled():
        assert not accel.is_enabled()
        assert leaky_integrator._li_dynamics_fwd is before['fwd']
    assert accel.is_enabled()
    accel.disable()
    accel.disable()
    after = _patch_points()
    assert all(after[k] is before[k] for k in before)


def test_environment_variable_keeps_it_off(monkeypatch):
    accel.disable()
    monkeypatch.setenv('LAVA_PROPRIO_ACCEL', '0')
    assert accel.enable() is False
    assert not accel.is_enabled()
    assert leaky_integrator._li_dynamics_fwd is \
        accel.dynamics.originals['_li_dynamics_fwd']


def test_uncacheable_function_compiles_without_cache(monkeypatch):
    monkeypatch.delenv('LAVA_PROPRIO_ACCEL_CACHE', raising=False)
    namespace = {}
    exec(compile('def double(x):\n    return 2 * x\n',
                 '<no file to cache next to>', 'exec'), namespace)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        fn = kernels._jit(namespace['double'])
        assert fn(21) == 42
    assert any('cache unavailable' in str(w.message) for w in caught)


def test_cuba_dense_block_equal_reference():
    torch.manual_seed(0)
    block = slayer.block.cuba.Dense(CUBA, 23, 17)
    assert_same_with_and_without(block, spikes((3, 23, 150)))


def test_rf_iz_dense_block_equal_reference():
    torch.manual_seed(1)
    block = slayer.block.rf_iz.Dense(RF_IZ, 5, 19)
    got = assert_same_with_and_without(block, spikes((2, 5, 200), 0.2))
    assert got[0].sum() > 0  # it spiked


def test_learnable_per_neuron_decays_equal_reference():
    """Neuron parameters with gradients (decay gradients reach the
    optimizer) and per-neuron decays, over two batches."""
    torch.manual_seed(2)
    net = torch.nn.Sequential(
        slayer.block.rf_iz.Dense(
            dict(RF_IZ, shared_param=False, requires_grad=True), 4, 9),
        slayer.block.cuba.Dense(
            dict(CUBA, shared_param=False, requires_grad=True), 9, 6),
    )
    x = spikes((2, 4, 120), 0.3, seed=5)
    net(x)  # initialises the per-neuron parameters
    reference = copy.deepcopy(net)
    with accel.disabled():
        expected = [forward_backward(reference, x) for _ in range(2)]
    got = [forward_backward(net, x) for _ in range(2)]
    for g_run, e_run in zip(got, expected):
        assert len(g_run) == len(e_run) == 8  # output + 7 parameters
        for g, e in zip(g_run, e_run):
            assert torch.equal(g, e)


@pytest.mark.parametrize('kind', ['cuba', 'rf_iz'])
def test_neurons_with_persistent_state_equal_reference(kind):
    """Neuron level (lava-dl's blocks reject persistent state in backward
    on this torch version): states carried over three calls."""
    torch.manual_seed(6)
    if kind == 'cuba':
        neuron = slayer.neuron.cuba.Neuron(**CUBA, persistent_state=True)
        inputs = [torch.randn(2, 7, 40) for _ in range(3)]
    else:
        neuron = slayer.neuron.rf_iz.Neuron(**RF_IZ, persistent_state=True)
        inputs = [(torch.randn(2, 7, 40), torch.randn(2, 7, 40))
                  for _ in range(3)]
    twin = copy.deepcopy(neuron)
    with accel.disabled():
        expected = [twin(x) for x in inputs]
    got = [neuron(x) for x in inputs]
    for g, e in zip(got, expected):
        assert torch.equal(g, e)
    assert sum(e.sum() for e in expected) > 0


def test_graded_input_takes_dense_path_and_matches():
    """Non-binary input to a synapse: the event-driven path must not be
    used, and the result still equals lava-dl's."""
    torch.manual_seed(3)
    dense = slayer.synapse.Dense(12, 7, weight_scale=2)
    dense.pre_hook_fx = lambda w: torch.round(w * 64) / 64
    x = torch.rand(2, 12, 30, requires_grad=True)
    with accel.disabled():
        expected = dense(x)
        expected.sum().backward()
    grad_x, grad_w = x.grad.clone(), dense.weight.grad.clone()
    x.grad = dense.weight.grad = None
    got = dense(x)
    got.sum().backward()
    assert torch.equal(got, expected)
    assert torch.equal(x.grad, grad_x)
    assert torch.equal(dense.weight.grad, grad_w)


@pytest.mark.parametrize('steps', [1, 70, 2100])  # 2100: several time tiles
def test_binary_input_event_driven_forward_and_conv_backward(steps):
    torch.manual_seed(4)
    dense = slayer.synapse.Dense(40, 11)
    dense.pre_hook_fx = lambda w: torch.round(w * 32) / 32
    x = spikes((3, 40, steps), 0.1, seed=2).requires_grad_()
    with accel.disabled():
        expected = dense(x)
    weights = torch.randn(3, 11, steps)
    with accel.disabled():
        dense(x).mul(weights).sum().backward()
    grads = (x.grad.clone(), dense.weight.grad.clone())
    x.grad = dense.weight.grad = None
    out = dense(x)
    assert out.grad_fn.name().endswith('_SpikeDenseBackward')
    assert torch.equal(out, expected)
    out.mul(weights).sum().backward()
    assert torch.equal(x.grad, grads[0])
    assert torch.equal(dense.weight.grad, grads[1])


@pytest.mark.parametrize('width', [30, 41])
def test_input_of_another_width_raises_as_lava_dl_does(width):
    dense = slayer.synapse.Dense(40, 11)
    dense.pre_hook_fx = lambda w: torch.round(w * 32) / 32  # exact weights: the event-driven path
    x = spikes((2, width, 50), 0.1, seed=2)
    with accel.disabled(), pytest.raises(RuntimeError, match='40 channels') as plain:
        dense(x)
    with pytest.raises(RuntimeError) as ours:  # not a result read from the wrong columns
        dense(x)
    assert str(ours.value) == str(plain.value)


def test_exact_weight_condition():
    assert synapse.exact_weight(torch.tensor([[0.5, -0.25], [1.0, 0.0]]))
    assert synapse.exact_weight(torch.zeros(3, 4))
    # on a 2**-5 grid, but 2**20 of them could add up past 2**24 * 2**-5
    assert not synapse.exact_weight(torch.full((1, 2 ** 20), 1.03125))
    assert not synapse.exact_weight(torch.tensor([[0.1, 0.2]]))
    assert not synapse.exact_weight(torch.tensor([[float('inf'), 0.5]]))


@pytest.mark.parametrize('shift_val', [1, 3, -2, 0, 50, -50])
def test_shift_group_equals_reference(shift_val):
    x = torch.randn(3, 4, 20)
    expected = spike.originals['_shift_group'](x, shift_val)
    got = spike.shift_group(x, shift_val)
    assert torch.equal(got, expected)


def test_spike_function_graded_falls_back():
    v = torch.randn(2, 3, 10, requires_grad=True)
    with accel.disabled():
        expected = spike_module.Spike.apply(v, 0.3, 1.0, 1.0, True, 0, 1)
        expected.sum().backward()
    grad = v.grad.clone()
    v.grad = None
    got = spike_module.Spike.apply(v, 0.3, 1.0, 1.0, True, 0, 1)
    got.sum().backward()
    assert torch.equal(got, expected)
    assert torch.equal(v.grad, grad)


# one chunk of the flat kernels, and several with a partial last one
@pytest.mark.parametrize('shape', [(4, 9, 77), (3, 50, 1001)])
def test_spike_function_equal_reference(shape):
    gen = torch.Generator().manual_seed(9)
    v = (torch.randn(*shape, generator=gen) * 2).requires_grad_()
    upstream = torch.randn(*shape, generator=gen)
    with accel.disabled():
        expected = spike_module.Spike.apply(v, 1.25, 125.0, 0.1, False, 0, 1)
        expected.backward(upstream)
    grad = v.grad.clone()
    v.grad = None
    got = spike_module.Spike.apply(v, 1.25, 125.0, 0.1, False, 0, 1)
    got.backward(upstream)
    assert torch.equal(got, expected)
    assert torch.equal(v.grad, grad)


def train(net, x, labels, steps):
    loss_fn = slayer.loss.SpikeRate(true_rate=0.5, false_rate=0.1,
                                    reduction='sum')
    optimizer = torch.optim.Adam(net.parameters(), lr=0.01)
    losses = []
    for _ in range(steps):
        optimizer.zero_grad()
        loss = loss_fn(net(x), labels)
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    return losses


def test_training_ends_with_identical_weights():
    torch.manual_seed(7)
    net = torch.nn.Sequential(
        slayer.block.rf_iz.Dense(RF_IZ, 8, 16),
        slayer.block.cuba.Dense(CUBA, 16, 16),
        slayer.block.cuba.Dense(CUBA, 16, 3),
    )
    twin = copy.deepcopy(net)
    x = spikes((6, 8, 100), 0.15, seed=11)
    labels = torch.tensor([0, 1, 2, 0, 1, 2])
    with accel.disabled():
        expected_losses = train(twin, x, labels, 4)
    losses = train(net, x, labels, 4)
    assert losses == expected_losses
    assert len(set(losses)) > 1  # the weights did change the output
    for p, q in zip(net.parameters(), twin.parameters()):
        assert torch.equal(p, q)


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs CUDA')
def test_cuda_tensors_keep_lava_dl_kernels(monkeypatch):
    calls = []
    monkeypatch.setattr(kernels, 'li_forward', lambda *a: calls.append(a))
    block = slayer.block.cuba.Dense(CUBA, 8, 4).cuda()
    out = block(spikes((2, 8, 50)).cuda())
    assert out.is_cuda and not calls


def test_benchmark_quick_run_reports_identical_results():
    script = os.path.join(os.path.dirname(__file__), '..', '..',
                          'benchmarks', 'slayer_cpu.py')
    result = subprocess.run(
        [sys.executable, script, '--steps', '200', '--batch', '2',
         '--repeats', '1'],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    lines = result.stdout.strip().splitlines()
    assert 'outputs and weight gradients identical: True' in lines
    # the speedup it prints is the ratio of the two totals it prints
    totals = [float(line.split('total')[1].split()[0]) for line in lines
              if line.startswith(('lava-dl CPU path', 'lava_proprio     :'))]
    assert len(totals) == 2 and min(totals) > 0
    assert lines[-1].startswith('speedup: ')
    speedup = float(lines[-1].split()[-1])
    # the totals are printed to 0.001 s: the exact totals' ratio lies within that rounding
    lo = (totals[0] - 0.0005) / (totals[1] + 0.0005)
    hi = (totals[0] + 0.0005) / max(totals[1] - 0.0005, 1e-9)
    assert lo - 0.05 <= speedup <= hi + 0.05
    # and "identical" is true, checked here on the script's own network and input
    spec = importlib.util.spec_from_file_location('slayer_cpu', script)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    x = bench.input_spikes(2, 8, 40)
    results = []
    for on in (False, True):
        (accel.enable if on else accel.disable)()
        net = bench.build_network()
        out, grads, *_ = bench.forward_backward(net, x)
        results.append((out, grads))
    (ref_out, ref_grads), (out, grads) = results
    assert ref_out.sum() > 0 and len(grads) == len(ref_grads) > 0
    assert torch.equal(out, ref_out)
    assert all(torch.equal(a, b) for a, b in zip(grads, ref_grads))


def test_train_step_benchmark_times_the_cpu_preset_with_identical_outputs():
    script = os.path.join(os.path.dirname(__file__), '..', '..',
                          'benchmarks', 'train_step.py')
    result = subprocess.run(
        [sys.executable, script, '--preset', 'cpu', '--steps', '300',
         '--repeats', '1', '--threads', '1'],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    lines = result.stdout.strip().splitlines()
    assert lines[0].startswith('cpu network: batch 4 x 300 steps, 32 inputs, hidden 128-128')
    timed = [line for line in lines if ' accel ' in line]
    assert [line.split()[0] for line in timed] == ['HybridSNN', 'CubaSNN']
    # the preset's network, time cells and all, gives lava-dl's outputs bit for bit
    assert all(line.endswith('outputs identical') for line in timed)


FORK_SCRIPT = '''
import os, sys, torch
import lava.lib.dl.slayer as slayer
from lava_proprio import accel
accel.enable()
block = slayer.block.cuba.Dense(
    {'threshold': 1.25, 'current_decay': 0.25, 'voltage_decay': 0.03}, 6, 5)
x = (torch.rand(2, 6, 50) < 0.2).float()
expected = block(x)
pid = os.fork()
if pid == 0:  # Lava and torch's data loaders fork like this
    os._exit(0 if torch.equal(block(x), expected) else 3)
_, status = os.waitpid(pid, 0)
sys.exit(os.waitstatus_to_exitcode(status))
'''


@pytest.mark.skipif(not hasattr(os, 'fork'), reason='needs fork')
def test_forked_child_can_run_kernels():
    """numba's GNU OpenMP layer would kill the child; accel asks for a
    fork-safe threading layer."""
    result = subprocess.run([sys.executable, '-c', FORK_SCRIPT],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
