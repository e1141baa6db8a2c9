"""Writing dataset files: :func:`write_dataset` and :func:`write_data`.

Every write goes through :func:`lava_proprio.atomic.replace_file`: a temporary
file in the target's directory, fsync'ed and renamed over the target, so a
crash never leaves a half-written file where a good one was.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lava_proprio.atomic import replace_file
from lava_proprio.data import format as F
from lava_proprio.data.dataset import (ProprioData, as_integers, as_names, attr_value, data_calibration,
                                       decode_text, dataset_error, utc_now, pad_hold, stack_trials, validate_data,
                                       pack_spikes)

__all__ = ["write_dataset", "write_data"]

_GZIP_LEVEL = 4


def write_dataset(path, raw, labels, sample_rate_hz, label_names, channel_names=None,
                  calibration=None, lengths=None, attrs=None, spikes=None, spike_lengths=None,
                  encoder=None) -> str:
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
    spikes : array of bool (N, 2C, T), optional
        Spikes made elsewhere (a device-encoding board), stored with the readings.
    spike_lengths : array of int (N,), optional
        Valid steps per trial of ``spikes``.
    encoder : dict, optional
        How ``spikes`` were made (``encoded_on: 'device'`` for a board's).

    Returns
    -------
    str
        The path written.
    """
    raw, lengths = stack_trials(raw, lengths, path)
    labels = as_integers(labels, path, "labels")
    lengths = as_integers(lengths, path, "lengths")
    try:
        sample_rate_hz = float(sample_rate_hz)
    except (TypeError, ValueError):
        raise dataset_error(path, f"attribute '{F.ATTR_RATE}' must be a positive number, got {sample_rate_hz!r}") from None
    n, c, _ = raw.shape
    if isinstance(label_names, str):
        raise dataset_error(path, f"field 'label_names' must be a sequence of names, got the string {label_names!r}")
    label_names = list(label_names)
    label_names = as_names(label_names, len(label_names), "class", path, "label_names")
    channel_names = as_names(channel_names, c, "ch", path, "channel_names")
    attrs = dict(attrs or {})
    if calibration is None:
        # Validate lengths before looking at the data inside them.
        validate_data(ProprioData(raw, labels.astype(np.int64), float(sample_rate_hz), label_names, channel_names,
                              np.zeros((c, 2)), lengths), path, check_values=True)
        cal = data_calibration(raw, lengths)
        attrs.setdefault(F.ATTR_CAL_SOURCE, "data")
    else:
        cal = np.asarray(calibration, dtype=np.float64)
        attrs.setdefault(F.ATTR_CAL_SOURCE, "given")
    data = ProprioData(
        raw=np.array(raw, dtype=np.float32), labels=labels.astype(np.int64),
        sample_rate_hz=float(sample_rate_hz), label_names=label_names, channel_names=channel_names,
        calibration=cal, lengths=lengths, attrs=attrs,
        spikes=None if spikes is None else np.asarray(spikes, dtype=bool),
        spike_lengths=None if spike_lengths is None else np.asarray(spike_lengths, dtype=np.int64),
        encoder=encoder,
    )
    write_data(path, data)
    return str(path)


def write_data(path, data: ProprioData) -> str:
    """Write a :class:`ProprioData` (spikes included, if any) atomically to ``path``."""
    path = Path(path)
    validate_data(data, path)
    attrs = dict(data.attrs)
    kind = attrs.pop(F.ATTR_KIND, "imported")
    if kind not in F.KINDS:
        raise dataset_error(path, f"attribute '{F.ATTR_KIND}' must be one of {F.KINDS}, got {kind!r}")
    settings = attrs.pop(F.ATTR_SETTINGS, {})
    created = attrs.pop(F.ATTR_CREATED, None) or utc_now()
    cal_source = attrs.pop(F.ATTR_CAL_SOURCE, "given")
    for k in F.RESERVED_ATTRS:
        attrs.pop(k, None)
    attrs.pop("json_attrs", None)
    attrs.pop(F.ATTR_KIND, None)

    raw = pad_hold(np.array(data.raw, dtype=np.float32), data.lengths)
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
            write_user_attrs(h, attrs)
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
                g.create_dataset("packed", data=packed, chunks=(1, packed.shape[1], packed.shape[2]),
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


def write_user_attrs(h, attrs: dict) -> None:
    """Write attributes onto an open file's root (dicts, lists and None as JSON, named in ``json_attrs``)."""
    json_attrs = set(json.loads(decode_text(h.attrs.get("json_attrs", "[]"))))
    for k, v in attrs.items():
        if isinstance(v, (dict, list, tuple)) or v is None:
            json_attrs.add(k)
        else:
            json_attrs.discard(k)
        h.attrs[k] = attr_value(v)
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
