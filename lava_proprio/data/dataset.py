"""The in-memory dataset: :class:`ProprioData` and the validation every reader and writer applies.

Field names live in :mod:`lava_proprio.data.format`; the layout on disk is in
docs/dataset-format.md. Errors name the file, field and trial at fault.
"""

from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass, field

import numpy as np

from lava_proprio.data import format as F
from lava_proprio.data.channels import spike_layout
from lava_proprio.errors import InputError

# the rest is the data package's own: the validation and helpers its writer, reader and appender share
__all__ = ["ProprioData", "pack_spikes", "unpack_spikes"]


@dataclass
class ProprioData:
    """One dataset held in memory.

    Attributes
    ----------
    raw : ndarray, float32, (N, C, S)
        Sensor readings; trial ``i`` is valid for ``raw[i, :, :lengths[i]]``, the
        rest is padding (the trial's last reading, held).
    labels : ndarray, int64, (N,)
        Class index of each trial into ``label_names``.
    sample_rate_hz : float
        Rate of the readings.
    label_names : list of str
        Class names, index = label.
    channel_names : list of str
        One name per sensor channel.
    calibration : ndarray, float64, (C, 2)
        Minimum and maximum reading of each channel (mapped by the encoder onto
        [0.95, 1.08] L0).
    lengths : ndarray, int64, (N,)
        Valid samples per trial.
    spikes : ndarray of bool, (N, 2CM, T), or None
        Encoded spikes in the layout of ``encoder["layout"]`` (:attr:`spike_layout`;
        M spindles per sensor; M = 1: channel 2c = Ia of sensor c, 2c+1 = II), if present.
    spike_lengths : ndarray, int64, (N,), or None
        Valid 1 ms steps per trial of ``spikes``.
    encoder : dict or None
        How the spikes were made (``params``, ``seed``, gammas, calibration).
    attrs : dict
        Provenance: ``kind``, ``created``, ``settings`` (a dict) and any user
        attributes.
    path : str or None
        The file this was read from.
    """

    raw: np.ndarray
    labels: np.ndarray
    sample_rate_hz: float
    label_names: list
    channel_names: list
    calibration: np.ndarray
    lengths: np.ndarray
    spikes: np.ndarray | None = None
    spike_lengths: np.ndarray | None = None
    encoder: dict | None = None
    attrs: dict = field(default_factory=dict)
    path: str | None = None

    @property
    def n_trials(self) -> int:
        return int(self.raw.shape[0])

    @property
    def n_channels(self) -> int:
        return int(self.raw.shape[1])

    @property
    def n_classes(self) -> int:
        return len(self.label_names)

    @property
    def spike_layout(self) -> dict | None:
        """The spikes' channel layout (:func:`lava_proprio.data.channels.spike_layout`); None without spikes."""
        if self.spikes is None:
            return None
        return spike_layout(self.encoder, self.n_channels, self.spikes.shape[1], self.path)

    def trial(self, index: int) -> np.ndarray:
        """The valid readings of one trial, (C, lengths[index])."""
        return self.raw[index, :, : int(self.lengths[index])]

    def durations_ms(self) -> np.ndarray:
        """Duration of each trial in ms (whole 1 ms steps, floored, as the encoder counts them)."""
        from lava_proprio.timebase import grid_steps

        return grid_steps(self.lengths, self.sample_rate_hz)


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second (the files' created/modified stamps)."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def pack_spikes(spikes: np.ndarray) -> np.ndarray:
    """Bit-pack boolean spikes (..., T) along time: uint8 (..., ceil(T/8)), big bit order."""
    return np.packbits(np.asarray(spikes, dtype=bool), axis=-1, bitorder="big")


def unpack_spikes(packed: np.ndarray, n_steps: int) -> np.ndarray:
    """Inverse of :func:`pack_spikes`: bool (..., n_steps)."""
    return np.unpackbits(packed, axis=-1, count=int(n_steps), bitorder="big").astype(bool)


def dataset_error(path, what: str) -> InputError:
    """The error every dataset check raises: ``"<file>: <what is wrong, naming field/trial/channel>"``.

    An :class:`~lava_proprio.errors.InputError` (a ValueError) carrying ``path``.
    """
    return InputError(what, path=path)


def as_names(names, n: int, default_prefix: str, path, fieldname: str) -> list:
    """``n`` names as str (``<prefix><k>`` when None), or a dataset_error naming ``fieldname``."""
    if names is None:
        return [f"{default_prefix}{i}" for i in range(n)]
    names = [str(x) for x in names]
    if len(names) != n:
        raise dataset_error(path, f"field '{fieldname}' has {len(names)} names, expected {n}")
    if len(set(names)) != len(names):
        raise dataset_error(path, f"field '{fieldname}' has duplicate names: {names}")
    return names


def stack_trials(raw, lengths, path):
    """Accept (N, C, S) with optional lengths, or a sequence of (C, S_i) arrays."""
    if not isinstance(raw, (list, tuple)):
        arr = np.asarray(raw)
        if arr.ndim != 3:
            raise dataset_error(path, f"field 'raw' must be (trials, channels, samples), got shape {arr.shape}")
        n, c, s = arr.shape
        if lengths is None:
            lengths = np.full(n, s, dtype=np.int64)
        return arr.astype(np.float32, copy=False), np.asarray(lengths)
    trials = [np.asarray(t) for t in raw]
    if not trials:
        raise dataset_error(path, "field 'raw' has no trials")
    for i, t in enumerate(trials):
        if t.ndim != 2:
            raise dataset_error(path, f"field 'raw', trial {i}: must be (channels, samples), got shape {t.shape}")
        if t.shape[0] != trials[0].shape[0]:
            raise dataset_error(path, f"field 'raw', trial {i}: has {t.shape[0]} channels, trial 0 has "
                              f"{trials[0].shape[0]}")
    own = np.array([t.shape[1] for t in trials], dtype=np.int64)
    if lengths is not None and not np.array_equal(np.asarray(lengths), own):
        raise dataset_error(path, "field 'lengths' disagrees with the lengths of the trials given as a list")
    arr = np.zeros((len(trials), trials[0].shape[0], int(own.max())), dtype=np.float32)
    for i, t in enumerate(trials):
        arr[i, :, : t.shape[1]] = t
    return arr, own


def as_integers(values, path, fieldname: str) -> np.ndarray:
    """``values`` as int64, or a dataset_error naming ``fieldname`` when they are not whole numbers."""
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise dataset_error(path, f"field '{fieldname}' must be 1-D (one per trial), got shape {arr.shape}")
    if arr.dtype.kind in "iu":
        return arr.astype(np.int64)
    if arr.dtype.kind in "fb" and np.all(np.isfinite(arr)) and np.all(np.mod(arr, 1) == 0):
        return arr.astype(np.int64)
    raise dataset_error(path, f"field '{fieldname}' must hold integers, got {arr.dtype}: {arr[:5].tolist()}")


def pad_hold(raw: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Fill each trial's padding with its last valid reading (a held sensor)."""
    s = raw.shape[2]
    for i, n in enumerate(lengths):
        n = int(n)
        if 0 < n < s:
            raw[i, :, n:] = raw[i, :, n - 1 : n]
    return raw


def check_readings_finite(raw, lengths, path, first: int = 0):
    """Raise an InputError naming the trial, channel and sample of the first NaN/inf reading.

    A reading beyond float32's range counts too (a file stores float32: it would become inf).
    Trials are numbered from ``first``.
    """
    for i, n in enumerate(lengths):
        bad = ~(np.abs(raw[i, :, : int(n)]) <= np.finfo(np.float32).max)
        if bad.any():
            ch, k = np.argwhere(bad)[0]
            raise InputError(f"non-finite reading ({raw[i, ch, k]}) at sample {k}", path=path, field=F.RAW,
                             trial=first + i, channel=int(ch))


def data_calibration(raw, lengths) -> np.ndarray:
    """Per-channel (min, max) of all readings within the trials' lengths: float64 (C, 2)."""
    c = raw.shape[1]
    lo = np.full(c, np.inf)
    hi = np.full(c, -np.inf)
    for i, n in enumerate(lengths):
        t = raw[i, :, : int(n)]
        lo = np.minimum(lo, t.min(axis=1))
        hi = np.maximum(hi, t.max(axis=1))
    return np.stack([lo, hi], axis=1).astype(np.float64)


def validate_data(d: ProprioData, path, check_values: bool = True) -> None:
    """Check shapes, ranges and consistency; raise ValueError naming file, field, trial."""
    raw = d.raw
    if raw.ndim != 3:
        raise dataset_error(path, f"field 'raw' must be 3-D (trials, channels, samples), got shape {raw.shape}")
    n, c, s = raw.shape
    if n == 0 or c == 0 or s == 0:
        raise dataset_error(path, f"field 'raw' is empty, shape {raw.shape}")
    F.check_sample_rate(d.sample_rate_hz, path)
    if d.labels.shape != (n,):
        raise dataset_error(path, f"field 'labels' has shape {d.labels.shape}, expected ({n},) (one per trial)")
    if d.lengths.shape != (n,):
        raise dataset_error(path, f"field 'lengths' has shape {d.lengths.shape}, expected ({n},) (one per trial)")
    if len(d.channel_names) != c:
        raise dataset_error(path, f"field 'channel_names' has {len(d.channel_names)} names, 'raw' has {c} channels")
    if not d.label_names:
        raise dataset_error(path, "field 'label_names' is empty")
    for fieldname, names in ((F.LABEL_NAMES, d.label_names), (F.CHANNEL_NAMES, d.channel_names)):
        kinds = sorted({type(x).__name__ for x in names if not isinstance(x, str)})
        if kinds:
            raise dataset_error(path, f"field '{fieldname}' must hold strings, got {', '.join(kinds)}: "
                                      f"{list(names)[:8]}")
        if len(set(names)) != len(names):
            twice = sorted({x for x in names if list(names).count(x) > 1})
            raise dataset_error(path, f"field '{fieldname}' has duplicate names: {twice}")
    for i in range(n):
        if not 0 <= d.labels[i] < len(d.label_names):
            raise dataset_error(path, f"field 'labels', trial {i}: label {d.labels[i]} is outside the class list "
                              f"(0..{len(d.label_names) - 1})")
        if not 1 <= d.lengths[i] <= s:
            raise dataset_error(path, f"field 'lengths', trial {i}: length {d.lengths[i]} outside 1..{s} "
                              f"(the padded sample axis of 'raw')")
    if s / d.sample_rate_hz > F.MAX_TRIAL_S:
        raise dataset_error(path, f"field 'raw': {s} samples at {d.sample_rate_hz:g} Hz last "
                                  f"{s / d.sample_rate_hz:g} s, longer than the longest supported trial "
                                  f"({F.MAX_TRIAL_S:g} s)")
    cal = d.calibration
    if cal.shape != (c, 2):
        raise dataset_error(path, f"field 'calibration' has shape {cal.shape}, expected ({c}, 2) (min, max per channel)")
    for ch in range(c):
        if not np.all(np.isfinite(cal[ch])) or cal[ch, 0] > cal[ch, 1]:
            raise dataset_error(path, f"field 'calibration', channel {ch} ({d.channel_names[ch]}): "
                              f"need finite min <= max, got {cal[ch].tolist()}")
    if d.spikes is not None:
        sp = d.spikes
        width = spike_layout(d.encoder, c, path=path)["channels"]  # 2 C x spindles per sensor
        if sp.ndim != 3 or sp.shape[0] != n or sp.shape[1] != width:
            if sp.ndim == 3 and sp.shape[0] == n:
                spike_layout(d.encoder, c, sp.shape[1], path)  # raises, naming the layout
            raise dataset_error(path, f"field 'spikes' has shape {sp.shape}, expected ({n}, {width}, steps)")
        sl = d.spike_lengths
        if sl is None or sl.shape != (n,):
            raise dataset_error(path, f"field '{F.SPIKES_LENGTHS}' must have shape ({n},)")
        for i in range(n):
            if not 0 <= sl[i] <= sp.shape[2]:
                raise dataset_error(path, f"field '{F.SPIKES_LENGTHS}', trial {i}: {sl[i]} outside 0..{sp.shape[2]}")
    if check_values:
        check_readings_finite(raw, d.lengths, path)


def attr_value(v):
    """An attribute value as HDF5 stores it (dicts and lists as JSON, None as ``"null"``)."""
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True)
    if v is None:
        return "null"
    return v


def decode_text(v):
    """An HDF5 value as Python (bytes -> str, numpy scalars -> Python scalars)."""
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.generic):
        return v.item()
    return v
