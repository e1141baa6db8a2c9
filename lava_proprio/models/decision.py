"""The spiking models' decision rule, one for torch and for the Lava Decision process.

The class is the output neuron with the most spikes since the trial began
(``slayer.classifier.Rate``'s rule on counts); ties go to the lowest class
index; before the first output spike there is no class, :data:`NO_CLASS`
(-1), which is never right. The torch models' predictions over time
(:class:`~lava_proprio.models.snn.SpikingClassifier`) and the Lava Decision
process (:class:`~lava_proprio.deploy.decision.DecisionState`) both call
:func:`leading`.

An *early* decision is taken the first step the leading count is at least
``margin`` spikes ahead of the runner-up, and kept for the rest of the trial.
:func:`calibrate_margin` chooses that margin on training trials so that the
early decisions are right at least as often as the final ones.

A *decision horizon* stops the count after that many steps of a trial: the
final decision is then the one at the horizon, and later output spikes are
not counted (the early flag cannot rise after it either). None (the paper's
rule) counts the whole trial. :func:`calibrate_horizon` chooses a horizon on
training trials.
"""

from __future__ import annotations

import numpy as np

#: The decision before any output spike.
NO_CLASS = -1


def leading(counts) -> tuple[np.ndarray, np.ndarray]:
    """``(class, margin)`` of spike counts ``(..., n_classes)``.

    ``class`` is the argmax (the lowest index on ties; :data:`NO_CLASS` where
    no neuron has spiked); ``margin`` is the leading count minus the
    runner-up's (0 where none has spiked; the count itself with one class).
    Both are int64 arrays of the leading shape (0-d for one count vector).
    """
    counts = np.asarray(counts)
    if counts.ndim == 0 or counts.shape[-1] < 1:
        raise ValueError(f"counts must end in a class axis, got shape {counts.shape}")
    k = counts.argmax(axis=-1)
    if counts.shape[-1] == 1:
        margin = counts[..., 0]
    else:
        top2 = np.partition(counts, -2, axis=-1)
        margin = top2[..., -1] - top2[..., -2]
    silent = ~(counts != 0).any(axis=-1)
    k = np.where(silent, NO_CLASS, k).astype(np.int64)
    return k, np.where(silent, 0, margin).astype(np.int64)


def valid_steps(lengths, n_steps: int, n_trials: int) -> np.ndarray:
    """Each trial's number of valid steps, ``lengths`` clipped to ``1..n_steps`` (all without)."""
    if lengths is None:
        return np.full(int(n_trials), int(n_steps), dtype=np.int64)
    lengths = np.asarray(lengths, dtype=np.int64).reshape(-1)
    if lengths.shape != (int(n_trials),):
        raise ValueError(f"need one length per trial ({n_trials}), got {lengths.shape[0]}")
    if (lengths < 1).any():
        raise ValueError(f"trial lengths must be at least 1 step, got {int(lengths.min())}")
    return np.minimum(lengths, int(n_steps))


def check_horizon(horizon) -> int | None:
    """``horizon`` as a whole number of steps >= 1, or None (the whole trial)."""
    if horizon is None:
        return None
    try:
        whole = not isinstance(horizon, bool) and int(horizon) == horizon and int(horizon) >= 1
    except (TypeError, ValueError):
        whole = False
    if not whole:
        raise ValueError(f"a decision horizon must be a whole number of steps >= 1 or None, got {horizon!r}")
    return int(horizon)


def decisions_at(output_spikes, steps, lengths=None, horizon: int | None = None) -> np.ndarray:
    """Decisions from the output spikes of the first ``steps`` steps of each trial.

    Parameters
    ----------
    output_spikes : array (N, n_classes, T)
        Output spikes (numpy or a torch tensor).
    steps : array of int (M,)
        Numbers of steps (1..T) at which to decide.
    lengths : array of int (N,), optional
        Valid steps per trial: a trial shorter than a step keeps the decision
        of its last valid step (what follows is padding).
    horizon : int, optional
        Decision horizon: a step beyond it gets the decision at the horizon.

    Returns
    -------
    int64 (M, N)
    """
    horizon = check_horizon(horizon)
    if horizon is not None:
        steps = np.minimum(np.asarray(steps, dtype=np.int64), horizon)
    out = output_spikes
    if hasattr(out, "detach"):  # a torch tensor: count there, decide here
        import torch

        counts = torch.cumsum(out.detach(), dim=-1)
        n, _, t = counts.shape
        idx = _step_index(steps, lengths, t, n)
        gathered = counts[torch.arange(n, device=counts.device)[None, :], :,
                          torch.as_tensor(idx, device=counts.device)]
        return leading(gathered.cpu().numpy())[0]
    counts = np.cumsum(np.asarray(out), axis=-1, dtype=np.int64)
    n, _, t = counts.shape
    idx = _step_index(steps, lengths, t, n)
    return leading(counts[np.arange(n)[None, :], :, idx])[0]


def _step_index(steps, lengths, n_steps: int, n_trials: int) -> np.ndarray:
    steps = np.minimum(np.asarray(steps, dtype=np.int64).reshape(-1), n_steps)
    if (steps < 1).any():
        raise ValueError("decision steps must be at least 1")
    ends = valid_steps(lengths, n_steps, n_trials)
    return np.minimum(steps[:, None], ends[None, :]) - 1  # (M, N)


def _running(out: np.ndarray, lengths):
    """Per trial, :func:`leading` of the counts after every valid step: ``(class (T_i,), margin (T_i,))``."""
    n, _, t = out.shape
    for i, end in enumerate(valid_steps(lengths, t, n)):
        yield leading(np.cumsum(out[i, :, :end], axis=-1, dtype=np.int64).T)


def _within_horizon(out: np.ndarray, horizon) -> np.ndarray:
    """The output spikes a decision with ``horizon`` counts: the first ``horizon`` steps."""
    horizon = check_horizon(horizon)
    return out if horizon is None else out[..., :horizon]


def early_decisions(output_spikes, margin: int | None, lengths=None, horizon: int | None = None) -> dict:
    """The early rule on whole trials: what a Decision with ``margin`` reports.

    Parameters
    ----------
    output_spikes : array (N, n_classes, T)
    margin : int or None
        Lead in spikes that raises the early flag; None: no early decisions.
    lengths : array of int (N,), optional
        Valid steps per trial (the flag can rise only within them).
    horizon : int, optional
        Decision horizon (steps): nothing after it is counted.

    Returns
    -------
    dict of int64 arrays (N,): ``decision`` (final), ``early_class`` and
    ``early_step`` (1-based step the flag rose; -1 and :data:`NO_CLASS` where
    it did not), ``answer`` (the early class where the flag rose, else the
    final decision).
    """
    out = np.asarray(output_spikes)
    if out.ndim != 3:
        raise ValueError(f"expected (trials, classes, steps), got {out.shape}")
    out = _within_horizon(out, horizon)
    n = out.shape[0]
    res = {key: np.full(n, NO_CLASS, np.int64) for key in ("decision", "early_class", "early_step")}
    for i, (k, m) in enumerate(_running(out, lengths)):
        res["decision"][i] = k[-1]
        if margin is not None:
            hit = np.flatnonzero(m >= int(margin))
            if hit.size:
                res["early_class"][i] = k[hit[0]]
                res["early_step"][i] = hit[0] + 1
    res["answer"] = np.where(res["early_step"] > 0, res["early_class"], res["decision"])
    return res


def calibrate_margin(output_spikes, labels, lengths=None, max_margin: int | None = None,
                     horizon: int | None = None) -> dict:
    """The smallest early-decision margin that is right at least as often as the final decision.

    For a margin ``m``, trials whose leading count gets ``m`` spikes ahead of
    the runner-up answer with the class leading at that step (the early
    decision), the others with their final decision. ``m`` qualifies when,
    on these trials, these answers are right at least as often as the final
    decisions, i.e. when deciding early loses nothing; the chosen margin is
    the smallest ``m`` for which every margin from ``m`` up qualifies (so a
    lucky margin between two losing ones is not picked). Run on the training
    trials, this is what ``lava-proprio export`` stores for the live run.

    Parameters
    ----------
    output_spikes : array (N, n_classes, T)
        The model's output spikes on the calibration trials.
    labels : array of int (N,)
    lengths : array of int (N,), optional
        Valid steps per trial.
    max_margin : int, optional
        Largest margin tried; default the largest margin any trial reaches.
    horizon : int, optional
        The model's decision horizon (steps): final and early decisions
        count only the spikes up to it.

    Returns
    -------
    dict
        ``margin`` (int, or None when no margin qualifies: then the run
        never decides early), ``final_accuracy``, ``early_accuracy`` (of the
        answers with the chosen margin), ``early_fraction`` (trials that
        decided early), ``mean_early_step`` (of those; None if none) and
        ``trials``.
    """
    out = np.asarray(output_spikes)
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    if out.ndim != 3 or out.shape[0] != labels.size or labels.size == 0:
        raise ValueError(f"need output spikes (N, classes, steps) and N labels, got {out.shape} and {labels.size}")
    out = _within_horizon(out, horizon)
    n = out.shape[0]
    # per trial: the running best margin and the leading class at every step
    reach = [(np.maximum.accumulate(m), k) for k, m in _running(out, lengths)]
    final = np.array([k[-1] for _, k in reach], np.int64)
    top = max(1, max(int(best[-1]) for best, _ in reach))
    top = top if max_margin is None else min(top, int(max_margin))
    right_final = final == labels
    # the answers' correctness with every margin 1..top (rows) per trial (columns)
    candidates = np.arange(1, top + 1)
    right = np.tile(right_final, (top, 1))
    early = np.zeros((top, n), bool)
    for i, (best, k) in enumerate(reach):
        first = np.searchsorted(best, candidates, side="left")  # first step with margin >= m
        hit = first < best.size
        early[hit, i] = True
        right[hit, i] = k[first[hit]] == labels[i]
    ok = right.sum(axis=1) >= right_final.sum()
    # the smallest m with ok[m:] all true
    bad = np.flatnonzero(~ok)
    start = 0 if bad.size == 0 else int(bad[-1]) + 1
    chosen = int(candidates[start]) if start < top else None
    row = None if chosen is None else start
    early_steps = [] if row is None else [
        int(np.searchsorted(reach[i][0], chosen)) + 1 for i in np.flatnonzero(early[row])
    ]
    return {
        "margin": chosen,
        "trials": int(n),
        "final_accuracy": float(right_final.mean()),
        "early_accuracy": float((right_final if row is None else right[row]).mean()),
        "early_fraction": 0.0 if row is None else float(early[row].mean()),
        "mean_early_step": float(np.mean(early_steps)) if early_steps else None,
    }


#: Steps between two horizons :func:`calibrate_horizon` tries (250 ms at 1 ms a step).
HORIZON_RESOLUTION = 250


def calibrate_horizon(output_spikes, labels, lengths=None, resolution: int = HORIZON_RESOLUTION) -> dict:
    """The decision horizon that is right most often on calibration (training) trials.

    The horizons tried are every ``resolution`` steps and the whole trial;
    the one whose decisions are right on most trials wins, the longest on
    ties, so the whole trial (the paper's rule) stays unless a shorter count
    is right on more trials. What :class:`~lava_proprio.models.snn.SpikingClassifier`
    does after training with ``decision_horizon="calibrate"``.

    Parameters
    ----------
    output_spikes : array (N, n_classes, T)
        The model's output spikes on the calibration trials (numpy or torch).
    labels : array of int (N,)
    lengths : array of int (N,), optional
        Valid steps per trial (a trial shorter than a horizon decides on all of them).
    resolution : int
        Steps between two horizons tried.

    Returns
    -------
    dict
        ``horizon`` (int steps, or None: the whole trial), ``accuracy`` (at
        it), ``whole_trial_accuracy``, ``resolution`` and ``trials``.
    """
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    shape = tuple(output_spikes.shape)
    if len(shape) != 3 or shape[0] != labels.size or labels.size == 0:
        raise ValueError(f"need output spikes (N, classes, steps) and N labels, got {shape} and {labels.size}")
    if isinstance(resolution, bool) or int(resolution) != resolution or int(resolution) < 1:
        raise ValueError(f"resolution must be a whole number of steps >= 1, got {resolution!r}")
    n_steps = shape[-1]
    steps = np.append(np.arange(int(resolution), n_steps, int(resolution)), n_steps)
    right = (decisions_at(output_spikes, steps, lengths) == labels[None, :]).sum(axis=1)
    best = int(np.flatnonzero(right == right.max())[-1])  # the longest of the best
    chosen = int(steps[best])
    return {"horizon": None if chosen == n_steps else chosen,
            "accuracy": float(right[best] / labels.size),
            "whole_trial_accuracy": float(right[-1] / labels.size),
            "resolution": int(resolution), "trials": int(labels.size)}
