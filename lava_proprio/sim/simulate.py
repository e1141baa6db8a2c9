"""Simulated datasets: many exploration trials of many objects, written as one HDF5 file."""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from multiprocessing import get_context
from pathlib import Path

import mujoco
import numpy as np

from lava_proprio.sim.hand import SENSOR_FINGERS, HandParams
from lava_proprio.sim.objects import default_table_path, load_object_table, select_objects
from lava_proprio.sim.protocol import Protocol
from lava_proprio.sim.scene import build_scene
from lava_proprio.sim.sensor import StretchSensorModel
from lava_proprio.sim.trial import AFTER_OPEN_S, MAX_OBJECT_SPEED, TrialRunner, Variation, make_variation, simulation_rng

# The dataset format's channel convention: the finger carrying the sensor (data/format.py).
CHANNEL_NAMES = list(SENSOR_FINGERS)

# Per-process cache of compiled scenes (one per object): compiling costs more than a trial.
_RUNNERS: dict = {}
_TABLE: dict = {}
_VARIATION: list = [Variation()]


class SimulationUnstable(RuntimeError):
    """Trials of a simulated dataset became unstable; ``trials`` lists (object, trial, reasons)."""

    def __init__(self, trials, seed):
        self.trials, self.seed = list(trials), int(seed)
        lines = [f"  {name} trial {trial}: {'; '.join(why)}" for name, trial, why in self.trials]
        super().__init__(
            f"{len(self.trials)} simulated trial(s) (seed {seed}) became unstable; nothing was written. "
            "Rerun one with TrialRunner(build_scene(load_object_table()[name]))"
            ".run(simulation_rng(seed, name, trial), full=True):\n" + "\n".join(lines))


def _runner(name: str) -> TrialRunner:
    if name not in _RUNNERS:
        _RUNNERS[name] = TrialRunner(build_scene(_TABLE[name]), variation=_VARIATION[0])
    return _RUNNERS[name]


def _init_worker(table_path, variation=Variation()):
    _TABLE.clear()
    _TABLE.update(load_object_table(table_path))
    _VARIATION[0] = variation
    _RUNNERS.clear()


def _run_task(task):
    name, trial, seed = task
    # the whole exploration, so that every trial's put-down and release are checked too
    res = _runner(name).run(simulation_rng(seed, name, trial), full=True)
    return name, trial, res.readings, res.instabilities


def simulate_dataset(out, trials_per_object: int = 100, seed: int = 0, workers: int = 2, objects=None,
                     progress: bool = True, object_table=None, variation=None) -> str:
    """Simulate the active exploration of every object and write the dataset.

    Parameters
    ----------
    out : path of the HDF5 file (written atomically through ``lava_proprio.data.write_dataset``).
    trials_per_object : trials of each object.
    seed : master seed; trial k of object o uses a generator seeded by (seed, o, k), so the
        result does not depend on ``workers``.
    workers : processes (1: run in this process).
    objects : names of objects from the table (default: all, in table order).
    progress : show a tqdm progress bar.
    object_table : path of an object table (default: the packaged ``objects.json``).
    variation : the trial-to-trial spread: None (a robot-driven rig's, :class:`Variation`'s
        defaults), a :class:`Variation`, or a mapping of its fields to numbers that replace the
        defaults, e.g. ``{"timing": 0.1, "timing_max": 0.3, "delay_s": 0.5}`` for the pace of a
        hand moved by a person. The file records it (``settings["variation"]``).

    Returns
    -------
    str : the path written.

    Raises
    ------
    SimulationUnstable
        if any trial raised a MuJoCo warning, became non-finite or flung its object
        faster than ``MAX_OBJECT_SPEED`` anywhere in its whole exploration (restore, put
        down and opening included). Every trial is still simulated, so the error names
        all unstable trials (object, trial index, reason); no file is written. Each
        trial is reproducible alone from (seed, object, trial).
    """
    from lava_proprio.atomic import check_output
    from lava_proprio.errors import whole_number
    from lava_proprio.data import write_dataset

    trials_per_object = whole_number(trials_per_object, "trials_per_object")
    workers = whole_number(workers, "workers")
    variation = make_variation(variation)
    check_output(out)  # before hours of simulation, not after
    table_path = str(object_table or default_table_path())
    table = load_object_table(table_path)
    chosen = select_objects(table, objects)
    if not chosen:
        raise ValueError("objects: the list of objects to simulate is empty")
    names = [o.name for o in chosen]
    tasks = [(n, k, int(seed)) for n in names for k in range(int(trials_per_object))]
    protocol = Protocol()
    raw = np.empty((len(tasks), len(CHANNEL_NAMES), protocol.n_samples), np.float32)
    index = {(n, k): i for i, (n, k, _) in enumerate(tasks)}
    unstable = []
    bar = pool = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), desc="simulate", unit="trial")
    try:
        if int(workers) == 1:
            _init_worker(table_path, variation)
            results = map(_run_task, tasks)
        else:
            pool = get_context("fork").Pool(int(workers), initializer=_init_worker,
                                           initargs=(table_path, variation))
            # object-major tasks, small chunks: each worker compiles few scenes
            results = pool.imap_unordered(_run_task, tasks, chunksize=4)
        for name, trial, readings, why in results:
            if why:
                unstable.append((name, trial, why))
                if bar is not None:
                    bar.write(f"unstable: {name} trial {trial}: {'; '.join(why)}")
            raw[index[(name, trial)]] = readings
            if bar is not None:
                bar.update(1)
        if pool is not None:
            pool.close()
            pool.join()
            pool = None
    finally:
        if pool is not None:  # an error or an interrupt: stop the workers, write nothing
            pool.terminate()
            pool.join()
        if bar is not None:
            bar.close()
    if unstable:
        raise SimulationUnstable(sorted(unstable, key=lambda u: index[u[:2]]), seed)
    labels = np.repeat(np.arange(len(names)), int(trials_per_object))
    settings = {
        "generator": "lava_proprio.sim",
        "trials_per_object": int(trials_per_object), "seed": int(seed), "workers": int(workers),
        "protocol": asdict(protocol), "hand": asdict(HandParams()),
        "sensor": asdict(StretchSensorModel()), "variation": asdict(variation),
        "objects": {o.name: {"ycb_id": o.ycb_id, "published": o.published, "mass": o.mass,
                             "friction": o.friction, "contact": o.contact, "geoms": list(o.geoms)}
                    for o in chosen},
        "object_table": os.path.basename(table_path),
        "mujoco_version": mujoco.__version__,
        "mujoco_warnings": 0,  # a trial with any warning fails the run
        "simulated": f"the whole exploration of every trial and {AFTER_OPEN_S} s after the hand opened; "
                     f"every trial free of MuJoCo warnings and of object speeds above {MAX_OBJECT_SPEED} m/s",
        "calibration": "per-channel min and max of all readings in this file",
        "units": "mm of sensor stretch",
    }
    attrs = {"kind": "simulated", "settings": settings, "mujoco_version": mujoco.__version__,
             "seed": int(seed), "trials_per_object": int(trials_per_object)}
    return str(write_dataset(Path(out), raw, labels, protocol.sample_rate_hz, names,
                             channel_names=CHANNEL_NAMES, attrs=attrs))
