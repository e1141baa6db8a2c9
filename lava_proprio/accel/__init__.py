"""Compiled CPU kernels for lava-dl SLAYER's neuron dynamics.

lava-dl 0.6.0 runs the leaky-integrator (CUBA current and voltage) and
resonator (RF, RF-Izhikevich) dynamics on the CPU as Python loops over time
steps; its fast kernels are CUDA only. :func:`enable` swaps the CPU loop
functions that lava-dl's autograd Functions call (``_li_dynamics_fwd``,
``_li_dynamics_bwd`` in ``slayer.neuron.dynamics.leaky_integrator`` and
``_res_dynamics_fwd``, ``_res_dynamics_bwd`` in
``slayer.neuron.dynamics.resonator``) for numba-compiled ones that give
bit-identical results, and with them the other CPU passes that dominate a
training step once those are fast: the dense synapse's forward on binary
spikes (event driven, exact), the spike function and its surrogate gradient
(fused) and the one-step axonal shift. It also keeps freed tensor memory
mapped for reuse (:mod:`lava_proprio.accel.memory`). Every SLAYER block and
neuron built on these (``slayer.block.cuba``, ``slayer.block.rf_iz``, ``rf``,
``alif``, ...) then runs fast on CPU tensors with no change to user code.
CUDA tensors never reach the dynamics functions (lava-dl sends them to its
own CUDA kernels), and every replacement passes what it does not cover
(CUDA tensors, other dtypes, graded spikes, ...) to lava-dl's original code.

Examples
--------
>>> from lava_proprio import accel
>>> accel.enable()                # training does this by default
True
>>> with accel.disabled():        # lava-dl's own code, temporarily
...     pass
>>> accel.disable()

Set ``LAVA_PROPRIO_ACCEL=0`` in the environment to keep :func:`enable` a
no-op (for example to time or debug lava-dl's reference path), and
``LAVA_PROPRIO_ACCEL_MALLOC=0`` to leave glibc's malloc settings alone.
"""

import contextlib
import importlib
import os
import threading

__all__ = ['enable', 'disable', 'is_enabled', 'disabled', 'env_allows']

_SLAYER = 'lava.lib.dl.slayer.'
# (lava-dl module, class in it or None, attribute, our module, our function)
_TARGETS = (
    ('neuron.dynamics.leaky_integrator', None, '_li_dynamics_fwd',
     'dynamics', 'li_dynamics_fwd'),
    ('neuron.dynamics.leaky_integrator', None, '_li_dynamics_bwd',
     'dynamics', 'li_dynamics_bwd'),
    ('neuron.dynamics.leaky_integrator', '_LIDynamics', 'backward',
     'dynamics', 'li_function_backward'),
    ('neuron.dynamics.resonator', None, '_res_dynamics_fwd',
     'dynamics', 'res_dynamics_fwd'),
    ('neuron.dynamics.resonator', None, '_res_dynamics_bwd',
     'dynamics', 'res_dynamics_bwd'),
    ('neuron.dynamics.resonator', '_ResDynamics', 'backward',
     'dynamics', 'res_function_backward'),
    ('synapse.layer', 'Dense', 'forward', 'synapse', 'dense_forward'),
    ('spike.spike', 'Spike', 'forward', 'spike', 'spike_forward'),
    ('spike.spike', 'Spike', 'backward', 'spike', 'spike_backward'),
    ('utils.time.shift', None, '_shift_group', 'spike', 'shift_group'),
)

_lock = threading.RLock()
_enabled = False
# (owner object, attribute) -> the exact object found there before enable()
_saved = {}


def env_allows():
    """False when the environment variable ``LAVA_PROPRIO_ACCEL`` is ``0``
    (or ``false``/``off``/``no``)."""
    value = os.environ.get('LAVA_PROPRIO_ACCEL', '1').strip().lower()
    return value not in ('0', 'false', 'off', 'no')


def _owners():
    """(owner, attribute, our module, our function name, key) per target."""
    owners = []
    for module, cls, attr, ours, fn in _TARGETS:
        owner = importlib.import_module(_SLAYER + module)
        if cls is not None:
            owner = getattr(owner, cls)
        key = (cls + '.' if cls else '') + attr
        owners.append((owner, attr, ours, fn, key))
    return owners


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
        replacements = []
        for owner, attr, ours, fn, key in _owners():
            module = importlib.import_module(f'{__name__}.{ours}')
            original = owner.__dict__[attr] if isinstance(owner, type) \
                else getattr(owner, attr)
            _saved[(owner, attr)] = original
            # What our code calls: the plain function behind a staticmethod.
            module.originals[key] = original.__func__ \
                if isinstance(original, staticmethod) else original
            new = getattr(module, fn)
            if isinstance(original, staticmethod):
                new = staticmethod(new)
            replacements.append((owner, attr, new))
        for owner, attr, new in replacements:
            setattr(owner, attr, new)
        if os.environ.get('LAVA_PROPRIO_ACCEL_MALLOC', '1') != '0':
            from . import memory
            memory.reuse_freed_memory()
        _enabled = True
        return True


def disable():
    """Restore lava-dl's original functions exactly (idempotent), and
    glibc's default malloc settings."""
    global _enabled
    with _lock:
        if not _enabled:
            return
        for (owner, attr), original in _saved.items():
            setattr(owner, attr, original)
        _saved.clear()
        from . import memory
        memory.restore()
        _enabled = False


def is_enabled():
    """Whether the compiled kernels are installed."""
    return _enabled


@contextlib.contextmanager
def disabled():
    """Context manager running its body on lava-dl's own CPU code, then
    restoring the previous state."""
    with _lock:
        was_enabled = _enabled
        disable()
    try:
        yield
    finally:
        if was_enabled:
            enable()
