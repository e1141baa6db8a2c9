"""A picture of a dataset file: readings per class and, if encoded, one trial's spikes."""

from __future__ import annotations

import numpy as np

from lava_proprio.atomic import save_figure

__all__ = ["plot_dataset"]


def plot_dataset(path, out, max_trials_per_class: int = 20) -> str:
    """Write a PNG: each channel's readings over time, colored by class, and a spike raster.

    Parameters
    ----------
    path : str or Path
        Dataset file.
    out : str or Path
        PNG to write.
    max_trials_per_class : int
        Trials drawn per class (thin lines; the class mean is drawn thick).

    Returns
    -------
    str
        ``out``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lava_proprio.data.channels import spike_layout
    from lava_proprio.data.dataset_file import DatasetFile
    from lava_proprio.encoding.population import Population

    with DatasetFile(path) as f:
        fs = f.sample_rate_hz
        c = f.n_channels
        rows = c + (1 if f.has_spikes else 0)
        fig, axes = plt.subplots(rows, 1, figsize=(10, 2.0 * rows + 0.6), sharex=True, squeeze=False)
        axes = axes[:, 0]
        colors = plt.cm.tab10(np.linspace(0, 1, 10))
        for k, name in enumerate(f.label_names):
            idx = np.flatnonzero(f.labels == k)[:max_trials_per_class]
            if idx.size == 0:
                continue
            color = colors[k % 10]
            trials = [f.raw_trial(int(i)) for i in idx]
            n = min(t.shape[1] for t in trials)
            t_s = np.arange(n) / fs
            for ch in range(c):
                for tr in trials:
                    axes[ch].plot(np.arange(tr.shape[1]) / fs, tr[ch], color=color, lw=0.4, alpha=0.3)
                axes[ch].plot(t_s, np.mean([tr[ch, :n] for tr in trials], axis=0), color=color, lw=1.6,
                              label=f"{name} ({int(np.sum(f.labels == k))})" if ch == 0 else None)
        for ch in range(c):
            axes[ch].set_ylabel(f.channel_names[ch])
            lo, hi = f.calibration[ch]
            axes[ch].axhline(lo, color="0.6", lw=0.6, ls=":")
            axes[ch].axhline(hi, color="0.6", lw=0.6, ls=":")
        axes[0].legend(loc="upper right", fontsize=7, ncol=min(5, max(1, len(f.label_names))))
        axes[0].set_title(f"{path}: {f.n_trials} trials, {c} channels at {fs:g} Hz "
                          f"(dotted: calibration min/max)", fontsize=9)
        if f.has_spikes:
            sp = f.spike_trial(0, padded=False)
            layout = spike_layout(f.encoder, c, sp.shape[0], path)
            names = Population.from_layout(layout).channel_names(f.channel_names)
            ax = axes[-1]
            for j in range(sp.shape[0]):  # the layout alternates Ia, II
                t = np.flatnonzero(sp[j]) / 1000.0
                ax.vlines(t, j + 0.1, j + 0.9, color="C0" if j % 2 == 0 else "C3", lw=0.4)
            ax.set_yticks(np.arange(sp.shape[0]) + 0.5)
            ax.set_yticklabels(names, fontsize=6 if len(names) <= 16 else 4)
            ax.set_ylim(0, sp.shape[0])
            ax.set_ylabel(f"trial 0 spikes\n({f.label_names[f.labels[0]]})", fontsize=8)
        axes[-1].set_xlabel("time (s)")
        fig.tight_layout()
        save_figure(fig, out, dpi=110)
    return str(out)
