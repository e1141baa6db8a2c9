"""The open dataset file: :class:`DatasetFile` (lazy, per-trial access) and :func:`read_dataset`."""

from __future__ import annotations

import json
import os

import numpy as np

from lava_proprio.data import format as F
from lava_proprio.data.channels import spike_layout
from lava_proprio.data.dataset import (ProprioData, as_integers, check_readings_finite, dataset_error, decode_text,
                                       unpack_spikes, validate_data)

__all__ = ["DatasetFile", "read_dataset"]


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
            raise dataset_error(self.path, f"missing field '{name}'")
        return self._h[name]

    def _load_meta(self):
        h = self._h
        fmt = decode_text(h.attrs.get(F.ATTR_FORMAT))
        if fmt != F.FORMAT_NAME:
            raise dataset_error(self.path, f"not a lava-proprio dataset (attribute '{F.ATTR_FORMAT}' is {fmt!r}, "
                                   f"expected {F.FORMAT_NAME!r})")
        if F.ATTR_VERSION not in h.attrs:
            raise dataset_error(self.path, f"missing attribute '{F.ATTR_VERSION}'")
        version = int(decode_text(h.attrs[F.ATTR_VERSION]))
        if version not in F.SUPPORTED_VERSIONS:
            raise dataset_error(self.path, f"unknown format version {version} (attribute '{F.ATTR_VERSION}'); this "
                                   f"lava-proprio reads versions {list(F.SUPPORTED_VERSIONS)}")
        self.format_version = version
        if F.ATTR_RATE not in h.attrs:
            raise dataset_error(self.path, f"missing attribute '{F.ATTR_RATE}'")
        raw = self._need(F.RAW)
        if raw.ndim != 3:
            raise dataset_error(self.path, f"field 'raw' must be 3-D (trials, channels, samples), got shape {raw.shape}")
        self.raw_shape = tuple(raw.shape)
        self.labels = as_integers(self._need(F.LABELS)[()], self.path, F.LABELS)
        self.lengths = as_integers(self._need(F.LENGTHS)[()], self.path, F.LENGTHS)
        self.label_names = [decode_text(x) for x in self._need(F.LABEL_NAMES)[()]]
        self.channel_names = [F.channel_name(decode_text(x)) for x in self._need(F.CHANNEL_NAMES)[()]]
        self.calibration = np.asarray(self._need(F.CALIBRATION)[()], dtype=np.float64)
        self.sample_rate_hz = F.check_sample_rate(decode_text(h.attrs[F.ATTR_RATE]), self.path)
        self.attrs = self._read_attrs()
        self.has_spikes = F.SPIKES in h
        self.spike_lengths = None
        self.encoder = None
        self.n_steps = None
        #: The spikes' channel layout (:func:`~lava_proprio.data.channels.spike_layout`), None without spikes.
        self.spike_layout = None
        if self.has_spikes:
            if "packed" not in h[F.SPIKES]:
                raise dataset_error(self.path, f"missing field '{F.SPIKES_PACKED}'")
            if "lengths" not in h[F.SPIKES]:
                raise dataset_error(self.path, f"missing field '{F.SPIKES_LENGTHS}'")
            g = h[F.SPIKES]
            if F.ATTR_N_STEPS not in g.attrs:
                raise dataset_error(self.path, f"missing attribute '{F.SPIKES}/{F.ATTR_N_STEPS}'")
            try:
                self.n_steps = int(decode_text(g.attrs[F.ATTR_N_STEPS]))
            except (TypeError, ValueError):
                raise dataset_error(self.path, f"attribute '{F.SPIKES}/{F.ATTR_N_STEPS}' must be an integer, got "
                                               f"{decode_text(g.attrs[F.ATTR_N_STEPS])!r}") from None
            try:
                self.encoder = json.loads(decode_text(g.attrs.get(F.ATTR_ENCODER, "{}")))
                if not isinstance(self.encoder, dict):
                    raise ValueError(f"a JSON object is needed, got {type(self.encoder).__name__}")
                self.encoder.setdefault("seed", int(decode_text(g.attrs.get(F.ATTR_SEED, 0))))
            except (TypeError, ValueError) as exc:
                raise dataset_error(self.path, f"attribute '{F.SPIKES}/{F.ATTR_ENCODER}' is not a valid JSON "
                                               f"object ({exc})") from None
            n, c, _ = self.raw_shape
            layout = spike_layout(self.encoder, c, path=self.path)
            width = layout["channels"]
            expect = (n, width, (self.n_steps + 7) // 8)
            if tuple(g["packed"].shape) != expect:
                raise dataset_error(self.path, f"field '{F.SPIKES_PACKED}' has shape {g['packed'].shape}, expected "
                                       f"{expect} ({n} trials, {width} afferent channels = {c} sensors x "
                                       f"{layout['afferents_per_sensor']} spindles x 2, {self.n_steps} steps)")
            self.spike_layout = layout
            self.spike_lengths = as_integers(g["lengths"][()], self.path, F.SPIKES_LENGTHS)
        # Shapes and ranges (readings themselves are checked when read).
        probe = ProprioData(
            raw=np.empty(self.raw_shape, dtype=np.float32) if 0 in self.raw_shape else _Shape(self.raw_shape),
            labels=self.labels, sample_rate_hz=self.sample_rate_hz, label_names=self.label_names,
            channel_names=self.channel_names, calibration=self.calibration, lengths=self.lengths,
            spikes=_Shape((self.raw_shape[0], self.spike_layout["channels"], self.n_steps))
            if self.has_spikes else None,
            spike_lengths=self.spike_lengths, encoder=self.encoder,
        )
        validate_data(probe, self.path, check_values=False)

    def _read_attrs(self) -> dict:
        h = self._h
        json_attrs = set(json.loads(decode_text(h.attrs.get("json_attrs", "[]"))))
        out = {}
        for k, v in h.attrs.items():
            if k in (F.ATTR_FORMAT, F.ATTR_VERSION, F.ATTR_RATE, "json_attrs"):
                continue
            v = decode_text(v)
            if k == F.ATTR_SETTINGS or k in json_attrs:
                try:
                    v = json.loads(v)
                except (TypeError, ValueError) as exc:
                    raise dataset_error(self.path, f"attribute '{k}' is not valid JSON ({exc})") from exc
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
        check_readings_finite(x[None], [n], self.path, first=i)
        return x

    @property
    def resizable(self) -> bool:
        """Whether a trial can be added in place: the trial-indexed datasets and ``raw``'s length grow."""
        h = self._h
        return (all(h[k].maxshape[0] is None for k in (F.RAW, F.LABELS, F.LENGTHS, F.LABEL_NAMES))
                and h[F.RAW].maxshape[2] is None)

    def packed_spike_trial(self, i) -> np.ndarray:
        """Trial ``i``'s spikes as stored: uint8 (spike channels, ceil(n_steps / 8)), bit-packed along time."""
        if not self.has_spikes:
            raise dataset_error(self.path, "has no spikes (encode it first)")
        return np.asarray(self._h[F.SPIKES_PACKED][self._index(i)])

    def spike_trial(self, i, padded: bool = True) -> np.ndarray:
        """Spikes of trial ``i``: bool (2C, T), or (2C, spike_lengths[i]) when not padded."""
        if not self.has_spikes:
            raise ValueError(f"{self.path}: has no spikes (run `lava-proprio encode {self.path}` first)")
        i = self._index(i)
        s = unpack_spikes(self._h[F.SPIKES_PACKED][i], self.n_steps)
        return s if padded else s[:, : int(self.spike_lengths[i])]

    def read_raw(self) -> np.ndarray:
        raw = np.asarray(self._h[F.RAW][()], dtype=np.float32)
        check_readings_finite(raw, self.lengths, self.path)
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
