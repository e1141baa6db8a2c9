"""Keep freed tensor memory mapped (glibc malloc tuning).

A forward and backward pass of a 400-neuron SLAYER layer over 6000 steps
allocates dozens of tensors of ~300 MB. glibc serves every allocation above
32 MB with a fresh ``mmap`` and unmaps it on free, so each of them is
faulted in again page by page (and zeroed by the kernel): on a small VM this
costs about as much as the arithmetic. :func:`reuse_freed_memory` makes
glibc serve them from its heap and keep freed memory for reuse
(``M_MMAP_MAX = 0``, a 2 GB ``M_TRIM_THRESHOLD``), which removes the page
faults after the first batch at the price of not returning up to 2 GB of
freed memory to the system while the process lives. :func:`restore` sets
glibc's default values back. Nothing happens on non-glibc systems.
"""

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
# glibc's defaults (malloc/malloc.c): DEFAULT_TRIM_THRESHOLD, DEFAULT_MMAP_MAX
_DEFAULTS = {_M_TRIM_THRESHOLD: 128 * 1024, _M_MMAP_MAX: 65536}
_TUNED = {_M_TRIM_THRESHOLD: 2 ** 31 - 1, _M_MMAP_MAX: 0}

_state = {'tuned': False}


def _mallopt():
    if not sys.platform.startswith('linux'):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6')
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return None
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return mallopt


def reuse_freed_memory():
    """Tune glibc malloc to keep large freed blocks; True if done."""
    mallopt = _mallopt()
    if mallopt is None:
        return False
    ok = all(mallopt(param, value) == 1 for param, value in _TUNED.items())
    _state['tuned'] = _state['tuned'] or ok
    return ok


def restore():
    """Set glibc's default trim threshold and mmap count back (glibc's
    dynamic mmap threshold stays off once any value was set)."""
    if not _state['tuned']:
        return
    mallopt = _mallopt()
    if mallopt is not None:
        for param, value in _DEFAULTS.items():
            mallopt(param, value)
    _state['tuned'] = False


def is_tuned():
    """Whether :func:`reuse_freed_memory` is in effect."""
    return _state['tuned']
