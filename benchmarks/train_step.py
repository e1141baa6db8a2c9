"""Seconds per SLAYER training batch (forward + backward + Adam step).

The paper's scale: 32 trials x 6000 steps (6 s at 1 ms), 8 input channels
(4 sensors x Ia/II), hidden 400-400, 10 classes, for the hybrid SNN and the
CUBA ablation, with lava_proprio.accel's CPU kernels on and off (when the
module is present). Results are identical either way (checked here); only
time differs.

    .venv/bin/python benchmarks/train_step.py                 # the paper's batch
    .venv/bin/python benchmarks/train_step.py --steps 1000    # a quicker look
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


def time_model(cls, args, accel_ctx):
    x = torch.as_tensor(
        np.random.default_rng(0).random((args.batch, args.inputs, args.steps)) < args.rate / 1000.0,
        dtype=torch.float32,
    )
    y = torch.as_tensor(np.arange(args.batch) % args.classes)
    torch.manual_seed(0)
    model = cls(args.inputs, args.classes, hidden=(args.hidden, args.hidden))
    loss_fn = model.make_loss()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    with accel_ctx():
        # warm-up on a short slice (numba compiles on first use)
        one_step(model, x[:2, :, :50], y[:2], loss_fn, opt)
        torch.manual_seed(0)
        model = cls(args.inputs, args.classes, hidden=(args.hidden, args.hidden))
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            out, loss = one_step(model, x, y, loss_fn, opt)
            times.append(time.perf_counter() - t0)
    return min(times), out, loss


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--steps", type=int, default=6000)
    p.add_argument("--inputs", type=int, default=8)
    p.add_argument("--hidden", type=int, default=400)
    p.add_argument("--classes", type=int, default=10)
    p.add_argument("--rate", type=float, default=40.0, help="input spike rate per channel (Hz)")
    p.add_argument("--repeats", type=int, default=1, help="timed batches per setting (min is reported)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    args = p.parse_args()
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
    print(f"batch {args.batch} x {args.steps} steps, {args.inputs} inputs, hidden {args.hidden}-{args.hidden}, "
          f"{args.classes} classes, {args.rate:g} Hz input, torch threads {torch.get_num_threads()}, "
          f"device cpu")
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
