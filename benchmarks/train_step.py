"""Seconds per SLAYER training batch (forward + backward + Adam step).

The paper's scale: 32 trials x 6000 steps (6 s at 1 ms), 8 input channels
(4 sensors x Ia/II), hidden 400-400, 10 classes, for the hybrid SNN and the
CUBA ablation, with lava_proprio.accel's CPU kernels on and off (when the
module is present). Results are identical either way (checked here); only
time differs.

    .venv/bin/python benchmarks/train_step.py                 # the paper's batch
    .venv/bin/python benchmarks/train_step.py --steps 1000    # a quicker look
    .venv/bin/python benchmarks/train_step.py --preset cpu --threads 1

``--preset cpu`` times the ``cpu`` preset's networks instead (time cells, 128-128, the
preset's neuron settings, from the balanced start that fit() makes) at the demo's size:
batch 4, 32 afferents (four spindles per sensor), 6000 steps. A fit's own time, on the
encoder's spikes, is what ``benchmarks/accuracy.py`` prints.
"""

from __future__ import annotations

import argparse
import contextlib
import time

import numpy as np
import torch


def one_step(model, x, y, loss_fn, opt):
    out = model(x)
    loss = loss_fn(out, y)
    opt.zero_grad()
    loss.backward()
    opt.step()
    return out.detach(), float(loss)


def build(cls, args, x):
    torch.manual_seed(0)
    if args.preset == "cpu":
        from lava_proprio.models.snn import CPU_NETWORK

        model = cls(args.inputs, args.classes, hidden=(args.hidden, args.hidden), **CPU_NETWORK)
        # fit()'s start: the balanced start sets the hidden layers' spike rates (and so the synapses' cost)
        model.start_from(x.numpy())
        return model
    return cls(args.inputs, args.classes, hidden=(args.hidden, args.hidden))


def time_model(cls, args, accel_ctx):
    x = torch.as_tensor(
        np.random.default_rng(0).random((args.batch, args.inputs, args.steps)) < args.rate / 1000.0,
        dtype=torch.float32,
    )
    y = torch.as_tensor(np.arange(args.batch) % args.classes)
    model = build(cls, args, x)
    loss_fn = model.make_loss()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    with accel_ctx():
        # warm-up on a short slice (numba compiles on first use)
        one_step(model, x[:2, :, :50], y[:2], loss_fn, opt)
        model = build(cls, args, x)
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            out, loss = one_step(model, x, y, loss_fn, opt)
            times.append(time.perf_counter() - t0)
    return min(times), out, loss


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--preset", choices=("paper", "cpu"), default="paper",
                   help="paper: the paper's network at its batch (default); cpu: the cpu preset's at the demo's")
    p.add_argument("--batch", type=int, default=None, help="trials per batch (paper: 32, cpu: 4)")
    p.add_argument("--steps", type=int, default=6000)
    p.add_argument("--inputs", type=int, default=None, help="input channels (paper: 8, cpu: 32)")
    p.add_argument("--hidden", type=int, default=None, help="neurons per hidden layer (paper: 400, cpu: 128)")
    p.add_argument("--classes", type=int, default=10)
    p.add_argument("--rate", type=float, default=40.0, help="input spike rate per channel (Hz)")
    p.add_argument("--repeats", type=int, default=None,
                   help="timed batches per setting (min is reported; paper: 1, cpu: 3)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    args = p.parse_args()
    sizes = {"paper": (32, 8, 400, 1), "cpu": (4, 32, 128, 3)}[args.preset]
    for name, default in zip(("batch", "inputs", "hidden", "repeats"), sizes):
        if getattr(args, name) is None:
            setattr(args, name, default)
    if args.threads:
        torch.set_num_threads(args.threads)

    from lava_proprio.models import CubaSNN, HybridSNN

    try:
        from lava_proprio import accel
        have_accel = hasattr(accel, "enable")
    except ImportError:
        have_accel = False

    @contextlib.contextmanager
    def accel_on():
        accel.enable()
        try:
            yield
        finally:
            accel.disable()

    settings = [("lava-dl", accel.disabled if have_accel else contextlib.nullcontext)]
    if have_accel:
        settings.append(("accel", accel_on))
    print(f"{args.preset} network: batch {args.batch} x {args.steps} steps, {args.inputs} inputs, "
          f"hidden {args.hidden}-{args.hidden}, {args.classes} classes, {args.rate:g} Hz input, "
          f"torch threads {torch.get_num_threads()}, device cpu")
    for cls in (HybridSNN, CubaSNN):
        ref = None
        for name, ctx in settings:
            sec, out, loss = time_model(cls, args, ctx)
            line = f"{cls.__name__:10s} {name:8s} {sec:8.2f} s/batch  (loss {loss:.1f}, output rate {out.mean():.4f})"
            if ref is None:
                ref = (sec, out, loss)
            else:
                same = torch.equal(out, ref[1])
                line += f"  speed-up x{ref[0] / sec:.1f}, outputs {'identical' if same else 'DIFFER'}"
            print(line, flush=True)


if __name__ == "__main__":
    main()
