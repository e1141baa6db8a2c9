"""Training-time augmentation of spike inputs."""

from __future__ import annotations

import torch


def reflect_index(index: torch.Tensor, n_steps: int) -> torch.Tensor:
    """Step indices folded back into ``[0, n_steps)`` by reflection at both ends
    (``-1 -> 1``, ``n_steps -> n_steps - 2``), for shifts shorter than a trial."""
    last = n_steps - 1
    if last == 0:
        return torch.zeros_like(index)
    index = index.abs()
    return torch.where(index > last, 2 * last - index, index)


def shift_trials(spikes: torch.Tensor, max_shift: int, generator: torch.Generator | None = None,
                 shifts: torch.Tensor | None = None) -> torch.Tensor:
    """Each trial of ``spikes`` (N, channels, T) moved in time by its own whole
    number of steps, drawn uniformly from ``[-max_shift, max_shift]`` (or given
    as ``shifts``, one per trial): ``out[n, :, t] = spikes[n, :, t - s_n]``, the
    steps moved in from outside the trial filled with its own first or last
    steps in reverse (reflection), so the rates at the ends stay those of the
    trial. Shifts are clipped to ``T - 1``.
    """
    n, _, n_steps = spikes.shape
    if shifts is None:
        shifts = torch.randint(-int(max_shift), int(max_shift) + 1, (n,), generator=generator)
    shifts = shifts.to(spikes.device).clamp(-(n_steps - 1), n_steps - 1)
    t = torch.arange(n_steps, device=spikes.device)
    index = reflect_index(t[None, :] - shifts[:, None], n_steps)
    return spikes.gather(2, index[:, None, :].expand(-1, spikes.shape[1], -1))
