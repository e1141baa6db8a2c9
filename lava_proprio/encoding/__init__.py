"""Muscle-spindle encoding of proprioceptive readings (Mileusnic et al. 2006).

Batch API::

    from lava_proprio.encoding import encode, spindle_rates, SpindleParams
    spikes = encode(raw, fs=350.0)          # (trials, 2 * channels, steps) bool
    spikes = encode(raw, 350.0, afferents_per_sensor=4, gamma_spread=20.0)  # (trials, 2 * C * 4, steps)

Streaming (one 1 ms step at a time): :class:`SpindleStream`. Lava:
:class:`SpindleEncoder` (imported lazily, it pulls in lava). Channel layout
(:class:`Population`): ``2 * (c * N + j)`` = Ia of spindle ``j`` of sensor
``c``, the next channel its II; one spindle per sensor: ``2c`` Ia, ``2c + 1``
II. See docs/encoding.md.
"""

from lava_proprio.encoding.batch import ClippingWarning, EncodeStats, encode, encode_draws, spindle_rates
from lava_proprio.encoding.conditioning import calibration_from_data, resample_indices
from lava_proprio.encoding.params import LENGTH_RANGE, FibreParams, SpindleParams
from lava_proprio.encoding.population import Population
from lava_proprio.encoding.stream import SpindleStream, trial_rng, trial_rngs

__all__ = [
    "ClippingWarning", "EncodeStats", "FibreParams", "LENGTH_RANGE", "Population", "SpindleEncoder",
    "SpindleParams", "SpindleStream", "calibration_from_data", "encode", "encode_draws", "resample_indices",
    "spindle_rates", "trial_rng", "trial_rngs",
]


def __getattr__(name):
    if name == "SpindleEncoder":
        from lava_proprio.encoding.spindle_encoder import SpindleEncoder
        return SpindleEncoder
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
