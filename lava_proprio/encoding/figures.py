"""Figures of docs/encoding.md: ``python -m lava_proprio.encoding.figures docs/figures``.

* ``encoding_ramp_hold.png``: ramp-and-hold stretch (0.95 -> 1.08 L0 over
  0.5 s, then hold) for gamma_dynamic = 0, 70, 140 pps (Ia) and
  gamma_static = 0, 70, 140 pps (II);
* ``encoding_example.png``: an encoded grasp-like profile (4 sensors, 350 Hz);
* ``encoding_population.png``: the same profile with 4 spindles per sensor
  (gamma_spread 20 pps): each sensor's reading next to its 8 afferents.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from lava_proprio.encoding.batch import spindle_rates
from lava_proprio.encoding.demo import grasp_profile, plot_encoding, plot_population, save_figure


def ramp_hold_figure(path) -> Path:
    """Ia for three gamma_dynamic values and II for three gamma_static values."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(3000) * 1e-3
    length = np.where(t < 0.5, 0.95, np.where(t < 1.0, 0.95 + 0.13 * (t - 0.5) / 0.5, 1.08))
    gammas = np.array([0.0, 70.0, 140.0])
    ia, _ = spindle_rates(np.broadcast_to(length, (3, t.size)), gamma_dynamic=gammas)
    _, ii = spindle_rates(np.broadcast_to(length, (3, t.size)), gamma_static=gammas)
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.5), sharex=True,
                             gridspec_kw=dict(height_ratios=[0.7, 1.3, 1.3]))
    axes[0].plot(t, length, color="k")
    axes[0].set_ylabel("length (L0)")
    shades = plt.cm.viridis([0.1, 0.5, 0.85])
    for k, g in enumerate(gammas):
        axes[1].plot(t, ia[k], color=shades[k], label=f"gamma_dynamic = {g:g} pps")
        axes[2].plot(t, ii[k], color=shades[k], label=f"gamma_static = {g:g} pps")
    axes[1].set_ylabel("Ia rate (pps)")
    axes[1].set_title("primary (gamma_static = 70 pps)", fontsize=9)
    axes[2].set_ylabel("II rate (pps)")
    axes[2].set_title("secondary (gamma_dynamic = 70 pps)", fontsize=9)
    for ax in axes[1:]:
        ax.legend(fontsize=8, loc="upper right")
        ax.axvspan(0.5, 1.0, color="0.92", zorder=0)
    axes[2].set_xlabel("time (s)")
    fig.suptitle("Ramp-and-hold stretch, 0.95 -> 1.08 L0 in 0.5 s (shaded: ramp)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lava_proprio.encoding.figures",
                                     description="Write the encoder figures of docs/encoding.md.")
    parser.add_argument("out_dir", type=Path, nargs="?", default=Path("docs/figures"))
    args = parser.parse_args(argv)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    print(ramp_hold_figure(args.out_dir / "encoding_ramp_hold.png"))
    raw = grasp_profile(duration_s=4.0, fs=350.0, n_sensors=4, seed=0)
    print(plot_encoding(raw, 350.0, args.out_dir / "encoding_example.png", seed=0,
                        title="Grasp-like profile: 4 sensors at 350 Hz -> 8 afferents "
                              "(gamma 70/70 pps)"))
    print(plot_population(raw, 350.0, args.out_dir / "encoding_population.png", afferents_per_sensor=4,
                          gamma_spread=20.0, seed=0,
                          title="Population coding: 4 sensors x 4 spindles -> 32 afferents "
                                "(gamma 70/70 +- 20 pps)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
