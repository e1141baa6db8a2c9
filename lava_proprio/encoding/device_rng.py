"""The sensor board's Poisson generator, in Python: xoshiro128+ with SplitMix64 seeding.

The firmware (firmware/core/lp_rng.c) draws its spikes from this generator so
that a PC can reproduce them: given the board's rates, :class:`DeviceRNG`
passed to :func:`~lava_proprio.encoding.stream.poisson_spikes` (or
``SpindleStream(generator="device")``) gives the same uniforms in the same
order (per step: Ia_0, II_0, Ia_1, II_1, ...).

* xoshiro128+ 1.0 (Blackman and Vigna 2018): state s0..s3 (uint32); output
  s0 + s3; then t = s1 << 9, s2 ^= s0, s3 ^= s1, s1 ^= s2, s0 ^= s3, s2 ^= t,
  s3 = rotl(s3, 11).
* uniform: (output >> 8) * 2**-24, 24 random bits, exact in float32 and float64.
* seed: SplitMix64 of the key ``seed << 32 | trial`` gives two 64-bit words
  a, b; s = (low a, high a, low b, high b).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DeviceRNG"]

_M32 = 0xFFFFFFFF
_M64 = 0xFFFFFFFFFFFFFFFF


def _splitmix64(x: int) -> tuple:
    x = (x + 0x9E3779B97F4A7C15) & _M64
    z = x
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
    return x, z ^ (z >> 31)


class DeviceRNG:
    """xoshiro128+ of the board, seeded by ``(seed, trial)`` (both uint32).

    Has the one method of ``numpy.random.Generator`` that the encoder uses,
    :meth:`random`.
    """

    def __init__(self, seed: int, trial: int = 0):
        for name, v in (("seed", seed), ("trial", trial)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= _M32:
                raise ValueError(f"DeviceRNG: {name} must be an int in 0..2**32-1, got {v!r}")
        key = (int(seed) << 32) | int(trial)
        key, a = _splitmix64(key)
        _, b = _splitmix64(key)
        self.state = [a & _M32, a >> 32, b & _M32, b >> 32]

    def next_u32(self) -> int:
        """The next 32-bit output."""
        s0, s1, s2, s3 = self.state
        result = (s0 + s3) & _M32
        t = (s1 << 9) & _M32
        s2 ^= s0
        s3 ^= s1
        s1 ^= s2
        s0 ^= s3
        s2 ^= t
        s3 = ((s3 << 11) | (s3 >> 21)) & _M32
        self.state = [s0, s1, s2, s3]
        return result

    def random(self, size=None):
        """Uniforms in [0, 1) (24 bits each), filled in C order, as float64."""
        if size is None:
            return (self.next_u32() >> 8) * 2.0 ** -24
        shape = (size,) if isinstance(size, (int, np.integer)) else tuple(size)
        n = int(np.prod(shape, dtype=np.int64))
        out = np.fromiter((self.next_u32() >> 8 for _ in range(n)), dtype=np.float64, count=n)
        return (out * 2.0 ** -24).reshape(shape)
