"""Names and constants of the lava-proprio HDF5 dataset format (docs/dataset-format.md).

Kept in one place so that the writer, the reader, the validation messages and the
docs agree on every field name.
"""

FORMAT_NAME = "lava-proprio-dataset"
FORMAT_VERSION = 1
#: Versions this code can read.
SUPPORTED_VERSIONS = (1,)

# Root datasets.
RAW = "raw"                      # float32 (N, C, S), padded after each trial's end
LABELS = "labels"                # int64 (N,)
LENGTHS = "lengths"              # int64 (N,), samples per trial
LABEL_NAMES = "label_names"      # utf-8 strings (K,)
CHANNEL_NAMES = "channel_names"  # utf-8 strings (C,)
CALIBRATION = "calibration"      # float64 (C, 2): min, max reading per channel

# Spikes group (optional).
SPIKES = "spikes"
SPIKES_PACKED = "spikes/packed"    # uint8 (N, 2C, ceil(T/8)), np.packbits along time, big bit order
SPIKES_LENGTHS = "spikes/lengths"  # int64 (N,), steps per trial

# Root attributes.
ATTR_FORMAT = "format"
ATTR_VERSION = "format_version"
ATTR_RATE = "sample_rate_hz"
ATTR_KIND = "kind"                  # simulated | recorded | imported
ATTR_CREATED = "created"            # ISO 8601 UTC
ATTR_MODIFIED = "modified"          # ISO 8601 UTC, last append
ATTR_SETTINGS = "settings"          # JSON: generator or recorder settings
ATTR_LIBRARY = "lava_proprio_version"
ATTR_CAL_SOURCE = "calibration_source"  # "data" (min/max of the readings) or "given"

# Spikes group attributes.
ATTR_N_STEPS = "n_steps"
ATTR_BITORDER = "bitorder"
ATTR_ENCODER = "encoder"            # JSON: encoder params, gammas, calibration
ATTR_SEED = "seed"
#: Key of the encoder record saying where the spikes were made: "device" for a board's own
#: (firmware/, stored by ``record --encoding device``); absent for the PC encoder's.
ENCODED_ON = "encoded_on"

KINDS = ("simulated", "recorded", "imported")

#: Channel names: the finger that carries the stretch sensor, the same in simulated and recorded
#: files (``thumb, index, middle, ring`` for the four-sensor hand).
SENSOR_CHANNELS = ("thumb", "index", "middle", "ring")
#: Simulated files written before that convention named their channels ``stretch_thumb`` ...
LEGACY_CHANNEL_PREFIX = "stretch_"


def channel_name(name: str) -> str:
    """A channel name in the current convention (old simulated files' ``stretch_thumb`` -> ``thumb``)."""
    name = str(name)
    return name[len(LEGACY_CHANNEL_PREFIX):] if name.startswith(LEGACY_CHANNEL_PREFIX) else name
#: Attributes that the format itself manages; everything else in ``attrs`` is the user's.
RESERVED_ATTRS = (ATTR_FORMAT, ATTR_VERSION, ATTR_RATE, ATTR_LIBRARY, ATTR_CAL_SOURCE)

#: Supported sample rates of the readings (Hz). Below, one trial of a few samples lasts
#: hours of 1 ms steps (the encoder would allocate gigabytes); above, no stretch sensor
#: reads, and a trial's samples would not fit one storage chunk.
MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 100_000.0
#: Longest supported trial, seconds (3.6 million 1 ms steps).
MAX_TRIAL_S = 3600.0


def check_sample_rate(value, path=None) -> float:
    """``value`` as a float if it is a supported sample rate; else an InputError naming ``path``."""
    from lava_proprio.errors import InputError

    try:
        rate = float(value.decode() if isinstance(value, bytes) else value)
    except (TypeError, ValueError):
        rate = None
    if rate is None or not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        shown = f"{value:g}" if isinstance(value, (int, float)) else repr(value)
        raise InputError(f"must be a number of Hz in {MIN_RATE_HZ:g}..{MAX_RATE_HZ:g}, got {shown}",
                         path=path, field=ATTR_RATE)
    return rate
