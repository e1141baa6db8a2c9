"""Figures of docs/simulator.md: renders of each object in the hand, the protocol timeline
and the four sensor traces per object.

    MUJOCO_GL=osmesa python -m lava_proprio.sim.figures docs/figures

Rendering needs an offscreen OpenGL (OSMesa: Debian's libosmesa6, or EGL); nothing else in
the package or its tests renders.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from lava_proprio.atomic import replace_file, save_figure

os.environ.setdefault("MUJOCO_GL", "osmesa")


def render_phases(obj, name, phases, size=240, seed=0, azimuth=120.0, elevation=-15.0):
    """Images (list of HxWx3 uint8) of one trial at the end of each named phase."""
    import mujoco

    from lava_proprio.sim.protocol import Timeline
    from lava_proprio.sim.scene import build_scene
    from lava_proprio.sim.trial import TrialRunner, simulation_rng

    scene = build_scene(obj)
    runner = TrialRunner(scene)
    rng = simulation_rng(seed, name, 0)
    # boundaries of this trial's jittered protocol: a dry run gives them
    bounds = runner.run(simulation_rng(seed, name, 0), full=True).boundaries
    times = [bounds[p][1] for p in phases]
    renderer = mujoco.Renderer(scene.model, size, size)
    cam = mujoco.MjvCamera()
    cam.distance, cam.azimuth, cam.elevation = 0.42, azimuth, elevation
    images, state = [], {"i": 0}
    timeline = Timeline(runner.protocol)

    def grab(t, data):
        i = state["i"]
        if i < len(times) and t >= times[i]:
            cam.lookat[:] = scene.object_pos + [0.02, 0.0, 0.01 + timeline.height(t)]
            renderer.update_scene(data, cam)
            images.append(renderer.render().copy())
            state["i"] += 1

    runner.run(rng, full=True, callback=grab)
    renderer.close()
    return images


def _save_small(fig, out: Path, dpi: int, colors: int = 96):
    """Save a PNG with a reduced palette (the renders would otherwise be large)."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    buf.seek(0)
    img = Image.open(buf).convert("RGB").quantize(colors=colors)
    replace_file(out, lambda tmp: img.save(tmp, format="PNG", optimize=True))


def figure_objects(out: Path, phases=("strong_hold", "weigh")):
    """Each object at the end of the strong grasp (palm down) and of the weighing (palm up)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lava_proprio.sim.objects import load_object_table

    table = load_object_table()
    cols = 2 * len(phases)
    rows = int(np.ceil(len(table) / 2))
    fig, axes = plt.subplots(rows, cols, figsize=(1.5 * cols, 1.55 * rows))
    for i, (name, obj) in enumerate(table.items()):
        r, c0 = i // 2, (i % 2) * len(phases)
        for j, img in enumerate(render_phases(obj, name, phases, size=180)):
            ax = axes[r, c0 + j]
            ax.imshow(img)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_title(f"{name.replace('_', ' ')}: {phases[j].replace('_', ' ')}", fontsize=6)
    fig.tight_layout(pad=0.2)
    _save_small(fig, out, dpi=90)
    plt.close(fig)


def figure_timeline(out: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lava_proprio.sim.protocol import PHASES, Protocol, Timeline

    p = Protocol()
    tl = Timeline(p)
    t = np.linspace(0, p.total_s, 2000)
    fig, axes = plt.subplots(3, 1, figsize=(7, 3.6), sharex=True, gridspec_kw={"height_ratios": [1.4, 1, 1]})
    axes[0].plot(t, tl.motor(t), color="k")
    axes[0].set_ylabel("motor\n(x full)")
    axes[1].plot(t, 100 * tl.height(t), color="C0")
    axes[1].set_ylabel("lift (cm)")
    axes[2].plot(t, np.rad2deg(tl.roll(t)), color="C1")
    axes[2].set_ylabel("turn (deg)")
    axes[2].set_xlabel("time from the grasp command (s)")
    for name, (s, e) in tl.b.items():
        if name == "delay" or e <= s:
            continue
        for ax in axes:
            ax.axvspan(s, e, color="0.9" if PHASES.index(name) % 2 else "1.0", zorder=0)
        axes[0].text((s + e) / 2, 1.25, name.replace("_", "\n"), ha="center", va="bottom", fontsize=6)
    for ax in axes:
        ax.axvline(p.record_s, color="r", lw=1)
    axes[0].set_ylim(0, 1.75)
    axes[2].text(p.record_s + 0.05, -150, "recording\nends", color="r", fontsize=7)
    fig.tight_layout()
    save_figure(fig, out, dpi=90)


def figure_traces(out: Path, trials=3):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lava_proprio.sim.hand import SENSOR_FINGERS
    from lava_proprio.sim.objects import load_object_table
    from lava_proprio.sim.scene import build_scene
    from lava_proprio.sim.trial import TrialRunner, simulation_rng

    table = load_object_table()
    fig, axes = plt.subplots(2, 5, figsize=(12, 4.5), sharex=True, sharey=True)
    for ax, (name, obj) in zip(axes.ravel(), table.items()):
        runner = TrialRunner(build_scene(obj))
        for k in range(trials):
            res = runner.run(simulation_rng(0, name, k))
            ts = np.arange(res.readings.shape[1]) / 350.0
            for c in range(4):
                ax.plot(ts, res.readings[c], color=f"C{c}", lw=0.6, alpha=0.8,
                        label=SENSOR_FINGERS[c] if k == 0 else None)
        ax.set_title(name.replace("_", " "), fontsize=9)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("stretch (mm)")
    axes[0, 0].legend(fontsize=6, loc="upper left")
    fig.tight_layout()
    save_figure(fig, out, dpi=80)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else "docs/figures")
    out.mkdir(parents=True, exist_ok=True)
    figure_timeline(out / "sim_timeline.png")
    figure_traces(out / "sim_traces.png")
    figure_objects(out / "sim_objects.png")
    for f in sorted(out.glob("sim_*.png")):
        print(f, f.stat().st_size // 1024, "KB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
