"""Appending trials to a dataset file: :func:`append_trial`.

Appends rebuild the file through :func:`lava_proprio.atomic.replace_file`
(in place on a byte copy, or rewritten when the layout must grow): a crash
during an append leaves the previous file, with all earlier trials, untouched.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from lava_proprio.atomic import replace_file
from lava_proprio.data import format as F
from lava_proprio.data.dataset import check_readings_finite, data_calibration, dataset_error, utc_now
from lava_proprio.data.dataset_file import DatasetFile, read_dataset
from lava_proprio.data.writer import write_user_attrs, write_data, write_dataset

__all__ = ["append_trial"]


def append_trial(path, raw_trial, label_name, sample_rate_hz=None, channel_names=None,
                 calibration=None, attrs=None, spikes=None, spike_source=None) -> int:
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
    spikes : array of bool (2C, T), optional
        The trial's spikes as a device-encoding board sent them (1 ms steps,
        channel 2c = Ia of sensor c). A file holds them for every trial or for
        none: they are stored with the readings, and the file's encoder record
        says ``encoded_on: 'device'`` (with ``spike_source``, a dict of where
        they came from).
    spike_source : dict, optional
        Provenance of device spikes for a new file's encoder record.

    Returns
    -------
    int
        The index of the new trial.

    Notes
    -----
    Spikes the PC encoder stored in the file would no longer match its trials
    (and a data-derived calibration may change), so an append without
    ``spikes`` drops them with a warning; run ``lava-proprio encode`` after
    recording. Device-encoded spikes cannot be made again, so a file holding
    them takes only trials with their spikes, and the reverse.
    """
    path = Path(path)
    trial = np.asarray(raw_trial, dtype=np.float64)
    if trial.ndim != 2 or trial.shape[1] == 0:
        raise ValueError(f"{path}: appended trial must be (channels, samples), got shape {trial.shape}")
    label_name = str(label_name)
    if spikes is not None:
        spikes = np.asarray(spikes, dtype=bool)
        if spikes.shape[:1] != (2 * trial.shape[0],) or spikes.ndim != 2 or spikes.shape[1] == 0:
            raise ValueError(f"{path}: the trial's spikes must be (2 x {trial.shape[0]} channels, steps), "
                             f"got shape {spikes.shape}")
    if not path.exists():
        check_readings_finite(trial[None], [trial.shape[1]], path)
        if sample_rate_hz is None:
            raise ValueError(f"{path}: does not exist; sample_rate_hz is needed to create it")
        a = {F.ATTR_KIND: "recorded"}
        a.update(attrs or {})
        device = {} if spikes is None else dict(
            spikes=spikes[None], spike_lengths=[spikes.shape[1]],
            encoder={F.ENCODED_ON: "device", **(spike_source or {})})
        write_dataset(path, trial[None].astype(np.float32), [0], sample_rate_hz, [label_name],
                      channel_names=channel_names, calibration=calibration, attrs=a, **device)
        return 0
    with DatasetFile(path) as f:
        n, c, s = f.raw_shape
        rate, names, cal, lengths = f.sample_rate_hz, list(f.label_names), f.calibration, f.lengths.copy()
        channels = list(f.channel_names)
        cal_source = f.attrs.get(F.ATTR_CAL_SOURCE, "given")
        device_file = f.has_spikes and (f.encoder or {}).get(F.ENCODED_ON) == "device"
        in_place = not f.has_spikes and f.resizable
    if trial.shape[0] != c:
        raise ValueError(f"{path}: appended trial has {trial.shape[0]} channels, the file has {c}")
    if sample_rate_hz is not None and abs(float(sample_rate_hz) - rate) > 1e-9:
        raise ValueError(f"{path}: appended trial is at {sample_rate_hz} Hz, the file is at {rate} Hz")
    if channel_names is not None and [F.channel_name(x) for x in channel_names] != channels:
        raise ValueError(f"{path}: appended trial's channels {list(channel_names)} differ from the file's "
                         f"{channels}")
    if calibration is not None and not np.allclose(np.asarray(calibration), cal):
        raise ValueError(f"{path}: appended trial's calibration differs from the file's")
    check_readings_finite(trial[None], [trial.shape[1]], path, first=n)  # float32 overflow included
    if spikes is not None and not device_file:
        raise ValueError(f"{path}: its {n} trials have no device-encoded spikes; record device-encoded "
                         f"trials into another file")
    if spikes is None and device_file:
        raise ValueError(f"{path}: holds device-encoded spikes for every trial, which cannot be made "
                         f"again; append trials with their spikes (record --encoding device)")
    attrs = dict(attrs or {})
    if F.ATTR_KIND in attrs and attrs[F.ATTR_KIND] not in F.KINDS:
        raise dataset_error(path, f"attribute '{F.ATTR_KIND}' must be one of {F.KINDS}, got {attrs[F.ATTR_KIND]!r}")
    if in_place:
        _append_in_place(path, trial.astype(np.float32), label_name, n, c, s, names, cal, cal_source, lengths,
                         attrs)
        return n
    return _append_rebuild(path, trial, label_name, attrs, spikes)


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
            h.attrs[F.ATTR_MODIFIED] = utc_now()
            write_user_attrs(h, user)
            h.flush()

    replace_file(Path(path), fill, copy_of=Path(path), make_parents=False)


def _append_rebuild(path, trial, label_name, attrs, spikes=None) -> int:
    """Append by rewriting the whole file (files with spikes, or not resizable).

    ``spikes`` (2C, T): the new trial's device spikes, kept with the file's.
    """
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
    new_attrs[F.ATTR_MODIFIED] = utc_now()
    new_attrs.pop(F.ATTR_LIBRARY, None)
    if new_attrs.get(F.ATTR_CAL_SOURCE, "given") == "data":
        cal = data_calibration(raw, lengths)
    else:
        cal = d.calibration
    kept = {"spikes": None, "spike_lengths": None, "encoder": None}
    if spikes is not None:
        t_new = max(d.spikes.shape[2], spikes.shape[1])
        all_spikes = np.zeros((n + 1, 2 * c, t_new), dtype=bool)
        all_spikes[:n, :, :d.spikes.shape[2]] = d.spikes
        all_spikes[n, :, :spikes.shape[1]] = spikes
        kept = {"spikes": all_spikes, "encoder": d.encoder,
                "spike_lengths": np.append(d.spike_lengths, spikes.shape[1]).astype(np.int64)}
    elif d.spikes is not None:
        warnings.warn(f"{path}: appending a trial drops the stored spikes (they would no longer match); "
                      f"run `lava-proprio encode {path}` again", stacklevel=3)
    out = replace(d, raw=raw, labels=labels, label_names=names, lengths=lengths, calibration=cal,
                  attrs=new_attrs, **kept)
    write_data(path, out)
    return n
