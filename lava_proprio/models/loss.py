"""Training losses that respect each trial's length.

Trials of different lengths are stored padded to the longest: spike trains
with silence, raw readings with the last value held. A loss over the whole
padded array would ask a network to answer on the padding too (SLAYER's
spike-rate loss, for one, asks a silent tail to fire at the target rate).
The losses here take ``lengths`` (valid steps per trial, in the output's own
steps) and see only the valid part; without ``lengths`` they equal the
library losses they build on.
"""

from __future__ import annotations

import torch


def valid_mask(lengths, n_steps: int, n_trials: int, device=None) -> torch.Tensor:
    """float (N, 1, T): 1 on each trial's first ``lengths[n]`` steps, 0 on its padding."""
    if lengths is None:
        return torch.ones(n_trials, 1, n_steps, device=device)
    lengths = torch.as_tensor(lengths, device=device).reshape(-1)
    if lengths.numel() != n_trials:
        raise ValueError(f"need one length per trial ({n_trials}), got {lengths.numel()}")
    if bool((lengths < 1).any()):
        raise ValueError(f"trial lengths must be at least 1 step, got {int(lengths.min())}")
    steps = torch.arange(n_steps, device=device)
    return (steps[None, :] < lengths[:, None]).to(torch.float32)[:, None, :]


def check_onset(onset) -> int | float:
    """``onset`` as :class:`SpikeRateLoss` takes it: a whole number of steps >= 0, or a
    fraction of the trial in (0, 1); ValueError otherwise."""
    if isinstance(onset, float) and 0 < onset < 1:
        return float(onset)
    if isinstance(onset, bool) or not isinstance(onset, (int, float)) or int(onset) != onset or onset < 0:
        raise ValueError(f"onset must be a whole number of steps >= 0 or a fraction of the trial in (0, 1), "
                         f"got {onset!r}")
    return int(onset)


class SpikeRateLoss(torch.nn.Module):
    """SLAYER's ``SpikeRate`` loss on each trial's valid steps.

    Without a moving window the spike rate of a trial is its output spike
    count over its valid steps divided by their number (SLAYER's rate is the
    mean over all steps; the output is masked and rescaled by ``T / length``
    so that SLAYER's own loss computes exactly that). With a moving window
    the per-step squared errors of the padding are dropped, and a trial
    (one label per trial) shorter than the window is one window: its
    whole-trial rate, its error counted at each of its valid steps.

    Parameters
    ----------
    true_rate, false_rate : float
        Target rates of the labelled and the other output neurons.
    moving_window : int, optional
        SLAYER's moving-window rate (a target at every step).
    reduction : {'sum', 'mean'}
        'sum' adds the squared errors; 'mean' averages them (over the valid
        steps with a moving window).
    onset : int or float
        With a moving window: the first step at which the labelled output's
        target is ``true_rate``; before it every output's target is
        ``false_rate`` (0, the default: from the first step). A float in
        (0, 1) is a fraction of each trial's valid length (rounded to a
        step). For data whose early steps cannot hold the class yet: a
        target there can only be met by learning the training trials' noise.
    """

    def __init__(self, true_rate: float = 0.5, false_rate: float = 0.1, moving_window: int | None = None,
                 reduction: str = "sum", onset: int | float = 0):
        super().__init__()
        import lava.lib.dl.slayer as slayer

        if reduction not in ("sum", "mean"):
            raise ValueError(f"reduction must be 'sum' or 'mean', got {reduction!r}")
        self.true_rate, self.false_rate = float(true_rate), float(false_rate)
        self.reduction = reduction
        self.moving_window = None if moving_window is None else int(moving_window)
        if self.moving_window is not None and self.moving_window < 1:
            raise ValueError(f"moving_window must be at least 1 step, got {moving_window}")
        self.onset = check_onset(onset)
        if self.onset and self.moving_window is None:
            raise ValueError("onset needs a moving window (a target at every step)")
        self.rate_loss = slayer.loss.SpikeRate(true_rate=true_rate, false_rate=false_rate, reduction=reduction)

    def forward(self, output: torch.Tensor, label: torch.Tensor, lengths=None) -> torch.Tensor:
        n, _, t = output.shape
        if lengths is None and self.moving_window is None:  # SLAYER's loss as it is
            return self.rate_loss(output, label)
        mask = valid_mask(lengths, t, n, device=output.device)
        if self.moving_window is None:
            valid = mask.sum(dim=-1, keepdim=True)
            return self.rate_loss(output * mask * (t / valid), label)
        # SLAYER's moving-window rate (its causal FIR of ones / W: a window
        # reaching before the first step counts those steps as silent) as a
        # difference of cumulative sums, O(T) instead of O(T W): the same
        # rates to float rounding, and a 1000-step window costs no more than
        # a short one.
        w = self.moving_window
        count = torch.cumsum(output, dim=-1)
        rate = (count - torch.nn.functional.pad(count, (w, 0))[..., :t]) / w
        per_trial = label.ndim == 1
        one_hot = torch.nn.functional.one_hot(label, num_classes=output.shape[1])
        # one label per trial: one target (N, C, 1) for every step; else one per step (N, C, T)
        one_hot = one_hot[..., None] if per_trial else one_hot.transpose(2, 1)
        if self.onset:  # no class asked for before the onset: every output at the false rate there
            start = self.onset  # a step, or a fraction of each trial's valid length:
            if isinstance(start, float):
                start = torch.round(mask.sum(dim=-1, keepdim=True) * start)  # (N, 1, 1)
            one_hot = one_hot * (torch.arange(t, device=output.device) >= start)
        target = self.true_rate * one_hot + self.false_rate * (1 - one_hot)
        err = ((rate - target) ** 2 * mask).sum(dim=-1)  # (N, C)
        valid = mask.sum(dim=-1)  # (N, 1)
        if per_trial:
            # A trial shorter than the window holds no whole window: its one
            # window is the trial itself, its whole-trial rate's error counted
            # at each of its steps (so short and long trials weigh alike). No
            # target is then out of a short trial's reach. (torch.where, not a
            # test of any(): no host sync per batch on a GPU.)
            whole = (output * mask).sum(dim=-1) / valid
            err = torch.where(valid < w, (whole - target[..., -1]) ** 2 * valid, err)
        return err.sum() if self.reduction == "sum" else err.sum() / (mask.sum() * output.shape[1])


class StepCrossEntropy(torch.nn.Module):
    """Cross-entropy against the trial's label at every valid step.

    Averaged over each trial's valid steps and summed over trials (like the
    SNNs' summed spike-rate loss, so per-trial losses add up across batches).
    Output logits are (N, n_classes, S).
    """

    def forward(self, output: torch.Tensor, label: torch.Tensor, lengths=None) -> torch.Tensor:
        n, _, s = output.shape
        ce = torch.nn.functional.cross_entropy(output, label[:, None].expand(n, s), reduction="none")
        mask = valid_mask(lengths, s, n, device=output.device)[:, 0, :]
        return ((ce * mask).sum(dim=1) / mask.sum(dim=1)).sum()
