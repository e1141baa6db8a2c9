"""Stopping a Lava graph safely, also after a process in it has failed."""

from __future__ import annotations

__all__ = ["stop_graph"]


def stop_graph(proc) -> None:
    """Stop the runtime of the graph ``proc`` belongs to, even after a failed run.

    In lava-nc 0.10.0, after a ProcessModel raised (Lava's ``run`` then raises
    "RuntimeError: 1 Exception(s) occurred"), the runtime service and all models
    have already ended, but ``Runtime.stop()`` still sends STOP and waits for an
    answer that never comes: ``proc.stop()`` hangs. This detects that case (no
    runtime actor is alive any more), marks the runtime as not started, and lets
    ``stop()`` release the shared memory and the watchdogs. Use it in the
    ``finally`` of any graph with a :class:`~lava_proprio.sensors.SensorSource`.
    """
    runtime = getattr(proc, "runtime", None)
    if runtime is None:
        return
    infra = getattr(runtime, "_messaging_infrastructure", None)
    actors = list(getattr(infra, "actors", []) or [])
    if getattr(runtime, "_is_started", False) and actors and not any(_alive(a) for a in actors):
        runtime._is_started = False
    proc.stop()


def _alive(actor) -> bool:
    try:
        return actor.is_alive()
    except ValueError:  # a joined and closed multiprocessing.Process
        return False
