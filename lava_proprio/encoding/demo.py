"""Encoder demo (what ``make demo`` runs for now): a grasp-like stretch profile
of four sensors at 350 Hz, encoded into spindle spikes and plotted.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lava_proprio.atomic import save_figure as atomic_save_figure
from lava_proprio.encoding.batch import encode
from lava_proprio.encoding.conditioning import calibrate, resample
from lava_proprio.encoding.population import Population
from lava_proprio.encoding.stream import SpindleStream


def grasp_profile(duration_s: float = 4.0, fs: float = 350.0, n_sensors: int = 4,
                  seed: int = 0) -> np.ndarray:
    """Readings (n_sensors, samples) of stretch sensors on fingers that close,
    hold, lift and release an object, in ADC-like counts with sensor noise.

    Each finger closes along a smooth (logistic) curve with its own delay and
    depth, trembles slightly while holding, stretches a little more during the
    lift (the object's weight) and opens again.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration_s * fs))) / fs
    raw = np.empty((n_sensors, t.size))
    for c in range(n_sensors):
        baseline = 300.0 + 40.0 * c
        depth = 260.0 + 60.0 * rng.random()
        close_at = 0.15 * duration_s + 0.03 * c
        open_at = 0.8 * duration_s + 0.02 * c
        closing = 1.0 / (1.0 + np.exp(-(t - close_at) / 0.06))
        opening = 1.0 / (1.0 + np.exp(-(t - open_at) / 0.08))
        lift = 0.12 * np.exp(-0.5 * ((t - 0.55 * duration_s) / (0.08 * duration_s)) ** 2)
        tremor = 0.01 * np.sin(2 * np.pi * 9.0 * t + rng.random() * 6.3)
        shape = closing * (1.0 - opening) * (1.0 + lift + tremor)
        raw[c] = baseline + depth * shape + rng.normal(0.0, 2.0, t.size)
    return raw


def plot_encoding(raw: np.ndarray, fs: float, path, seed: int = 0, title: str = "") -> Path:
    """Encode one trial (channels, samples) and write a PNG of length, rates and spikes."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    raw = np.asarray(raw, dtype=np.float64)
    spikes, stats = encode(raw[None], fs, seed=seed, return_stats=True)
    grid, _ = resample(raw[None], fs)
    grid = grid[0]
    cal = stats.calibration
    stream = SpindleStream(cal, seed=seed)
    stream.reset(grid[:, 0], 0)
    ia, ii = stream.rates(grid)
    length, _ = calibrate(grid, cal[:, 0:1], cal[:, 1:2], stream.params.length_range)
    t = np.arange(grid.shape[1]) * 1e-3
    n_ch = raw.shape[0]
    colors = plt.cm.tab10(np.arange(n_ch))

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True,
                             gridspec_kw=dict(height_ratios=[1, 1.3, 1.3]))
    for c in range(n_ch):
        axes[0].plot(t, length[c], color=colors[c], lw=1.2, label=f"sensor {c}")
        axes[1].plot(t, ia[c], color=colors[c], lw=1.2)
        axes[1].plot(t, ii[c], color=colors[c], lw=1.0, ls="--")
    axes[0].set_ylabel("length (L0)")
    axes[0].legend(loc="center right", fontsize=8)
    axes[1].set_ylabel("rate (pps)")
    axes[1].plot([], [], color="k", lw=1.2, label="Ia (primary)")
    axes[1].plot([], [], color="k", lw=1.0, ls="--", label="II (secondary)")
    axes[1].legend(loc="upper right", fontsize=8)
    for ch in range(2 * n_ch):
        times = t[spikes[0, ch]]
        axes[2].vlines(times, ch + 0.6, ch + 1.4, color=colors[ch // 2], lw=0.6)
    axes[2].set_yticks(np.arange(1, 2 * n_ch + 1))
    axes[2].set_yticklabels([f"{'Ia' if ch % 2 == 0 else 'II'} {ch // 2}" for ch in range(2 * n_ch)],
                            fontsize=8)
    axes[2].set_ylim(0.3, 2 * n_ch + 0.7)
    axes[2].invert_yaxis()
    axes[2].set_ylabel("spikes")
    axes[2].set_xlabel("time (s)")
    fig.suptitle(title or f"{n_ch} sensors at {fs:g} Hz -> {2 * n_ch} spindle afferents "
                          f"(gamma_dynamic = gamma_static = 70 pps)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, path)


def plot_population_raster(raw: np.ndarray, spikes: np.ndarray, fs: float, population: Population, path,
                           sensor_names=None, title: str = "") -> Path:
    """One trial's readings (C, samples) next to its population raster (2CN, steps), as a PNG.

    The raster's rows follow the layout of ``population`` (sensor, then spindle,
    then Ia/II), grouped by sensor; each sensor's reading is drawn beside its rows.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    raw = np.asarray(raw, dtype=np.float64)
    n_ch = raw.shape[0]
    n = population.n
    if spikes.shape[0] != population.n_outputs(n_ch):
        raise ValueError(f"spikes have {spikes.shape[0]} channels, the layout of {n_ch} sensors x {n} "
                         f"spindles has {population.n_outputs(n_ch)}")
    names = list(sensor_names) if sensor_names is not None else [f"sensor {c}" for c in range(n_ch)]
    t_raw = np.arange(raw.shape[1]) / fs
    t = np.arange(spikes.shape[1]) * 1e-3
    colors = plt.cm.tab10(np.arange(n_ch))
    fig, axes = plt.subplots(n_ch, 2, figsize=(11, 1.0 + 0.32 * spikes.shape[0]), sharex=True,
                             gridspec_kw=dict(width_ratios=[1, 2.2]), squeeze=False)
    for c in range(n_ch):
        ax_r, ax_s = axes[c]
        ax_r.plot(t_raw, raw[c], color=colors[c], lw=1.0)
        ax_r.set_ylabel(names[c], fontsize=8)
        labels = []
        for j in range(n):
            for a, aff in enumerate(("Ia", "II")):
                row = 2 * j + a
                ch = population.channel(c, j, aff)
                ax_s.vlines(t[spikes[ch]], row + 0.1, row + 0.9, lw=0.5,
                            color=colors[c] if a == 0 else 0.55 * colors[c] + 0.45)
                labels.append(f"s{j} {aff}" if n > 1 else aff)
        ax_s.set_yticks(np.arange(2 * n) + 0.5)
        ax_s.set_yticklabels(labels, fontsize=6)
        ax_s.set_ylim(2 * n, 0)
    axes[0, 0].set_title("sensor reading", fontsize=9)
    axes[0, 1].set_title(f"spindle afferents ({n} spindle{'s' if n > 1 else ''} per sensor, "
                         f"gamma_spread {population.gamma_spread[0]:g}/{population.gamma_spread[1]:g} pps)",
                         fontsize=9)
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, path)


def plot_population(raw: np.ndarray, fs: float, path, afferents_per_sensor: int = 4, gamma_spread=20.0,
                    seed: int = 0, title: str = "") -> Path:
    """Encode one trial (channels, samples) with a population per sensor and plot its raster."""
    raw = np.asarray(raw, dtype=np.float64)
    population = Population(afferents_per_sensor, gamma_spread)
    spikes = encode(raw[None], fs, seed=seed, afferents_per_sensor=population.n,
                    gamma_spread=population.gamma_spread)[0]
    return plot_population_raster(raw, spikes, fs, population, path, title=title)


def save_figure(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG atomically (:func:`lava_proprio.atomic.save_figure`)."""
    return atomic_save_figure(fig, path, dpi=110)


def run_encoder_demo(out_dir) -> Path:
    """Encode a generated grasp profile (4 sensors, 350 Hz, 4 s) and plot it.

    Returns the path of ``out_dir/encoder_demo.png``.
    """
    fs = 350.0
    raw = grasp_profile(duration_s=4.0, fs=fs, n_sensors=4, seed=0)
    return plot_encoding(raw, fs, Path(out_dir) / "encoder_demo.png", seed=0)
