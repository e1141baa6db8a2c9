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
