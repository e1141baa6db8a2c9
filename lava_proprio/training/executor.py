"""Where the protocol's independent trainings run: this process, or Ray.

The protocol and the sweep hand :func:`run_tasks` a module-level function and
a list of :class:`Task` (a label and the function's arguments); it returns the
results in task order and calls ``on_result`` on the driver as each lands,
whatever executor ran them. There is no scheduler of our own:

- ``"local"``: one task after another in this process (the default; what
  ``lava-proprio train`` always did).
- ``"ray"``: every task is a Ray task. With no address (and no
  ``RAY_ADDRESS``) an embedded Ray starts on this machine and stops at the
  end; with one it joins that cluster. Ray retries a task whose worker
  died (``max_retries``); a task that raised stops the run with a
  :class:`TaskError` naming the task and the reason, and the other tasks are
  cancelled.

A Ray task sets its torch (and numba) threads to its CPUs, so tasks sharing
a node don't oversubscribe it (the local executor does so only when asked:
by default a local training keeps torch's own thread count). Lava sets the ``'fork'`` start method when it
is imported (lava-dl's SLAYER blocks import it), in the driver and in every
worker that imports this package. Ray workers are processes the raylet
starts with exec, so they inherit nothing from the driver; in a worker,
:func:`prepare_worker` switches the start method to ``'spawn'`` before a task
runs, because a fork under Ray's gRPC threads can deadlock the child. The
tasks only train torch models: no Lava runtime (which needs ``'fork'``) ever
runs in a worker.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

from lava_proprio.errors import positive_number

EXECUTORS = ("local", "ray")


@dataclass
class Task:
    """One independent unit of work: ``fn(*args)`` under a readable label."""

    label: str
    args: tuple = field(default_factory=tuple)


class TaskError(RuntimeError):
    """A task failed for a reason of its own (its exception is ``cause``)."""

    def __init__(self, label: str, cause: BaseException):
        self.label = label
        self.cause = cause
        super().__init__(f"{label} failed: {type(cause).__name__}: {cause}")


def check_executor(executor: str, cpus_per_task: float | None = None, gpus_per_task: float = 0) -> str:
    """``executor`` if known and the per-task resources make sense; a ValueError otherwise."""
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if cpus_per_task is not None:
        positive_number(cpus_per_task, "cpus_per_task")
    none = isinstance(gpus_per_task, (int, float)) and not isinstance(gpus_per_task, bool) and gpus_per_task == 0
    if not none:  # 0, the default, asks for no GPU
        positive_number(gpus_per_task, "gpus_per_task")
    return executor


def set_task_threads(cpus: float) -> int:
    """Limit torch's and numba's threads to a task's CPUs (at least one); returns the count."""
    import torch

    threads = max(1, int(cpus))
    torch.set_num_threads(threads)
    try:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    except ImportError:  # pragma: no cover - numba is a dependency
        pass
    return threads


class task_threads:
    """Context manager: torch's and numba's threads set to ``cpus`` for the block (None: left as they
    are), and restored after."""

    def __init__(self, cpus: float | None):
        self.cpus = cpus

    def __enter__(self):
        import numba
        import torch

        self.saved = torch.get_num_threads(), numba.get_num_threads()
        if self.cpus is not None:
            set_task_threads(self.cpus)
        return self

    def __exit__(self, *exc):
        import numba
        import torch

        torch.set_num_threads(self.saved[0])
        numba.set_num_threads(self.saved[1])
        return False


def prepare_worker(cpus: float) -> None:
    """In a Ray worker, before a task: threads to the task's CPUs, ``'spawn'`` for any child process."""
    import multiprocessing

    set_task_threads(cpus)
    multiprocessing.set_start_method("spawn", force=True)


def _call_in_worker(fn, cpus, *args):
    prepare_worker(cpus)
    return fn(*args)


def run_tasks(
    fn: Callable,
    tasks: Sequence[Task],
    *,
    executor: str = "local",
    address: str | None = None,
    cpus_per_task: float | None = None,
    gpus_per_task: float = 0,
    num_cpus: int | None = None,
    max_retries: int = 3,
    shared=None,
    progress: bool = True,
    desc: str = "tasks",
    on_result: Callable[[Task, object], str | None] | None = None,
    log: Callable[[str], None] = print,
) -> list:
    """Run ``fn(shared, *task.args)`` (``fn(*task.args)`` without ``shared``) for every task.

    Returns the results in task order.

    Parameters
    ----------
    fn : a module-level function (Ray ships it to workers by reference)
    tasks : the work; labels name a task in messages
    executor : ``"local"`` or ``"ray"``
    address : Ray cluster to join (default ``RAY_ADDRESS``, else an
        embedded Ray on this machine)
    cpus_per_task : CPUs of a task, and its torch and numba threads (Ray's
        default 1; the local executor's default leaves torch's own count).
        Torch's CPU sums depend on the thread count: a run reproduces
        another bit for bit when both give their tasks the same count
    gpus_per_task : GPUs of a Ray task (the local executor ignores it)
    num_cpus : CPUs of an embedded Ray (default: all of this machine's)
    max_retries : Ray's retries of a task whose worker or node died
    shared : an object every task gets as its first argument (the dataset);
        Ray stores it once in its object store instead of once per task
    progress : one bar over the tasks
    on_result : called on the driver with each finished task and its result;
        a returned line is printed (above the bar)
    log : where those lines go
    """
    check_executor(executor, cpus_per_task, gpus_per_task)
    from tqdm.auto import tqdm

    tasks = list(tasks)
    lead = () if shared is None else (shared,)
    bar = tqdm(total=len(tasks), desc=desc, unit="task", disable=not progress or not tasks)
    emit = bar.write if (not bar.disable and log is print) else log

    def landed(task, result):
        bar.update(1)
        line = on_result(task, result) if on_result is not None else None
        if line:
            emit(line)

    try:
        if executor == "local" or not tasks:
            results = []
            with task_threads(cpus_per_task):
                for task in tasks:
                    results.append(fn(*lead, *task.args))
                    landed(task, results[-1])
            return results
        return _run_on_ray(fn, tasks, lead, address, ray_task_cpus(cpus_per_task), gpus_per_task, num_cpus,
                           max_retries, landed)
    finally:
        bar.close()


def ray_task_cpus(cpus_per_task: float | None) -> float:
    """A Ray task's CPUs: ``cpus_per_task``, by default 1."""
    return 1 if cpus_per_task is None else cpus_per_task


def ray_address(address: str | None = None) -> str:
    """The cluster to join: ``address``, else ``RAY_ADDRESS``, else ``"local"`` (a new embedded Ray).

    ``ray.init()`` alone would join the last cluster ``ray start`` left on this
    machine; an embedded run asks for its own instead.
    """
    return address or os.environ.get("RAY_ADDRESS") or "local"


def check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """A ConnectionError at once when nothing answers at a ``host:port`` (or ``ray://host:port``)
    cluster address: ``ray.init`` would first wait for the cluster's GCS for a minute or more.
    ``"local"``, ``"auto"`` and other forms are left to Ray."""
    import socket

    target = str(address).split("://", 1)[-1]
    host, sep, port = target.rpartition(":")
    if address in ("local", "auto") or not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise ConnectionError(
            f"cannot join the Ray cluster at {address}: nothing answers at {host or '127.0.0.1'}:{port} ({exc}); "
            "start one there with `ray start --head`, or check --ray-address / RAY_ADDRESS"
        ) from None


class ray_session:
    """Context manager: Ray initialised for the block (and shut down after, if it started it here).

    A Ray already initialised in this process (a notebook, a test fixture) is
    used as it is and left running. Workers' output goes to Ray's log files
    (``/tmp/ray/session_latest/logs`` on each node), not to the driver.
    """

    def __init__(self, address: str | None = None, num_cpus: int | None = None):
        self.address, self.num_cpus, self.started = ray_address(address), num_cpus, False

    def __enter__(self):
        import ray

        if not ray.is_initialized():
            check_reachable(self.address)
            kwargs = {"num_cpus": self.num_cpus} if self.address == "local" else {}
            try:
                ray.init(address=self.address, include_dashboard=False, configure_logging=False,
                         log_to_driver=False, **kwargs)
            except ConnectionError as exc:
                raise ConnectionError(f"cannot join the Ray cluster at {self.address}: {exc}") from None
            self.started = True
        return ray

    def __exit__(self, *exc):
        if self.started:
            import ray

            ray.shutdown()
        return False


def _run_on_ray(fn, tasks, lead, address, cpus_per_task, gpus_per_task, num_cpus, max_retries, landed):
    with ray_session(address, num_cpus) as ray:
        from ray.exceptions import RayError, RayTaskError

        remote = ray.remote(num_cpus=cpus_per_task, num_gpus=gpus_per_task, max_retries=int(max_retries),
                            retry_exceptions=False)(_call_in_worker)
        # an object ref passed as a task's own argument reaches the worker as its value
        lead = tuple(ray.put(obj) for obj in lead)
        refs = {remote.remote(fn, cpus_per_task, *lead, *task.args): i for i, task in enumerate(tasks)}
        results: list = [None] * len(tasks)
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                i = refs[ready[0]]
                try:
                    results[i] = ray.get(ready[0])
                except RayTaskError as err:  # the task raised: its own exception, not Ray's traceback
                    raise TaskError(tasks[i].label, err.cause) from None
                except RayError as err:  # its worker or node died more than max_retries times
                    raise TaskError(tasks[i].label, err) from None
                landed(tasks[i], results[i])
        finally:
            for ref in pending:  # a failure or Ctrl-C: stop what is still running
                ray.cancel(ref, force=True)
        return results


def ray_overhead(n_tasks: int = 20, num_cpus: int | None = None, address: str | None = None) -> dict:
    """Ray's own costs, measured: start-up, and per-task round trip of a no-op task.

    Returns seconds: ``init_s`` (starting the embedded Ray, or joining),
    ``first_task_s`` (the first no-op task: a worker process starts and
    imports), ``task_s`` (a no-op task's round trip once workers are warm,
    mean over ``n_tasks`` in flight together), ``shutdown_s``.
    """
    import ray

    t0 = time.perf_counter()
    session = ray_session(address, num_cpus)
    session.__enter__()
    init_s = time.perf_counter() - t0
    try:
        noop = ray.remote(num_cpus=1)(_noop)
        t0 = time.perf_counter()
        ray.get(noop.remote())
        first_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        ray.get([noop.remote() for _ in range(int(n_tasks))])
        task_s = (time.perf_counter() - t0) / int(n_tasks)
    finally:
        t0 = time.perf_counter()
        session.__exit__(None, None, None)
        shutdown_s = time.perf_counter() - t0
    return {"init_s": init_s, "first_task_s": first_s, "task_s": task_s, "shutdown_s": shutdown_s}


def _noop():
    return None
