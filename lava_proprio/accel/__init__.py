"""Compiled CPU kernels for lava-dl SLAYER's neuron dynamics.

lava-dl 0.6.0 runs the leaky-integrator (CUBA current and voltage) and
resonator (RF, RF-Izhikevich) dynamics on the CPU as Python loops over time
steps; its fast kernels are CUDA only. :func:`enable` swaps the four CPU loop
functions that lava-dl's autograd Functions call (``_li_dynamics_fwd``,
``_li_dynamics_bwd`` in ``slayer.neuron.dynamics.leaky_integrator`` and
``_res_dynamics_fwd``, ``_res_dynamics_bwd`` in
``slayer.neuron.dynamics.resonator``) for numba-compiled ones that give
bit-identical results. Every SLAYER block and neuron built on those dynamics
(``slayer.block.cuba``, ``slayer.block.rf_iz``, ``rf``, ``alif``, ...) then
runs fast on CPU tensors with no change to user code. CUDA tensors never
reach these functions (lava-dl sends them to its own CUDA kernels), and
anything the kernels do not cover is passed on to lava-dl's original code.

Examples
--------
>>> from lava_proprio import accel
>>> accel.enable()                # training does this by default
>>> with accel.disabled():        # lava-dl's own Python loops, temporarily
...     pass
>>> accel.disable()

Set ``LAVA_PROPRIO_ACCEL=0`` in the environment to keep :func:`enable` a
no-op (for example to time or debug lava-dl's reference path).
"""

import contextlib
import os
import threading

__all__ = ['enable', 'disable', 'is_enabled', 'disabled', 'env_allows']

# (module path, function name, replacement name in .dynamics)
_TARGETS = (
    ('lava.lib.dl.slayer.neuron.dynamics.leaky_integrator',
     '_li_dynamics_fwd', 'li_dynamics_fwd'),
    ('lava.lib.dl.slayer.neuron.dynamics.leaky_integrator',
     '_li_dynamics_bwd', 'li_dynamics_bwd'),
    ('lava.lib.dl.slayer.neuron.dynamics.resonator',
     '_res_dynamics_fwd', 'res_dynamics_fwd'),
    ('lava.lib.dl.slayer.neuron.dynamics.resonator',
     '_res_dynamics_bwd', 'res_dynamics_bwd'),
)

_lock = threading.RLock()
_enabled = False


def env_allows():
    """False when the environment variable ``LAVA_PROPRIO_ACCEL`` is ``0``
    (or ``false``/``off``/``no``)."""
    value = os.environ.get('LAVA_PROPRIO_ACCEL', '1').strip().lower()
    return value not in ('0', 'false', 'off', 'no')


def _modules():
    import importlib
    return [importlib.import_module(path) for path, _, _ in _TARGETS]


def enable():
    """Install the compiled kernels into lava-dl (idempotent).

    Returns
    -------
    bool
        whether the kernels are now installed: False when
        ``LAVA_PROPRIO_ACCEL=0`` keeps them off.
    """
    global _enabled
    if not env_allows():
        return _enabled
    with _lock:
        if _enabled:
            return True
        from . import dynamics
        modules = _modules()
        for module, (_, name, _) in zip(modules, _TARGETS):
            dynamics.originals.setdefault(name, getattr(module, name))
        for module, (_, name, replacement) in zip(modules, _TARGETS):
            setattr(module, name, getattr(dynamics, replacement))
        _enabled = True
        return True


def disable():
    """Restore lava-dl's original functions (idempotent)."""
    global _enabled
    with _lock:
        if not _enabled:
            return
        from . import dynamics
        for module, (_, name, _) in zip(_modules(), _TARGETS):
            setattr(module, name, dynamics.originals[name])
        _enabled = False


def is_enabled():
    """Whether the compiled kernels are installed."""
    return _enabled


@contextlib.contextmanager
def disabled():
    """Context manager running its body on lava-dl's own CPU loops, then
    restoring the previous state."""
    with _lock:
        was_enabled = _enabled
        disable()
    try:
        yield
    finally:
        if was_enabled:
            enable()
