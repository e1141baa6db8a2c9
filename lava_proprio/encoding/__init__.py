"""Muscle-spindle encoding of proprioceptive readings (Mileusnic et al. 2006).

Batch API::

    from lava_proprio.encoding import encode, spindle_rates, SpindleParams
    spikes = encode(raw, fs=350.0)          # (trials, 2 * channels, steps) bool

Streaming (one 1 ms step at a time): :class:`SpindleStream`. Lava:
:class:`SpindleEncoder` (imported lazily, it pulls in lava). Channel layout:
``2c`` = Ia of sensor ``c``, ``2c + 1`` = II of sensor ``c``. See
docs/encoding.md.
"""

from lava_proprio.encoding.batch import ClippingWarning, EncodeStats, encode, spindle_rates
from lava_proprio.encoding.conditioning import calibration_from_data, resample_indices
from lava_proprio.encoding.params import LENGTH_RANGE, FibreParams, SpindleParams
from lava_proprio.encoding.stream import SpindleStream, trial_rng

__all__ = [
    "ClippingWarning", "EncodeStats", "FibreParams", "LENGTH_RANGE", "SpindleEncoder",
    "SpindleParams", "SpindleStream", "calibration_from_data", "encode", "resample_indices",
    "spindle_rates", "trial_rng",
]


def __getattr__(name):
    if name == "SpindleEncoder":
        from lava_proprio.encoding.spindle_encoder import SpindleEncoder
        return SpindleEncoder
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
