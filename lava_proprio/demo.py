"""The main job behind ``make demo``: the whole system of the paper on the simulated default.

Each stage is one ``lava-proprio`` command, printed before it runs, so what the
demo does is exactly what a user types (the README's command-line quick start is
this list). Stages whose output already exists are reused unless ``--fresh``; a
stage that runs again (a dataset encoded with other settings) makes the later ones
run again.

Stages: simulate -> encode -> train (all five models) -> export (netx) ->
verify (torch vs Lava) -> run (live decisions on test trials through the Lava
graph). Results land in ``runs/demo/``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from lava_proprio.atomic import write_json, write_text

#: The demo's dataset and deployment sizes. It trains with the ``cpu`` preset (the library's
#: default network, 40 epochs; docs/training.md), so that the whole demo ends within 15 minutes
#: on a 2-core CPU machine (the paper: 100 trials per object, 1000 epochs, 5 repeats, on a GPU).
#: Stage times: docs/benchmarks.md.
DEMO_DEFAULTS = dict(
    trials_per_object=20,
    # population coding: four muscle spindles per sensor, their fusimotor drives spread over
    # +-20 pps (docs/encoding.md); four independent afferent pairs carry more of a sensor's
    # signal than one (docs/training.md, "The default network and why")
    afferents_per_sensor=4,
    gamma_spread=20.0,
    verify_trials=8,
    run_trials=3,
    # two single-threaded trainings at once on an embedded Ray (docs/scale.md): the two SNNs
    # train side by side, in about 60 % of the time one after another with two threads each
    executor="ray",
)
#: ``lava-proprio train`` options the demo passes only when given (otherwise the preset's).
TRAIN_OVERRIDES = {"epochs": int, "repeats": int, "hidden": str}


class StageError(RuntimeError):
    """A demo stage failed; the message names the stage and why."""


@dataclass
class Stage:
    """One demo stage: a ``lava-proprio`` command line and a test of whether its output exists.

    ``argv`` may be a callable, for stages whose arguments come from an earlier
    stage's output (the test trials of the split).
    """

    name: str
    argv_spec: list[str] | Callable[[], list[str]]
    done: Callable[[], bool] = field(default=lambda: False)

    @property
    def argv(self) -> list[str]:
        return self.argv_spec() if callable(self.argv_spec) else list(self.argv_spec)

    @property
    def command(self) -> str:
        try:
            argv = self.argv
        except (OSError, ValueError, KeyError):  # depends on a stage that has not run yet
            return f"lava-proprio {self.name} ... (arguments from earlier stages)"
        return "lava-proprio " + " ".join(shlex.quote(a) for a in argv)


def _test_trials(run_dir: Path, n: int) -> str:
    """The first ``n`` test trials of the run's split, as a trial list for ``--source``."""
    from lava_proprio.training.run_dir import RunDir

    return ",".join(str(i) for i in RunDir(run_dir).test_indices()[:n])


def _dataset_state(path: Path) -> str:
    """'missing' (or unreadable: redo it), 'raw' or 'encoded'."""
    from lava_proprio.data import DatasetFile

    try:
        return "encoded" if DatasetFile(path).has_spikes else "raw"
    except Exception:  # a missing or broken file is simply not done
        return "missing"


def _encoded_as(path: Path, afferents_per_sensor: int, gamma_spread: float) -> bool:
    """Whether the dataset holds spikes of this encoder population (an older demo's may not)."""
    from lava_proprio.data import DatasetFile

    try:
        enc = DatasetFile(path).encoder or {}
    except Exception:  # missing, broken or not encoded: not done
        return False
    spread = np.atleast_1d(np.asarray(enc.get("gamma_spread", 0.0), dtype=float))
    return int(enc.get("afferents_per_sensor", 1)) == int(afferents_per_sensor) and bool(
        np.allclose(spread, float(gamma_spread)))


def _complete_run(run_dir: Path) -> bool:
    """Whether the run's results.json holds every model of the protocol."""
    from lava_proprio.models import MODEL_KEYS
    from lava_proprio.training.run_dir import RunDir

    try:
        results = RunDir(run_dir).read_results()
        return all(k in results for k in MODEL_KEYS)
    except Exception:
        return False


def demo_stages(data: Path, out: Path, trials_per_object: int, verify_trials: int, run_trials: int,
                seed: int = 0, epochs: int | None = None, repeats: int | None = None,
                hidden: str | None = None, executor: str = "local", afferents_per_sensor: int = 1,
                gamma_spread: float = 0.0) -> list[Stage]:
    """The demo as a list of ``lava-proprio`` commands (what the README shows)."""
    overrides = [a for name, value in (("--epochs", epochs), ("--repeats", repeats), ("--hidden", hidden))
                 if value is not None for a in (name, str(value))]
    if executor != "local":
        overrides += ["--executor", executor, "--cpus-per-task", "1"]
    model = out / "hybrid.net"
    population = [] if int(afferents_per_sensor) == 1 and not gamma_spread else [
        "--afferents-per-sensor", str(int(afferents_per_sensor)), "--gamma-spread", f"{float(gamma_spread):g}"]
    return [
        Stage("simulate", ["simulate", "--out", str(data), "--trials-per-object", str(trials_per_object),
                           "--seed", str(seed), "--workers", "2"],
              done=lambda: _dataset_state(data) != "missing"),
        Stage("encode", ["encode", str(data), *population],
              done=lambda: _encoded_as(data, afferents_per_sensor, gamma_spread)),
        Stage("train", ["train", str(data), "--model", "all", "--preset", "cpu", *overrides, "--seed", str(seed),
                        "--out", str(out)],
              done=lambda: _complete_run(out)),
        Stage("export", ["export", str(out), "--out", str(model)], done=lambda: model.exists()),
        Stage("verify", ["verify", str(model), str(out), str(data), "--trials", str(verify_trials)]),
        Stage("run", lambda: ["run", str(model), "--source", f"file:{data}:{_test_trials(out, run_trials)}"]),
    ]


def run_stage(stage: Stage, fresh: bool, log=print) -> float | None:
    """Run one stage through the CLI in this process; raise StageError on failure.

    Returns the stage's seconds, or None when its output was reused.
    """
    from lava_proprio.cli import main as cli_main

    if not fresh and stage.done():
        log(f"\n[{stage.name}] reusing what is there (pass --fresh to redo): {stage.command}")
        return None
    log(f"\n[{stage.name}] $ {stage.command}", flush=True)
    start = time.perf_counter()
    try:
        code = cli_main(stage.argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code if isinstance(exc.code, int) else 2
    except Exception as exc:  # noqa: BLE001 - report which stage broke, then re-raise as ours
        raise StageError(f"stage '{stage.name}' failed: {type(exc).__name__}: {exc}") from exc
    if code:
        raise StageError(f"stage '{stage.name}' failed with exit code {code} (command: {stage.command})")
    seconds = time.perf_counter() - start
    log(f"[{stage.name}] done in {seconds:.1f} s", flush=True)
    return seconds


README_MARKERS = ("<!-- demo-results:start -->", "<!-- demo-results:end -->")


def update_readme(run_dir: Path, readme: Path = Path("README.md"),
                  figures: Path = Path("docs/figures")) -> Path:
    """Copy the demo's Table III and accuracy-over-time figure into the README.

    The section between the ``demo-results`` markers is replaced by the run's
    ``results.md`` (its table and accuracy-over-time rows) and its stage times,
    and ``accuracy_over_time.png`` is copied to ``docs/figures/``; nothing in
    the README is then written by hand.
    """
    results_md = run_dir / "results.md"
    if not results_md.exists():
        raise FileNotFoundError(f"{results_md}: run the demo first")
    text = readme.read_text()
    start, end = README_MARKERS
    if start not in text or end not in text:
        raise ValueError(f"{readme}: the markers {start} ... {end} are missing")
    figures.mkdir(parents=True, exist_ok=True)
    png = figures / "demo_accuracy_over_time.png"
    shutil.copyfile(run_dir / "accuracy_over_time.png", png)
    body = results_md.read_text().strip()
    body = body.replace("\n# ", "\n#### ").replace("\n## ", "\n#### ")
    if body.startswith("# "):
        body = "#### " + body[2:]
    times_path = run_dir / "demo_times.json"
    if times_path.exists():
        times = json.loads(times_path.read_text())
        body += "\n\nStage times (s): " + ", ".join(
            f"{k} {v}" if v is not None else f"{k} reused from an earlier run" for k, v in times.items()) + "."
    body += f"\n\n![Accuracy over time]({png.as_posix()})"
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    write_text(readme, f"{head}{start}\n{body}\n{end}{tail}")  # the README is never half-written
    return readme


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m lava_proprio.demo",
        description="The whole pipeline of the paper on the simulated default dataset.")
    parser.add_argument("--out", type=Path, default=Path("runs/demo"), help="run directory (default runs/demo)")
    parser.add_argument("--data", type=Path, default=Path("datasets/ycb10-demo.h5"),
                        help="dataset file, simulated if missing (default datasets/ycb10-demo.h5)")
    for key, value in DEMO_DEFAULTS.items():
        parser.add_argument("--" + key.replace("_", "-"), type=type(value), default=value,
                            help=f"default {value}")
    for key, kind in TRAIN_OVERRIDES.items():
        parser.add_argument("--" + key, type=kind, default=None, help="override the cpu preset's")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fresh", action="store_true",
                        help="redo every stage (removes the run directory and the dataset first)")
    parser.add_argument("--dry-run", action="store_true", help="print the commands only")
    parser.add_argument("--update-readme", action="store_true",
                        help="copy the finished run's table and figure into README.md (maintainers)")
    args = parser.parse_args(argv)
    if args.update_readme:
        try:
            print(f"updated {update_readme(args.out)}")
        except (OSError, ValueError) as exc:
            print(f"demo --update-readme: error: {exc}", file=sys.stderr)
            return 1
        return 0

    stages = demo_stages(args.data, args.out, seed=args.seed,
                         **{key: getattr(args, key) for key in (*DEMO_DEFAULTS, *TRAIN_OVERRIDES)})
    if args.dry_run:
        for stage in stages:
            print(stage.command)
        return 0
    if args.fresh:
        shutil.rmtree(args.out, ignore_errors=True)
        args.data.unlink(missing_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    args.data.parent.mkdir(parents=True, exist_ok=True)

    times = {}
    total = time.perf_counter()
    try:
        redo = args.fresh
        for stage in stages:
            if redo and not args.fresh and stage.name == "train" and args.out.exists() and any(args.out.iterdir()):
                # the dataset changed under the run: keep the old run beside, train afresh
                old = args.out.with_name(args.out.name + ".old")
                shutil.rmtree(old, ignore_errors=True)
                args.out.rename(old)
                args.out.mkdir(parents=True)
                print(f"\n[train] the dataset was made again: the earlier run was moved to {old}")
            times[stage.name] = run_stage(stage, redo)
            redo = redo or times[stage.name] is not None  # what a redone stage makes, later stages read
    except StageError as exc:
        print(f"\ndemo failed: {exc}", file=sys.stderr)
        return 1
    times["total"] = time.perf_counter() - total
    rounded = {k: None if v is None else round(v, 1) for k, v in times.items()}  # None: reused
    write_json(args.out / "demo_times.json", rounded, indent=2)

    print("\nDemo finished in {:.1f} min. Results in {}:".format(times["total"] / 60, args.out))
    for name in ("results.md", "results.json", "accuracy_over_time.png", "hybrid.net"):
        path = args.out / name
        if path.exists():
            print(f"  {path}")
    results_md = args.out / "results.md"
    if results_md.exists():
        print("\n" + results_md.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
