"""A dataset's fingerprint: what a training run records to know its dataset again.

``lava-proprio train`` writes it into the run's ``split.json``; ``verify`` and
``run --source file:DATA.h5:test`` compare the dataset they are given with it, so
that the run's trial indices are never read from another dataset.

The fingerprint names the file and holds its shape (trials, channels, sample
rate, class and channel names) and a SHA-256 of the labels and valid lengths of
every trial, and of the valid readings of the first :data:`HASHED_TRIALS`
trials. That is cheap whatever the file's size (a few trials' readings, not the
whole file) and deterministic, and it tells apart two recordings or two
simulations with the same classes and trial counts (their first readings
differ). The encoded spikes are left out: ``encode`` rewrites them from the same
readings, and the dataset stays the run's. What the spikes are is
:func:`spikes_fingerprint`'s, which each trained repeat records in its recipe, so
that models trained on the spikes of another encoding are not kept.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

__all__ = ["HASHED_TRIALS", "dataset_fingerprint", "fingerprint_differences", "spikes_fingerprint"]

#: Trials whose readings the content hash covers (the first ones of the file).
HASHED_TRIALS = 8


def _content_sha256(data) -> str:
    h = hashlib.sha256()
    # fixed dtypes and byte order: the same file hashes the same on every machine
    h.update(np.asarray(data.labels, dtype="<i8").tobytes())
    h.update(np.asarray(data.lengths, dtype="<i8").tobytes())
    for i in range(min(HASHED_TRIALS, data.n_trials)):
        h.update(np.ascontiguousarray(data.trial(i), dtype="<f4").tobytes())
    return h.hexdigest()


def dataset_fingerprint(data) -> dict:
    """The fingerprint of a dataset (a :class:`~lava_proprio.data.ProprioData`), JSON-ready.

    Parameters
    ----------
    data : ProprioData
        The dataset, as read by :func:`~lava_proprio.data.read_dataset`.

    Returns
    -------
    dict
        ``file`` (the file's name), ``n_trials``, ``n_channels``,
        ``sample_rate_hz``, ``label_names``, ``channel_names``, ``sha256`` and
        ``hashed`` (what the hash covers, in words).
    """
    n = min(HASHED_TRIALS, data.n_trials)
    return {
        "file": Path(data.path).name if data.path else None,
        "n_trials": int(data.n_trials),
        "n_channels": int(data.n_channels),
        "sample_rate_hz": float(data.sample_rate_hz),
        "label_names": [str(s) for s in data.label_names],
        "channel_names": [str(s) for s in data.channel_names],
        "sha256": _content_sha256(data),
        "hashed": f"labels and lengths of every trial, readings of trials 0..{n - 1}",
    }


def spikes_fingerprint(data) -> str | None:
    """A SHA-256 (hex, 16 digits) of a dataset's spikes: their shape, the encoder settings the file
    records and the spikes of its first :data:`HASHED_TRIALS` trials; None for a file without spikes.

    Encoding the file again with other settings (``lava-proprio encode DATA.h5
    --afferents-per-sensor 16``) or another seed changes it; the readings and the
    dataset's fingerprint stay the same.
    """
    if data.spikes is None:
        return None
    spikes = data.spikes
    h = hashlib.sha256()
    h.update(np.asarray(spikes.shape, dtype="<i8").tobytes())
    # the encoder settings as the file holds them (JSON attributes): numpy values as text
    h.update(json.dumps(data.encoder, sort_keys=True, default=str).encode())
    for i in range(min(HASHED_TRIALS, int(spikes.shape[0]))):
        h.update(np.packbits(np.asarray(spikes[i]) != 0).tobytes())
    return h.hexdigest()[:16]


def fingerprint_differences(recorded: dict, data) -> list[str]:
    """How ``data`` differs from the ``recorded`` fingerprint, in words; empty when it is the same dataset.

    The file's name is not compared (a dataset may be moved or renamed).

    Parameters
    ----------
    recorded : dict
        A fingerprint from :func:`dataset_fingerprint`.
    data : ProprioData
        The dataset to compare.
    """
    now = dataset_fingerprint(data)
    found = []
    for key, what in (("n_trials", "trials"), ("n_channels", "channels"), ("sample_rate_hz", "Hz"),
                      ("label_names", "classes"), ("channel_names", "channel names")):
        if key in recorded and recorded[key] != now[key]:
            found.append(f"{now[key]} {what}, not {recorded[key]}" if key.startswith(("n_", "sample"))
                         else f"{what} {now[key]}, not {recorded[key]}")
    if not found and recorded.get("sha256") not in (None, now["sha256"]):
        found.append(f"other labels, lengths or readings ({now['hashed']}: sha256 {now['sha256'][:12]}, "
                     f"not {str(recorded['sha256'])[:12]})")
    return found
