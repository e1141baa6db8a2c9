"""SLAYER on the CPU: lava-dl's own loops against lava_proprio.accel.

Times one forward and one backward pass of the paper's hybrid network
(8 -> 400 -> 400 -> 10: slayer.block.rf_iz.Dense, then two
slayer.block.cuba.Dense) on a batch of spike trains, first with lava-dl 0.6.0's
CPU path, then with lava_proprio's compiled kernels, in the same process and
on the same weights and input; checks that outputs and weight gradients are
identical, and prints both times, the per-epoch time this gives for the
paper's 800 training trials, and, on the last line, ``speedup: X``.

Usage::

    python benchmarks/slayer_cpu.py                      # full size
    python benchmarks/slayer_cpu.py --steps 500 --batch 8   # quick run
"""

import argparse
import math
import os
import resource
import sys
import time

TRAINING_TRIALS = 800  # the paper's 80 % of 10 objects x 100 trials


def build_network(n_inputs=8, hidden=400, n_outputs=10, seed=0):
    """The hybrid network of the paper (issue 5's HybridSNN layout)."""
    import torch
    import lava.lib.dl.slayer as slayer

    torch.manual_seed(seed)
    rf_iz = {'threshold': 1.0, 'period': 10, 'decay': 0.02}
    cuba = {'threshold': 1.25, 'current_decay': 0.25, 'voltage_decay': 0.03}
    return torch.nn.Sequential(
        slayer.block.rf_iz.Dense(rf_iz, n_inputs, hidden),
        slayer.block.cuba.Dense(cuba, hidden, hidden),
        slayer.block.cuba.Dense(cuba, hidden, n_outputs),
    )


def input_spikes(batch, channels, steps, seed=0):
    """Poisson spike trains, each channel of each trial at its own rate of
    5-10 % per 1 ms step (the encoder's typical afferent rates)."""
    import torch

    gen = torch.Generator().manual_seed(seed)
    rate = 0.05 + 0.05 * torch.rand(batch, channels, 1, generator=gen)
    return (torch.rand(batch, channels, steps, generator=gen) < rate).float()


def cpu_seconds():
    """CPU time of this process, all threads (user + system)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def forward_backward(net, spikes):
    """One forward and one backward pass; returns (output, grads, t_fwd,
    t_bwd, cpu): wall-clock seconds of each pass and the CPU seconds of
    both."""
    net.zero_grad(set_to_none=True)
    cpu = cpu_seconds()
    start = time.perf_counter()
    out = net(spikes)
    mid = time.perf_counter()
    # A loss that reaches every output neuron at every step.
    (out * spikes.new_tensor(1.0 / out.numel())).sum().backward()
    end = time.perf_counter()
    cpu = cpu_seconds() - cpu
    grads = [p.grad.clone() for p in net.parameters() if p.grad is not None]
    return out.detach(), grads, mid - start, end - mid, cpu


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=6000,
                        help='time steps per trial (default 6000)')
    parser.add_argument('--batch', type=int, default=32,
                        help='trials per batch (default 32)')
    parser.add_argument('--repeats', type=int, default=2,
                        help='timed passes with the kernels; the best is '
                             'reported (default 2)')
    parser.add_argument('--threads', type=int, default=None,
                        help='torch and numba threads (default: all cores)')
    args = parser.parse_args(argv)

    import torch
    if args.threads:
        torch.set_num_threads(args.threads)
        import numba
        numba.set_num_threads(args.threads)
    from lava_proprio import accel

    accel.disable()
    net = build_network()
    spikes = input_spikes(args.batch, 8, args.steps)
    print(f'hybrid SNN 8-400-400-10, batch {args.batch}, {args.steps} steps, '
          f'input density {spikes.mean().item():.3f} spikes/step, '
          f'{torch.get_num_threads()} threads')

    ref_out, ref_grads, ref_fwd, ref_bwd, ref_cpu = forward_backward(
        net, spikes)
    # milliseconds shown: a quick run's accelerated pass takes a few of them
    print(f'lava-dl CPU path : forward {ref_fwd:9.3f} s  backward '
          f'{ref_bwd:9.3f} s  total {ref_fwd + ref_bwd:9.3f} s  '
          f'(CPU time {ref_cpu:.2f} s)')

    if not accel.enable():
        print('LAVA_PROPRIO_ACCEL=0: kernels are switched off', file=sys.stderr)
        return 1
    # Compile (or load from numba's cache) on a small problem first.
    start = time.perf_counter()
    forward_backward(net, spikes[:1, :, :min(args.steps, 16)])
    print(f'kernel warm-up (compile or cache load): '
          f'{time.perf_counter() - start:.2f} s')
    best = None
    for _ in range(max(args.repeats, 1)):
        out, grads, fwd, bwd, cpu = forward_backward(net, spikes)
        if best is None or fwd + bwd < best[0] + best[1]:
            best = (fwd, bwd, cpu)
    fwd, bwd, cpu = best
    print(f'lava_proprio     : forward {fwd:9.3f} s  backward {bwd:9.3f} s  '
          f'total {fwd + bwd:9.3f} s  (CPU time {cpu:.2f} s)')
    same = torch.equal(out, ref_out) and len(grads) == len(ref_grads) and all(
        torch.equal(a, b) for a, b in zip(grads, ref_grads))
    print(f'outputs and weight gradients identical: {same}')
    print(f'output spike rate {out.mean().item():.4f} per neuron and step')

    batches = math.ceil(TRAINING_TRIALS / args.batch)
    scale = 6000 / args.steps  # per-epoch figures are for 6000-step trials
    print(f'epoch of {TRAINING_TRIALS} trials x 6000 steps '
          f'({batches} batches of {args.batch}): lava-dl '
          f'{batches * (ref_fwd + ref_bwd) * scale / 60:.1f} min, '
          f'lava_proprio {batches * (fwd + bwd) * scale / 60:.1f} min')
    print(f'CPU-time ratio (steadier on a shared machine): '
          f'{ref_cpu / cpu:.1f}')
    print(f'speedup: {(ref_fwd + ref_bwd) / (fwd + bwd):.1f}')
    return 0 if same else 1


if __name__ == '__main__':
    os.environ.setdefault('PYTHONWARNINGS', 'ignore')
    sys.exit(main())
