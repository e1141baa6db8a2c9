"""Reading, writing and appending lava-proprio HDF5 dataset files.

The layout is specified in docs/dataset-format.md; field names live in
:mod:`lava_proprio.data.format`. Every write goes to a temporary file in the
target's directory which is flushed, fsync'ed and then renamed over the target
(``os.replace``), so a crash never leaves a half-written file where a good one
was. Appends rebuild the file the same way: a crash during an append leaves the
previous file, with all earlier trials, untouched.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from lava_proprio.atomic import replace_file
from lava_proprio.data import format as F

__all__ = [
    "ProprioData",
    "DatasetFile",
    "write_dataset",
    "write_data",
    "read_dataset",
    "append_trial",
    "pack_spikes",
    "unpack_spikes",
]

_GZIP_LEVEL = 4


# --------------------------------------------------------------------------- data class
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
    spikes : ndarray of bool, (N, 2C, T), or None
        Encoded spikes (channel 2c = Ia of sensor c, 2c+1 = II), if present.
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

    def trial(self, index: int) -> np.ndarray:
        """The valid readings of one trial, (C, lengths[index])."""
        return self.raw[index, :, : int(self.lengths[index])]

    def durations_ms(self) -> np.ndarray:
        """Duration of each trial in ms (whole 1 ms steps, floored, as the encoder counts them)."""
        from lava_proprio.timebase import grid_steps

        return grid_steps(self.lengths, self.sample_rate_hz)


# --------------------------------------------------------------------------- helpers
def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def pack_spikes(spikes: np.ndarray) -> np.ndarray:
    """Bit-pack boolean spikes (..., T) along time: uint8 (..., ceil(T/8)), big bit order."""
    return np.packbits(np.asarray(spikes, dtype=bool), axis=-1, bitorder="big")


def unpack_spikes(packed: np.ndarray, n_steps: int) -> np.ndarray:
    """Inverse of :func:`pack_spikes`: bool (..., n_steps)."""
    return np.unpackbits(packed, axis=-1, count=int(n_steps), bitorder="big").astype(bool)


def _fail(path, what: str) -> ValueError:
    return ValueError(f"{path}: {what}")


def _as_names(names, n: int, default_prefix: str, path, fieldname: str) -> list:
    if names is None:
        return [f"{default_prefix}{i}" for i in range(n)]
    names = [str(x) for x in names]
    if len(names) != n:
        raise _fail(path, f"field '{fieldname}' has {len(names)} names, expected {n}")
    if len(set(names)) != len(names):
        raise _fail(path, f"field '{fieldname}' has duplicate names: {names}")
    return names


def _stack_trials(raw, lengths, path):
    """Accept (N, C, S) with optional lengths, or a sequence of (C, S_i) arrays."""
    if not isinstance(raw, (list, tuple)):
        arr = np.asarray(raw)
        if arr.ndim != 3:
            raise _fail(path, f"field 'raw' must be (trials, channels, samples), got shape {arr.shape}")
        n, c, s = arr.shape
        if lengths is None:
            lengths = np.full(n, s, dtype=np.int64)
        return arr.astype(np.float32, copy=False), np.asarray(lengths)
    trials = [np.asarray(t) for t in raw]
    if not trials:
        raise _fail(path, "field 'raw' has no trials")
    for i, t in enumerate(trials):
        if t.ndim != 2:
            raise _fail(path, f"field 'raw', trial {i}: must be (channels, samples), got shape {t.shape}")
        if t.shape[0] != trials[0].shape[0]:
            raise _fail(path, f"field 'raw', trial {i}: has {t.shape[0]} channels, trial 0 has "
                              f"{trials[0].shape[0]}")
    own = np.array([t.shape[1] for t in trials], dtype=np.int64)
    if lengths is not None and not np.array_equal(np.asarray(lengths), own):
        raise _fail(path, "field 'lengths' disagrees with the lengths of the trials given as a list")
    arr = np.zeros((len(trials), trials[0].shape[0], int(own.max())), dtype=np.float32)
    for i, t in enumerate(trials):
        arr[i, :, : t.shape[1]] = t
    return arr, own


def _as_integers(values, path, fieldname: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise _fail(path, f"field '{fieldname}' must be 1-D (one per trial), got shape {arr.shape}")
    if arr.dtype.kind in "iu":
        return arr.astype(np.int64)
    if arr.dtype.kind in "fb" and np.all(np.isfinite(arr)) and np.all(np.mod(arr, 1) == 0):
        return arr.astype(np.int64)
    raise _fail(path, f"field '{fieldname}' must hold integers, got {arr.dtype}: {arr[:5].tolist()}")


def _pad_hold(raw: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Fill each trial's padding with its last valid reading (a held sensor)."""
    s = raw.shape[2]
    for i, n in enumerate(lengths):
        n = int(n)
        if 0 < n < s:
            raw[i, :, n:] = raw[i, :, n - 1 : n]
    return raw


def _check_finite(raw, lengths, path):
    for i, n in enumerate(lengths):
        bad = ~np.isfinite(raw[i, :, : int(n)])
        if bad.any():
            ch, k = np.argwhere(bad)[0]
            raise _fail(path, f"field 'raw', trial {i}, channel {ch}: non-finite reading "
                              f"({raw[i, ch, k]}) at sample {k}")


def _data_calibration(raw, lengths) -> np.ndarray:
    c = raw.shape[1]
    lo = np.full(c, np.inf)
    hi = np.full(c, -np.inf)
    for i, n in enumerate(lengths):
        t = raw[i, :, : int(n)]
        lo = np.minimum(lo, t.min(axis=1))
        hi = np.maximum(hi, t.max(axis=1))
    return np.stack([lo, hi], axis=1).astype(np.float64)


def _validate(d: ProprioData, path, check_values: bool = True) -> None:
    """Check shapes, ranges and consistency; raise ValueError naming file, field, trial."""
    raw = d.raw
    if raw.ndim != 3:
        raise _fail(path, f"field 'raw' must be 3-D (trials, channels, samples), got shape {raw.shape}")
    n, c, s = raw.shape
    if n == 0 or c == 0 or s == 0:
        raise _fail(path, f"field 'raw' is empty, shape {raw.shape}")
    if not (np.isfinite(d.sample_rate_hz) and d.sample_rate_hz > 0):
        raise _fail(path, f"attribute '{F.ATTR_RATE}' must be a positive number, got {d.sample_rate_hz}")
    if d.labels.shape != (n,):
        raise _fail(path, f"field 'labels' has shape {d.labels.shape}, expected ({n},) (one per trial)")
    if d.lengths.shape != (n,):
        raise _fail(path, f"field 'lengths' has shape {d.lengths.shape}, expected ({n},) (one per trial)")
    if len(d.channel_names) != c:
        raise _fail(path, f"field 'channel_names' has {len(d.channel_names)} names, 'raw' has {c} channels")
    if not d.label_names:
        raise _fail(path, "field 'label_names' is empty")
    for i in range(n):
        if not 0 <= d.labels[i] < len(d.label_names):
            raise _fail(path, f"field 'labels', trial {i}: label {d.labels[i]} is outside the class list "
                              f"(0..{len(d.label_names) - 1})")
        if not 1 <= d.lengths[i] <= s:
            raise _fail(path, f"field 'lengths', trial {i}: length {d.lengths[i]} outside 1..{s} "
                              f"(the padded sample axis of 'raw')")
    cal = d.calibration
    if cal.shape != (c, 2):
        raise _fail(path, f"field 'calibration' has shape {cal.shape}, expected ({c}, 2) (min, max per channel)")
    for ch in range(c):
        if not np.all(np.isfinite(cal[ch])) or cal[ch, 0] > cal[ch, 1]:
            raise _fail(path, f"field 'calibration', channel {ch} ({d.channel_names[ch]}): "
                              f"need finite min <= max, got {cal[ch].tolist()}")
    if d.spikes is not None:
        sp = d.spikes
        if sp.ndim != 3 or sp.shape[0] != n or sp.shape[1] != 2 * c:
            raise _fail(path, f"field 'spikes' has shape {sp.shape}, expected ({n}, {2 * c}, steps)")
        sl = d.spike_lengths
        if sl is None or sl.shape != (n,):
            raise _fail(path, f"field '{F.SPIKES_LENGTHS}' must have shape ({n},)")
        for i in range(n):
            if not 0 <= sl[i] <= sp.shape[2]:
                raise _fail(path, f"field '{F.SPIKES_LENGTHS}', trial {i}: {sl[i]} outside 0..{sp.shape[2]}")
    if check_values:
        _check_finite(raw, d.lengths, path)


def _attr_value(v):
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True)
    if v is None:
        return "null"
    return v


def _decode(v):
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.generic):
        return v.item()
    return v


# --------------------------------------------------------------------------- writing
def write_dataset(path, raw, labels, sample_rate_hz, label_names, channel_names=None,
                  calibration=None, lengths=None, attrs=None) -> str:
    """Write a dataset file atomically (temporary file, then ``os.replace``).

    Parameters
    ----------
    path : str or Path
        Target file; replaced only once the new file is complete and flushed.
    raw : array (N, C, S) or sequence of (C, S_i) arrays
        Sensor readings. A sequence may hold trials of different lengths.
    labels : array of int (N,)
        Class index of each trial.
    sample_rate_hz : float
        Rate of the readings (the paper's ESP32: 350 Hz).
    label_names : sequence of str
        Class names; ``labels`` index into it.
    channel_names : sequence of str, optional
        One per channel; default ``ch0, ch1, ...``.
    calibration : array (C, 2), optional
        Per-channel (min, max) reading. Default: the min and max of the data
        (recorded as ``calibration_source = "data"``).
    lengths : array of int (N,), optional
        Valid samples per trial of a padded ``raw``; default all ``S``.
    attrs : dict, optional
        Provenance: ``kind`` (simulated, recorded, imported; default imported),
        ``settings`` (a dict, stored as JSON), ``created`` (default now) and any
        other attributes (scalars and strings; dicts and lists are stored as JSON).

    Returns
    -------
    str
        The path written.
    """
    raw, lengths = _stack_trials(raw, lengths, path)
    labels = _as_integers(labels, path, "labels")
    lengths = _as_integers(lengths, path, "lengths")
    try:
        sample_rate_hz = float(sample_rate_hz)
    except (TypeError, ValueError):
        raise _fail(path, f"attribute '{F.ATTR_RATE}' must be a positive number, got {sample_rate_hz!r}") from None
    n, c, _ = raw.shape
    if isinstance(label_names, str):
        raise _fail(path, f"field 'label_names' must be a sequence of names, got the string {label_names!r}")
    label_names = list(label_names)
    label_names = _as_names(label_names, len(label_names), "class", path, "label_names")
    channel_names = _as_names(channel_names, c, "ch", path, "channel_names")
    attrs = dict(attrs or {})
    if calibration is None:
        # Validate lengths before looking at the data inside them.
        _validate(ProprioData(raw, labels.astype(np.int64), float(sample_rate_hz), label_names, channel_names,
                              np.zeros((c, 2)), lengths), path, check_values=True)
        cal = _data_calibration(raw, lengths)
        attrs.setdefault(F.ATTR_CAL_SOURCE, "data")
    else:
        cal = np.asarray(calibration, dtype=np.float64)
        attrs.setdefault(F.ATTR_CAL_SOURCE, "given")
    data = ProprioData(
        raw=np.array(raw, dtype=np.float32), labels=labels.astype(np.int64),
        sample_rate_hz=float(sample_rate_hz), label_names=label_names, channel_names=channel_names,
        calibration=cal, lengths=lengths, attrs=attrs,
    )
    write_data(path, data)
    return str(path)


def write_data(path, data: ProprioData) -> str:
    """Write a :class:`ProprioData` (spikes included, if any) atomically to ``path``."""
    path = Path(path)
    _validate(data, path)
    attrs = dict(data.attrs)
    kind = attrs.pop(F.ATTR_KIND, "imported")
    if kind not in F.KINDS:
        raise _fail(path, f"attribute '{F.ATTR_KIND}' must be one of {F.KINDS}, got {kind!r}")
    settings = attrs.pop(F.ATTR_SETTINGS, {})
    created = attrs.pop(F.ATTR_CREATED, None) or _now()
    cal_source = attrs.pop(F.ATTR_CAL_SOURCE, "given")
    for k in F.RESERVED_ATTRS:
        attrs.pop(k, None)
    attrs.pop("json_attrs", None)
    attrs.pop(F.ATTR_KIND, None)

    raw = _pad_hold(np.array(data.raw, dtype=np.float32), data.lengths)
    n, c, s = raw.shape

    def fill(tmp):
        import h5py

        with h5py.File(tmp, "w") as h:
            h.attrs[F.ATTR_FORMAT] = F.FORMAT_NAME
            h.attrs[F.ATTR_VERSION] = F.FORMAT_VERSION
            h.attrs[F.ATTR_RATE] = float(data.sample_rate_hz)
            h.attrs[F.ATTR_KIND] = kind
            h.attrs[F.ATTR_CREATED] = str(created)
            h.attrs[F.ATTR_SETTINGS] = json.dumps(settings, sort_keys=True, default=str)
            h.attrs[F.ATTR_CAL_SOURCE] = cal_source
            from lava_proprio import __version__

            h.attrs[F.ATTR_LIBRARY] = __version__
            _write_user_attrs(h, attrs)
            # Trial-indexed datasets are resizable so that append_trial can grow them in place.
            h.create_dataset(F.RAW, data=raw, chunks=(1, c, s), maxshape=(None, c, None), compression="gzip",
                             compression_opts=_GZIP_LEVEL, shuffle=True)
            h.create_dataset(F.LABELS, data=data.labels.astype(np.int64), maxshape=(None,), chunks=(1024,))
            h.create_dataset(F.LENGTHS, data=data.lengths.astype(np.int64), maxshape=(None,), chunks=(1024,))
            strings = h5py.string_dtype("utf-8")
            h.create_dataset(F.LABEL_NAMES, data=np.array(data.label_names, dtype=object), dtype=strings,
                             maxshape=(None,), chunks=(64,))
            h.create_dataset(F.CHANNEL_NAMES, data=np.array(data.channel_names, dtype=object), dtype=strings)
            h.create_dataset(F.CALIBRATION, data=np.asarray(data.calibration, dtype=np.float64))
            if data.spikes is not None:
                g = h.create_group(F.SPIKES)
                t = data.spikes.shape[2]
                packed = pack_spikes(data.spikes)
                g.create_dataset("packed", data=packed, chunks=(1, 2 * c, packed.shape[2]),
                                 compression="gzip", compression_opts=_GZIP_LEVEL)
                g.create_dataset("lengths", data=np.asarray(data.spike_lengths, dtype=np.int64))
                g.attrs[F.ATTR_N_STEPS] = int(t)
                g.attrs[F.ATTR_BITORDER] = "big"
                enc = dict(data.encoder or {})
                g.attrs[F.ATTR_SEED] = int(enc.get("seed", 0))
                g.attrs[F.ATTR_ENCODER] = json.dumps(enc, sort_keys=True, default=_json_default)
            h.flush()

    replace_file(path, fill, make_parents=False)
    return str(path)


def _write_user_attrs(h, attrs: dict) -> None:
    json_attrs = set(json.loads(_decode(h.attrs.get("json_attrs", "[]"))))
    for k, v in attrs.items():
        if isinstance(v, (dict, list, tuple)) or v is None:
            json_attrs.add(k)
        else:
            json_attrs.discard(k)
        h.attrs[k] = _attr_value(v)
    h.attrs["json_attrs"] = json.dumps(sorted(json_attrs))


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if hasattr(o, "__dataclass_fields__"):
        from dataclasses import asdict

        return asdict(o)
    return str(o)


# --------------------------------------------------------------------------- reading
class DatasetFile:
    """An open dataset file with its metadata validated; trials are read on demand.

    Used by :func:`read_dataset`, the torch Dataset and the FileSource, which need
    single trials without loading the whole file.

    Parameters
    ----------
    path : str or Path
        The file.
    """

    def __init__(self, path):
        import h5py

        self.path = str(path)
        if not os.path.exists(self.path):
            raise FileNotFoundError(f"{self.path}: no such file")
        if os.path.isdir(self.path):
            raise ValueError(f"{self.path}: is a directory, not a dataset file")
        if not h5py.is_hdf5(self.path):
            raise ValueError(f"{self.path}: not an HDF5 file (expected a lava-proprio dataset)")
        try:
            self._h = h5py.File(self.path, "r")
        except OSError as exc:
            raise ValueError(f"{self.path}: cannot be opened as HDF5 ({exc})") from exc
        try:
            self._load_meta()
        except BaseException:
            self._h.close()
            raise

    # metadata -----------------------------------------------------------------------------
    def _need(self, name):
        if name not in self._h:
            raise _fail(self.path, f"missing field '{name}'")
        return self._h[name]

    def _load_meta(self):
        h = self._h
        fmt = _decode(h.attrs.get(F.ATTR_FORMAT))
        if fmt != F.FORMAT_NAME:
            raise _fail(self.path, f"not a lava-proprio dataset (attribute '{F.ATTR_FORMAT}' is {fmt!r}, "
                                   f"expected {F.FORMAT_NAME!r})")
        if F.ATTR_VERSION not in h.attrs:
            raise _fail(self.path, f"missing attribute '{F.ATTR_VERSION}'")
        version = int(_decode(h.attrs[F.ATTR_VERSION]))
        if version not in F.SUPPORTED_VERSIONS:
            raise _fail(self.path, f"unknown format version {version} (attribute '{F.ATTR_VERSION}'); this "
                                   f"lava-proprio reads versions {list(F.SUPPORTED_VERSIONS)}")
        self.format_version = version
        if F.ATTR_RATE not in h.attrs:
            raise _fail(self.path, f"missing attribute '{F.ATTR_RATE}'")
        raw = self._need(F.RAW)
        if raw.ndim != 3:
            raise _fail(self.path, f"field 'raw' must be 3-D (trials, channels, samples), got shape {raw.shape}")
        self.raw_shape = tuple(raw.shape)
        self.labels = np.asarray(self._need(F.LABELS)[()]).astype(np.int64)
        self.lengths = np.asarray(self._need(F.LENGTHS)[()]).astype(np.int64)
        self.label_names = [_decode(x) for x in self._need(F.LABEL_NAMES)[()]]
        self.channel_names = [_decode(x) for x in self._need(F.CHANNEL_NAMES)[()]]
        self.calibration = np.asarray(self._need(F.CALIBRATION)[()], dtype=np.float64)
        self.sample_rate_hz = float(_decode(h.attrs[F.ATTR_RATE]))
        self.attrs = self._read_attrs()
        self.has_spikes = F.SPIKES in h
        self.spike_lengths = None
        self.encoder = None
        self.n_steps = None
        if self.has_spikes:
            if "packed" not in h[F.SPIKES]:
                raise _fail(self.path, f"missing field '{F.SPIKES_PACKED}'")
            if "lengths" not in h[F.SPIKES]:
                raise _fail(self.path, f"missing field '{F.SPIKES_LENGTHS}'")
            g = h[F.SPIKES]
            if F.ATTR_N_STEPS not in g.attrs:
                raise _fail(self.path, f"missing attribute '{F.SPIKES}/{F.ATTR_N_STEPS}'")
            self.n_steps = int(_decode(g.attrs[F.ATTR_N_STEPS]))
            n, c, _ = self.raw_shape
            expect = (n, 2 * c, (self.n_steps + 7) // 8)
            if tuple(g["packed"].shape) != expect:
                raise _fail(self.path, f"field '{F.SPIKES_PACKED}' has shape {g['packed'].shape}, expected "
                                       f"{expect} ({n} trials, {2 * c} afferent channels, {self.n_steps} steps)")
            self.spike_lengths = np.asarray(g["lengths"][()]).astype(np.int64)
            self.encoder = json.loads(_decode(g.attrs.get(F.ATTR_ENCODER, "{}")))
            self.encoder.setdefault("seed", int(_decode(g.attrs.get(F.ATTR_SEED, 0))))
        # Shapes and ranges (readings themselves are checked when read).
        probe = ProprioData(
            raw=np.empty(self.raw_shape, dtype=np.float32) if 0 in self.raw_shape else _Shape(self.raw_shape),
            labels=self.labels, sample_rate_hz=self.sample_rate_hz, label_names=self.label_names,
            channel_names=self.channel_names, calibration=self.calibration, lengths=self.lengths,
            spikes=_Shape((self.raw_shape[0], 2 * self.raw_shape[1], self.n_steps)) if self.has_spikes else None,
            spike_lengths=self.spike_lengths,
        )
        _validate(probe, self.path, check_values=False)

    def _read_attrs(self) -> dict:
        h = self._h
        json_attrs = set(json.loads(_decode(h.attrs.get("json_attrs", "[]"))))
        out = {}
        for k, v in h.attrs.items():
            if k in (F.ATTR_FORMAT, F.ATTR_VERSION, F.ATTR_RATE, "json_attrs"):
                continue
            v = _decode(v)
            if k == F.ATTR_SETTINGS or k in json_attrs:
                try:
                    v = json.loads(v)
                except (TypeError, ValueError) as exc:
                    raise _fail(self.path, f"attribute '{k}' is not valid JSON ({exc})") from exc
            elif isinstance(v, np.ndarray):
                v = v.tolist()
            out[k] = v
        return out

    # shape --------------------------------------------------------------------------------
    @property
    def n_trials(self) -> int:
        return self.raw_shape[0]

    @property
    def n_channels(self) -> int:
        return self.raw_shape[1]

    @property
    def n_samples(self) -> int:
        """Padded sample axis length."""
        return self.raw_shape[2]

    # trials -------------------------------------------------------------------------------
    def _index(self, i) -> int:
        i = int(i)
        if not -self.n_trials <= i < self.n_trials:
            raise IndexError(f"{self.path}: trial {i} out of range (file has {self.n_trials} trials)")
        return i % self.n_trials

    def raw_trial(self, i, padded: bool = False) -> np.ndarray:
        """Readings of trial ``i``: (C, lengths[i]) float32, or (C, S) with padding."""
        i = self._index(i)
        n = int(self.lengths[i])
        x = np.asarray(self._h[F.RAW][i, :, :] if padded else self._h[F.RAW][i, :, :n], dtype=np.float32)
        bad = ~np.isfinite(x[:, :n])
        if bad.any():
            ch, k = np.argwhere(bad)[0]
            raise _fail(self.path, f"field 'raw', trial {i}, channel {ch}: non-finite reading at sample {k}")
        return x

    def spike_trial(self, i, padded: bool = True) -> np.ndarray:
        """Spikes of trial ``i``: bool (2C, T), or (2C, spike_lengths[i]) when not padded."""
        if not self.has_spikes:
            raise ValueError(f"{self.path}: has no spikes (run `lava-proprio encode {self.path}` first)")
        i = self._index(i)
        s = unpack_spikes(self._h[F.SPIKES_PACKED][i], self.n_steps)
        return s if padded else s[:, : int(self.spike_lengths[i])]

    def read_raw(self) -> np.ndarray:
        raw = np.asarray(self._h[F.RAW][()], dtype=np.float32)
        _check_finite(raw, self.lengths, self.path)
        return raw

    def read_spikes(self) -> np.ndarray | None:
        if not self.has_spikes:
            return None
        return unpack_spikes(self._h[F.SPIKES_PACKED][()], self.n_steps)

    def close(self):
        try:
            self._h.close()
        except Exception:  # noqa: BLE001 - closing twice or at interpreter exit
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()


class _Shape:
    """Stands in for an array during shape-only validation."""

    def __init__(self, shape):
        self.shape = tuple(shape)
        self.ndim = len(shape)


def read_dataset(path, spikes: bool = True) -> ProprioData:
    """Read and validate a whole dataset file.

    Parameters
    ----------
    path : str or Path
        A file written by :func:`write_dataset` (or any writer of the format).
    spikes : bool
        Load the encoded spikes if present (set False to skip them).

    Returns
    -------
    ProprioData

    Raises
    ------
    ValueError
        The file is not HDF5, not a lava-proprio dataset, of an unknown format
        version, misses a field, or has inconsistent shapes, labels outside the
        class list, bad lengths or non-finite readings; the message names the
        file, the field and the trial.
    FileNotFoundError
        No such file.
    """
    with DatasetFile(path) as f:
        return ProprioData(
            raw=f.read_raw(), labels=f.labels, sample_rate_hz=f.sample_rate_hz,
            label_names=f.label_names, channel_names=f.channel_names, calibration=f.calibration,
            lengths=f.lengths, spikes=f.read_spikes() if spikes else None,
            spike_lengths=f.spike_lengths if spikes else None, encoder=f.encoder if spikes else None,
            attrs=f.attrs, path=str(path),
        )


# --------------------------------------------------------------------------- appending
def append_trial(path, raw_trial, label_name, sample_rate_hz=None, channel_names=None,
                 calibration=None, attrs=None) -> int:
    """Append one trial to a dataset file (creating it if needed), durably.

    The file is copied to a temporary file beside it, the trial is added to the
    copy, which is fsync'ed and renamed over the old file: when this returns the
    trial is on disk, and a crash at any point leaves either the old file or the
    new one, both complete. The cost is one file copy per trial (about 30 ms for
    a 1000-trial file on a laptop disk), not a rewrite.

    Parameters
    ----------
    path : str or Path
        Dataset file; created when missing (then ``sample_rate_hz`` is required).
    raw_trial : array (C, S)
        The trial's readings.
    label_name : str
        Its class; a name not in the file's class list extends it.
    sample_rate_hz : float, optional
        Must equal the file's rate when the file exists.
    channel_names : sequence of str, optional
        Must equal the file's names when the file exists.
    calibration : array (C, 2), optional
        Fixed calibration for a new file; default: min/max of the data,
        recomputed on every append.
    attrs : dict, optional
        Provenance for a new file (``kind`` defaults to ``recorded``); for an
        existing file these keys replace the stored ones.

    Returns
    -------
    int
        The index of the new trial.

    Notes
    -----
    Spikes stored in the file would no longer match its trials (and a
    data-derived calibration may change), so an append drops them with a
    warning; run ``lava-proprio encode`` after recording.
    """
    path = Path(path)
    trial = np.asarray(raw_trial, dtype=np.float64)
    if trial.ndim != 2 or trial.shape[1] == 0:
        raise ValueError(f"{path}: appended trial must be (channels, samples), got shape {trial.shape}")
    label_name = str(label_name)
    if not path.exists():
        if sample_rate_hz is None:
            raise ValueError(f"{path}: does not exist; sample_rate_hz is needed to create it")
        a = {F.ATTR_KIND: "recorded"}
        a.update(attrs or {})
        write_dataset(path, trial[None].astype(np.float32), [0], sample_rate_hz, [label_name],
                      channel_names=channel_names, calibration=calibration, attrs=a)
        return 0
    with DatasetFile(path) as f:
        n, c, s = f.raw_shape
        rate, names, cal, lengths = f.sample_rate_hz, list(f.label_names), f.calibration, f.lengths.copy()
        channels = list(f.channel_names)
        cal_source = f.attrs.get(F.ATTR_CAL_SOURCE, "given")
        in_place = not f.has_spikes and all(
            f._h[k].maxshape[0] is None for k in (F.RAW, F.LABELS, F.LENGTHS, F.LABEL_NAMES))
        in_place = in_place and f._h[F.RAW].maxshape[2] is None
    if trial.shape[0] != c:
        raise ValueError(f"{path}: appended trial has {trial.shape[0]} channels, the file has {c}")
    if sample_rate_hz is not None and abs(float(sample_rate_hz) - rate) > 1e-9:
        raise ValueError(f"{path}: appended trial is at {sample_rate_hz} Hz, the file is at {rate} Hz")
    if channel_names is not None and [str(x) for x in channel_names] != channels:
        raise ValueError(f"{path}: appended trial's channels {list(channel_names)} differ from the file's "
                         f"{channels}")
    if calibration is not None and not np.allclose(np.asarray(calibration), cal):
        raise ValueError(f"{path}: appended trial's calibration differs from the file's")
    bad = ~np.isfinite(trial)
    if bad.any():
        ch, k = np.argwhere(bad)[0]
        raise ValueError(f"{path}: appended trial {n}, channel {ch}: non-finite reading at sample {k}")
    attrs = dict(attrs or {})
    if F.ATTR_KIND in attrs and attrs[F.ATTR_KIND] not in F.KINDS:
        raise _fail(path, f"attribute '{F.ATTR_KIND}' must be one of {F.KINDS}, got {attrs[F.ATTR_KIND]!r}")
    if in_place:
        _append_in_place(path, trial.astype(np.float32), label_name, n, c, s, names, cal, cal_source, lengths,
                         attrs)
        return n
    return _append_rebuild(path, trial, label_name, attrs)


def _append_in_place(path, trial, label_name, n, c, s, names, cal, cal_source, lengths, attrs):
    """Grow a copy of the file by one trial, then rename it over the file."""
    length = trial.shape[1]

    def fill(tmp):
        import h5py

        with h5py.File(tmp, "r+") as h:
            raw = h[F.RAW]
            if length > s:  # a longer trial: widen, and pad the earlier trials with their held last value
                raw.resize(length, axis=2)
                for i in range(n):
                    last = raw[i, :, int(lengths[i]) - 1]
                    raw[i, :, s:length] = np.repeat(last[:, None], length - s, axis=1)
            width = raw.shape[2]
            row = np.empty((c, width), dtype=np.float32)
            row[:, :length] = trial
            row[:, length:] = trial[:, -1:]
            raw.resize(n + 1, axis=0)
            raw[n] = row
            if label_name not in names:
                h[F.LABEL_NAMES].resize(len(names) + 1, axis=0)
                h[F.LABEL_NAMES][len(names)] = label_name
                names.append(label_name)
            for key, value in ((F.LABELS, names.index(label_name)), (F.LENGTHS, length)):
                h[key].resize(n + 1, axis=0)
                h[key][n] = value
            if cal_source == "data":
                new = np.stack([np.minimum(cal[:, 0], trial.min(axis=1)),
                                np.maximum(cal[:, 1], trial.max(axis=1))], axis=1)
                h[F.CALIBRATION][...] = new
            user = dict(attrs)
            if F.ATTR_SETTINGS in user:
                h.attrs[F.ATTR_SETTINGS] = json.dumps(user.pop(F.ATTR_SETTINGS), sort_keys=True, default=str)
            for k in F.RESERVED_ATTRS + ("json_attrs", F.ATTR_MODIFIED):
                user.pop(k, None)
            h.attrs[F.ATTR_MODIFIED] = _now()
            _write_user_attrs(h, user)
            h.flush()

    replace_file(Path(path), fill, copy_of=Path(path), make_parents=False)


def _append_rebuild(path, trial, label_name, attrs) -> int:
    """Append by rewriting the whole file (files with spikes, or not resizable)."""
    d = read_dataset(path)
    names = list(d.label_names)
    if label_name not in names:
        names.append(label_name)
    n, c, s = d.raw.shape
    s_new = max(s, trial.shape[1])
    raw = np.zeros((n + 1, c, s_new), dtype=np.float32)
    raw[:n, :, :s] = d.raw
    raw[n, :, : trial.shape[1]] = trial
    lengths = np.append(d.lengths, trial.shape[1]).astype(np.int64)
    labels = np.append(d.labels, names.index(label_name)).astype(np.int64)
    new_attrs = dict(d.attrs)
    new_attrs.update(attrs)
    new_attrs[F.ATTR_MODIFIED] = _now()
    new_attrs.pop(F.ATTR_LIBRARY, None)
    if new_attrs.get(F.ATTR_CAL_SOURCE, "given") == "data":
        cal = _data_calibration(raw, lengths)
    else:
        cal = d.calibration
    if d.spikes is not None:
        warnings.warn(f"{path}: appending a trial drops the stored spikes (they would no longer match); "
                      f"run `lava-proprio encode {path}` again", stacklevel=3)
    out = replace(d, raw=raw, labels=labels, label_names=names, lengths=lengths, calibration=cal,
                  spikes=None, spike_lengths=None, encoder=None, attrs=new_attrs)
    write_data(path, out)
    return n
