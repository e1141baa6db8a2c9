"""The torch estimators' own fit: the training loop shared by the SNNs and the LSTM.

A :class:`Trainer` is handed the network, its loss, the optimiser and the
classifier, as lava-dl's ``slayer.utils.Assistant`` is, and does one step per
batch; :func:`train_torch` runs the epochs around it: Adam on the model's own
loss (``model.make_loss``: SLAYER's spike-rate loss for the SNNs, per-step
cross-entropy for the LSTM), decisions by ``model.decide``. Checkpoints ``last.pt`` (model, optimiser, history: the run
resumes from it) and ``best.pt`` (the epoch with the best evaluation
accuracy) are written atomically to ``checkpoint_dir`` after every epoch.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch

from lava_proprio.errors import InputError, positive_number, whole_number  # noqa: F401  (whole_number: re-exported)

from lava_proprio.models.utils import atomic_torch_save, check_labels


def pick_device(device=None) -> torch.device:
    """``device`` if given, else cuda when available, else CPU."""
    if device is not None:
        return torch.device(device)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def enable_accel() -> bool:
    """Turn on lava_proprio.accel's CPU kernels when that module exists.

    ``LAVA_PROPRIO_ACCEL=0`` keeps them off (the accel module reads it too).
    """
    import os

    if os.environ.get("LAVA_PROPRIO_ACCEL", "1") == "0":
        return False
    from lava_proprio import accel

    accel.enable()
    return bool(accel.is_enabled())


def _epoch_order(n: int, seed: int, epoch: int) -> np.ndarray:
    # A fresh generator per (seed, epoch): a resumed run shuffles exactly as an
    # uninterrupted one.
    return np.random.default_rng([int(seed), int(epoch)]).permutation(n)


LR_SCHEDULES = ("constant", "cosine")


def check_lr_schedule(schedule: str) -> str:
    """``schedule`` if it is one of ``LR_SCHEDULES``; a ValueError naming them otherwise."""
    if schedule not in LR_SCHEDULES:
        raise ValueError(f"lr_schedule must be one of {', '.join(LR_SCHEDULES)}, got {schedule!r}")
    return schedule


def check_training_settings(epochs, batch_size, lr, lr_schedule="constant", eval_every=1) -> tuple[int, int]:
    """``(epochs, batch_size)`` as ints, or a ValueError naming the setting that is out of range."""
    epochs, batch_size = whole_number(epochs, "epochs"), whole_number(batch_size, "batch_size")
    whole_number(eval_every, "eval_every")
    positive_number(lr, "lr")
    check_lr_schedule(lr_schedule)
    return epochs, batch_size


def epoch_learning_rate(lr: float, epoch: int, epochs: int, schedule: str = "constant") -> float:
    """The learning rate of ``epoch`` (0-based) of ``epochs`` under ``schedule``."""
    if check_lr_schedule(schedule) == "cosine":
        return float(lr) * 0.5 * (1.0 + math.cos(math.pi * epoch / epochs))
    return float(lr)


#: A warm-up takes at most 1 / WARMUP_SHARE of a run's optimiser steps (a tenth: the usual warm-up
#: ratios are 5-10 %), so that a few epochs on a few trials are not spent at a reduced rate.
WARMUP_SHARE = 10


def warmup_factor(step: int, warmup_steps: int) -> float:
    """The share of the schedule's rate that optimiser step ``step`` (0-based, counted over the
    whole run) takes under a linear warm-up of ``warmup_steps``: ``(step + 1) / warmup_steps``,
    then 1. 0 steps: no warm-up."""
    return 1.0 if step >= warmup_steps else (step + 1) / warmup_steps


def check_lengths(lengths, n_trials: int, n_steps: int, what: str = "training"):
    """``lengths`` as int64 (one per trial, each in 1..n_steps), or None; a ValueError naming the trial."""
    if lengths is None:
        return None
    lengths = np.asarray(lengths).reshape(-1)
    if lengths.shape != (n_trials,):
        raise ValueError(f"{what} lengths: need one per trial ({n_trials}), got {lengths.shape[0]}")
    bad = np.flatnonzero((lengths < 1) | (lengths > n_steps))
    if bad.size:
        raise ValueError(f"{what} lengths: trial {bad[0]} has length {lengths[bad[0]]}, outside 1..{n_steps}")
    return lengths.astype(np.int64)


class Trainer:
    """One optimiser step per batch for a network, handed its parts as lava-dl's ``Assistant`` is.

    Parameters
    ----------
    net : torch.nn.Module
        The network; ``net(x)`` gives its output.
    error : callable
        ``error(output, labels, lengths)`` -> scalar loss (``lengths``: valid
        steps per trial, or None).
    optimizer : torch optimiser
    classifier : callable
        ``classifier(output, lengths)`` -> predicted labels.
    grad_clip : float, optional
        Clip the gradient norm to this before each step.
    after_step : callable, optional
        Called after each optimiser step (the SNNs hold their balanced start with it).
    """

    def __init__(self, net, error, optimizer, classifier, grad_clip=None, after_step=None):
        self.net = net
        self.error = error
        self.optimizer = optimizer
        self.classifier = classifier
        self.grad_clip = grad_clip
        self.after_step = after_step

    def train(self, input, target, lengths=None):
        """One step on a batch; returns ``(loss, correct)`` as floats/ints, detached."""
        self.net.train()
        output = self.net(input)
        loss = self.error(output, target, lengths)
        self.optimizer.zero_grad()
        loss.backward()
        if self.grad_clip is not None:
            torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.grad_clip)
        self.optimizer.step()
        if self.after_step is not None:
            self.after_step()
        return float(loss.detach()), int((self.classifier(output.detach(), lengths) == target).sum())

    def test(self, output, target, lengths=None):
        """``(loss, correct)`` of an output computed without gradients."""
        return (float(self.error(output, target, lengths)),
                int((self.classifier(output, lengths) == target).sum()))


def _set_learning_rate(optimizer, lr: float) -> None:
    """Give every parameter group ``lr`` times its ``lr_scale`` (1 where it has none)."""
    for group in optimizer.param_groups:
        group["lr"] = lr * group.get("lr_scale", 1.0)


def _trainer_for(model, device, lr, loss_kwargs=None, grad_clip=None) -> Trainer:
    """The model on ``device`` with its own loss, Adam and decisions, in a Trainer."""
    model.to(device)
    loss_fn = model.make_loss(**(loss_kwargs or {}))
    # gradient-norm clipping where the model asks for it (the LSTM: long
    # sequences, exploding gradients at a useful learning rate)
    clip = grad_clip if grad_clip is not None else model.grad_clip
    # a model may ask for parameter groups with their own learning-rate factor ("lr_scale")
    # and Adam options (the SNNs' "weight_decay")
    optimizer = torch.optim.Adam(model.optimizer_groups(), lr=lr)
    _set_learning_rate(optimizer, lr)
    # a model may constrain its weights after each step (the SNNs' held balance)
    return Trainer(model, loss_fn, optimizer, model.decide, grad_clip=clip,
                   after_step=model.after_optimizer_step)


WARMUP_STEPS = 32  # steps (samples) of the untimed warm-up step of time_one_batch
TIMED_STEPS = 2  # full training steps time_one_batch times (it returns the fastest)


def time_one_batch(model, x, y, *, batch_size: int = 32, lr: float = 1e-3, device=None,
                   accel: bool = True) -> float:
    """Seconds one training step of ``model`` takes on the first ``batch_size`` trials of ``x``.

    After an untimed short step, the fastest of ``TIMED_STEPS`` full steps. The steps change
    the model's weights: time a throw-away copy (the protocol
    times a model built only for this). Used to estimate a training's duration
    before it starts.
    """
    import time

    if accel:
        enable_accel()
    device = pick_device(device)
    trainer = _trainer_for(model, device, lr)
    n = max(1, min(int(batch_size), len(x)))
    xb = model._to_tensor(np.asarray(x[:n]), device)
    yb = torch.as_tensor(check_labels(y[:n], model.n_classes), device=device)
    # an untimed short step first: kernels that compile or load on their first call (a fresh
    # install's) would otherwise be counted as training time
    trainer.train(xb[:1, ..., :WARMUP_STEPS], yb[:1])
    # then the faster of two full steps: the first full-size one also faults in its buffers,
    # which later steps reuse (lava_proprio.accel.memory)
    times = []
    for _ in range(TIMED_STEPS):
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        t0 = time.perf_counter()
        trainer.train(xb, yb)
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        times.append(time.perf_counter() - t0)
    return min(times)


def train_torch(
    model,
    x,
    y,
    *,
    epochs: int = 10,
    lr: float = 1e-3,
    batch_size: int = 32,
    eval_data=None,
    device=None,
    seed: int = 0,
    checkpoint_dir=None,
    resume: bool = True,
    progress: bool = True,
    desc: str | None = None,
    loss_kwargs: dict | None = None,
    accel: bool = True,
    eval_every: int = 1,
    grad_clip: float | None = None,
    lr_schedule: str = "constant",
    lengths=None,
    x_draws=None,
    lr_warmup: int | None = None,
):
    """Train ``model`` in place with Adam.

    Parameters
    ----------
    model : a torch classifier from :mod:`lava_proprio.models`
    x, y : input array (trials first) and int labels
    epochs, lr, batch_size : the optimiser's schedule
    eval_data : optional ``(x_eval, y_eval)`` or ``(x_eval, y_eval, lengths_eval)``
        evaluated after every epoch (the protocol passes the test split, as
        lava-dl's tutorials do)
    device : torch device; default cuda when available, else CPU
    seed : seeds the weight-independent parts (batch order)
    checkpoint_dir : where ``last.pt`` / ``best.pt`` go; None keeps nothing
    resume : continue from ``checkpoint_dir/last.pt`` when it exists
    progress : tqdm bars with loss and accuracy
    eval_every : evaluate ``eval_data`` every this many epochs (and after the
        last); ``best.pt`` is chosen among evaluated epochs
    grad_clip : clip the gradient norm to this before each step; default the
        model's ``grad_clip`` attribute (None: no clipping)
    lr_schedule : "constant" (lava-dl's tutorials) or "cosine": epoch ``e``
        of ``E`` uses ``lr * (1 + cos(pi e / E)) / 2``, so short runs end on
        small steps instead of wherever the last noisy step left them; the
        rate is a function of the epoch only, so a resumed run gets the same
        rates as an uninterrupted one
    lr_warmup : optimiser steps over which the rate rises linearly to the
        schedule's (:func:`warmup_factor`: step ``k`` of the run, counted
        across epochs, takes ``(k + 1) / lr_warmup`` of it), at most a tenth
        of the run's steps (``WARMUP_SHARE``); default the model's
        ``lr_warmup`` attribute (0: none). Adam's first steps move every
        weight by about the full rate whatever its gradient, so a
        coordinated first move can silence a spiking layer before the
        gradients say which way to go. A resumed run counts its steps from
        the run's start, so it takes the same rates
    lengths : valid steps (samples, for raw input) of each trial of ``x``;
        the loss and the decisions see only those (the rest is padding).
        None: every trial fills the array
    x_draws : sequence of arrays shaped like ``x``, optional
        Other draws of the same trials' input (the stochastic encoder run with
        other seeds): epoch ``e`` trains on draw ``e % (1 + len(x_draws))``,
        draw 0 being ``x``, so the network cannot learn one draw's noise.
        The balanced start and ``lengths`` come from ``x``.

    After every optimiser step the model's ``after_optimizer_step()`` is
    called (the SNNs hold their balanced start with it; the LSTM's does nothing).

    Returns
    -------
    list of dict
        One entry per epoch: ``epoch``, ``train_loss``, ``train_accuracy`` and,
        with ``eval_data``, ``eval_loss``, ``eval_accuracy``.
    """
    epochs, batch_size = check_training_settings(epochs, batch_size, lr, lr_schedule, eval_every)
    y = check_labels(y, model.n_classes)
    if len(x) != len(y) or len(y) == 0:
        raise ValueError(f"need as many trials as labels (and at least one): {len(x)} vs {len(y)}")
    lengths = check_lengths(lengths, len(y), x.shape[-1])
    draws = [x, *(x_draws or ())]
    for k, d in enumerate(draws[1:], 1):
        if tuple(d.shape) != tuple(x.shape):
            raise ValueError(f"x_draws[{k - 1}] has shape {tuple(d.shape)}, not the training input's "
                             f"{tuple(x.shape)}")
    if eval_data is not None:
        xe, ye, le = (*eval_data, None) if len(eval_data) == 2 else eval_data
        eval_data = (xe, check_labels(ye, model.n_classes), check_lengths(le, len(ye), xe.shape[-1], "eval"))
    if accel:
        enable_accel()
    device = pick_device(device)
    trainer = _trainer_for(model, device, lr, loss_kwargs, grad_clip)
    optimizer = trainer.optimizer
    warmup = whole_number(model.lr_warmup if lr_warmup is None else lr_warmup, "lr_warmup", minimum=0)
    steps_per_epoch = -(-len(y) // batch_size)
    warmup = min(warmup, epochs * steps_per_epoch // WARMUP_SHARE)  # a short run is not spent warming up

    history: list[dict] = []
    best_acc = -math.inf
    start_epoch = 0
    ckdir = Path(checkpoint_dir) if checkpoint_dir is not None else None
    if ckdir is not None and resume and (ckdir / "last.pt").is_file():
        try:
            state = torch.load(ckdir / "last.pt", map_location=device, weights_only=True)
            model.load_state_dict(state["state_dict"])
            optimizer.load_state_dict(state["optimizer"])
            history = list(state["history"])
            best_acc = float(state["best_accuracy"])
            start_epoch = int(state["epoch"]) + 1
        except Exception as exc:  # noqa: BLE001 - any damage (truncated zip, wrong shapes, missing keys)
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise InputError(f"is not a checkpoint this run can resume from ({first}); --no-resume "
                             f"(resume=False) starts this repeat over", path=ckdir / "last.pt") from None
        if start_epoch > epochs:
            raise ValueError(
                f"{ckdir / 'last.pt'} has already trained {start_epoch} epochs, more than the {epochs} "
                f"asked for; ask for at least {start_epoch}, or start afresh (resume=False / --no-resume)"
            )

    def evaluate(xe, ye, le):
        total_loss, correct = 0.0, 0
        for sl, out in model.outputs(xe, batch_size=batch_size):
            loss, right = trainer.test(out, torch.as_tensor(ye[sl], device=device),
                                       None if le is None else le[sl])
            total_loss += loss
            correct += right
        return total_loss / len(ye), correct / len(ye)

    from tqdm.auto import tqdm

    bar = tqdm(
        range(start_epoch, epochs), desc=desc or type(model).__name__, disable=not progress,
        initial=start_epoch, total=epochs, unit="epoch", leave=False,
    )
    for epoch in bar:
        epoch_lr = epoch_learning_rate(lr, epoch, epochs, lr_schedule)
        _set_learning_rate(optimizer, epoch_lr)
        model.train()
        order = _epoch_order(len(y), seed, epoch)
        x_epoch = draws[epoch % len(draws)]
        total_loss, correct, seen = 0.0, 0, 0
        for batch, start in enumerate(range(0, len(order), batch_size)):
            step = epoch * steps_per_epoch + batch
            if warmup and step <= warmup:  # also restores the epoch's rate on the first step after the warm-up
                _set_learning_rate(optimizer, epoch_lr * warmup_factor(step, warmup))
            idx = np.sort(order[start : start + batch_size])  # sorted: h5py-friendly
            xb = model._to_tensor(x_epoch[idx], device)
            yb = torch.as_tensor(y[idx], device=device)
            loss, right = trainer.train(xb, yb, None if lengths is None else lengths[idx])
            total_loss += loss
            correct += right
            seen += len(idx)
            # the losses are sums over a batch's trials: show the epoch's running
            # mean per trial, the unit of the epoch's train_loss shown at its end
            bar.set_postfix(loss=f"{total_loss / seen:.3g}")
        record = {
            "epoch": epoch,
            "train_loss": total_loss / len(y),
            "train_accuracy": correct / len(y),
            "lr": epoch_lr,
        }
        evaluated = eval_data is not None and ((epoch + 1) % int(eval_every) == 0 or epoch == epochs - 1)
        if evaluated:
            record["eval_loss"], record["eval_accuracy"] = evaluate(*eval_data)
        history.append(record)
        acc = record.get("eval_accuracy", record["train_accuracy"] if eval_data is None else -math.inf)
        bar.set_postfix(
            loss=f"{record['train_loss']:.3g}", acc=f"{record['train_accuracy']:.2f}",
            **({"eval_acc": f"{record['eval_accuracy']:.2f}"} if evaluated else {}),
        )
        state_dict = {k: v.detach().cpu() for k, v in model.state_dict().items()}
        if ckdir is not None:
            if acc > best_acc:
                atomic_torch_save({"epoch": epoch, "accuracy": acc, "state_dict": state_dict}, ckdir / "best.pt")
            atomic_torch_save(
                {
                    "epoch": epoch,
                    "state_dict": state_dict,
                    "optimizer": optimizer.state_dict(),
                    "history": history,
                    "best_accuracy": max(best_acc, acc),
                },
                ckdir / "last.pt",
            )
        best_acc = max(best_acc, acc)
    bar.close()
    return history
