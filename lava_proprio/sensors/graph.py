"""Running and stopping a Lava graph safely: after a process in it has failed, and on Ctrl-C."""

from __future__ import annotations

import threading

from lava_proprio.atomic import interrupts_held

__all__ = ["run_steps", "stop_graph", "STOP_TIMEOUT_S"]

#: Longest :func:`stop_graph` waits for Lava's runtime to stop before it kills its processes.
STOP_TIMEOUT_S = 15.0


def run_steps(proc, num_steps: int, run_cfg) -> None:
    """Run the graph of ``proc`` for ``num_steps`` steps; Ctrl-C stops it cleanly.

    Lava compiles the graph and forks its processes in the first ``run``; here
    that happens with Ctrl-C held, so the forked processes ignore it and a
    Ctrl-C (even one sent to the whole process group, as a terminal does)
    raises KeyboardInterrupt in this process only, while it waits for the
    steps. The caller then stops the graph with :func:`stop_graph` (in a
    ``finally``), which ends every process of it.

    Parameters
    ----------
    proc : lava Process
        Any process of the graph.
    num_steps : int
        Steps to run.
    run_cfg : RunConfig
        The run configuration (used when the graph is compiled).

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, also one that came while the graph was being compiled and started.
    RuntimeError
        Lava's, when a process of the graph failed.
    """
    from lava.magma.core.run_conditions import RunSteps

    with interrupts_held():
        proc.run(condition=RunSteps(num_steps=int(num_steps), blocking=False), run_cfg=run_cfg)
    proc.wait()


def stop_graph(proc, timeout_s: float = STOP_TIMEOUT_S) -> None:
    """Stop the runtime of the graph ``proc`` belongs to, even after a failed or interrupted run.

    In lava-nc 0.10.0, after a ProcessModel raised (Lava's ``run`` then raises
    "RuntimeError: 1 Exception(s) occurred"), the runtime service and all models
    have already ended, but ``Runtime.stop()`` still sends STOP and waits for an
    answer that never comes: ``proc.stop()`` hangs. This detects that case (no
    runtime actor is alive any more), marks the runtime as not started, and lets
    ``stop()`` release the shared memory and the watchdogs. Use it in the
    ``finally`` of any graph with a :class:`~lava_proprio.sensors.SensorSource`.

    A Ctrl-C while it stops is held until the graph has stopped (then raised),
    so that no process of the graph is left behind; and should the runtime not
    answer within ``timeout_s``, its processes are killed and ChildProcessError
    says so.
    """
    runtime = getattr(proc, "runtime", None)
    if runtime is None:
        return
    infra = getattr(runtime, "_messaging_infrastructure", None)
    actors = list(getattr(infra, "actors", []) or [])
    if getattr(runtime, "_is_started", False) and actors and not any(_alive(a) for a in actors):
        runtime._is_started = False
    with interrupts_held():
        failed = []

        def stop():
            try:
                proc.stop()
            except BaseException as exc:  # noqa: BLE001 - raised again in the caller's thread
                failed.append(exc)

        # In a thread, so that a runtime that never answers cannot hang the caller.
        worker = threading.Thread(target=stop, name="lava-proprio-stop", daemon=True)
        worker.start()
        worker.join(timeout_s)
        if worker.is_alive():
            _kill(actors)
            # The stuck stop() never returns; a second one (and Lava's own on garbage collection)
            # must not wait for an answer again, only release the shared memory and watchdogs.
            runtime._is_started = False
            cleanup = threading.Thread(target=stop, name="lava-proprio-cleanup", daemon=True)
            cleanup.start()
            cleanup.join(timeout_s)
            # an OSError, so that the command line prints it as one line
            failed = [ChildProcessError(f"the Lava runtime did not stop within {timeout_s:g} s; "
                                        "its processes were killed")]
    if failed:
        raise failed[0]


def _kill(actors) -> None:
    import multiprocessing

    for actor in actors:
        if _alive(actor):
            try:
                actor.kill()   # SIGKILL: ends a stopped or stuck process too
            except (OSError, ValueError):
                pass
    for actor in actors:
        try:
            # multiprocessing's join: Lava's SystemProcess.join takes no timeout
            multiprocessing.Process.join(actor, 1.0)
        except (OSError, ValueError, AssertionError):
            pass


def _alive(actor) -> bool:
    try:
        return actor.is_alive()
    except ValueError:  # a joined and closed multiprocessing.Process
        return False
