"""An ``h5dump -H``-style listing of a dataset file (groups, datasets, attributes).

h5dump is not always installed; this prints the same kind of outline with
h5py, plus the first values of each dataset, for ``lava-proprio info --layout``
and for docs/dataset-format.md.
"""

from __future__ import annotations

import numpy as np

__all__ = ["describe_layout", "summarize"]


def _dtype_name(dt) -> str:
    import h5py

    if h5py.check_string_dtype(dt) is not None:
        return "H5T_STRING (variable-length UTF-8)" if dt.kind == "O" else f"H5T_STRING ({dt})"
    names = {"f4": "H5T_IEEE_F32LE", "f8": "H5T_IEEE_F64LE", "i8": "H5T_STD_I64LE", "i4": "H5T_STD_I32LE",
             "u1": "H5T_STD_U8LE", "i1": "H5T_STD_I8LE", "b1": "H5T_ENUM (bool)"}
    return names.get(dt.str.lstrip("<>|="), str(dt))


def _value_text(v, limit: int = 6) -> str:
    if isinstance(v, bytes):
        v = v.decode("utf-8", "replace")
    if isinstance(v, str):
        return repr(v if len(v) <= 70 else v[:67] + "...").replace("'", '"')
    a = np.asarray(v)
    if a.dtype.kind == "O":
        a = np.array([x.decode() if isinstance(x, bytes) else x for x in a.ravel()], dtype=object)
    flat = a.ravel()
    items = [(f"{x:.6g}" if isinstance(x, (float, np.floating)) else
              (f'"{x}"' if isinstance(x, str) else str(x))) for x in flat[:limit]]
    more = ", ..." if flat.size > limit else ""
    return ", ".join(items) + more


def describe_layout(path) -> str:
    """The file's structure as text, in the style of ``h5dump -H`` with sample data."""
    import h5py

    lines = [f'HDF5 "{path}" {{']

    def attrs(obj, pad):
        for k in sorted(obj.attrs.keys()):
            v = obj.attrs[k]
            dt = "H5T_STRING" if isinstance(v, (str, bytes)) else _dtype_name(np.asarray(v).dtype)
            lines.append(f'{pad}ATTRIBUTE "{k}" {{ {dt}  {_value_text(v)} }}')

    def dataset(name, d, pad):
        lines.append(f'{pad}DATASET "{name}" {{')
        p = pad + "   "
        lines.append(f"{p}DATATYPE  {_dtype_name(d.dtype)}")
        shape = ", ".join(str(s) for s in d.shape)
        maxshape = ", ".join("H5S_UNLIMITED" if m is None else str(m) for m in (d.maxshape or d.shape))
        lines.append(f"{p}DATASPACE  SIMPLE {{ ( {shape} ) / ( {maxshape} ) }}")
        if d.chunks:
            lines.append(f"{p}STORAGE_LAYOUT {{ CHUNKED ( {', '.join(str(c) for c in d.chunks)} ) }}")
        else:
            lines.append(f"{p}STORAGE_LAYOUT {{ CONTIGUOUS }}")
        filters = []
        if d.shuffle:
            filters.append("PREPROCESSING SHUFFLE")
        if d.compression:
            filters.append(f"COMPRESSION {d.compression.upper()} {{ LEVEL {d.compression_opts} }}")
        lines.append(f"{p}FILTERS {{ {'; '.join(filters) if filters else 'NONE'} }}")
        attrs(d, p)
        if d.size:
            first = d[(0,) * (d.ndim - 1)] if d.ndim > 1 else d[: min(d.shape[0], 6)]
            lines.append(f"{p}DATA {{ ({', '.join(['0'] * d.ndim)}): {_value_text(first)} }}")
        lines.append(f"{pad}}}")

    def group(name, g, pad):
        lines.append(f'{pad}GROUP "{name}" {{')
        p = pad + "   "
        attrs(g, p)
        for k in g.keys():
            obj = g[k]
            if isinstance(obj, h5py.Group):
                group(k, obj, p)
            else:
                dataset(k, obj, p)
        lines.append(f"{pad}}}")

    with h5py.File(path, "r") as h:
        group("/", h, "")
    lines.append("}")
    return "\n".join(lines)


def summarize(path) -> dict:
    """What ``lava-proprio info`` shows, as a dict (validated through DatasetFile)."""
    from lava_proprio.data.format import FORMAT_VERSION
    from lava_proprio.data.dataset_file import DatasetFile
    from lava_proprio.encoding.population import Population

    with DatasetFile(path) as f:
        for i in range(f.n_trials):  # every reading checked: info is the command that validates a file
            f.raw_trial(i)
        counts = np.bincount(f.labels, minlength=len(f.label_names))
        lengths = f.lengths
        info = {
            "path": str(path),
            "format_version": f.format_version,
            "reader_format_version": FORMAT_VERSION,
            "n_trials": f.n_trials,
            "classes": [{"label": i, "name": n, "trials": int(counts[i])} for i, n in enumerate(f.label_names)],
            "channels": list(f.channel_names),
            "sample_rate_hz": f.sample_rate_hz,
            "lengths": {"min": int(lengths.min()), "median": float(np.median(lengths)), "max": int(lengths.max()),
                        "min_s": float(lengths.min() / f.sample_rate_hz),
                        "max_s": float(lengths.max() / f.sample_rate_hz)},
            "calibration": [{"channel": n, "min": float(lo), "max": float(hi)}
                            for n, (lo, hi) in zip(f.channel_names, f.calibration)],
            "calibration_source": f.attrs.get("calibration_source"),
            "spikes": None,
            "provenance": {k: v for k, v in f.attrs.items() if k != "calibration_source"},
        }
        if f.has_spikes:
            total = 0
            for i in range(f.n_trials):  # popcount per trial: no full unpack
                total += int(np.unpackbits(f.packed_spike_trial(i)).sum())
            steps = int(f.spike_lengths.sum())
            layout = f.spike_layout  # checked against the packed spikes when the file was opened
            channels = layout["channels"]
            info["spikes"] = {
                "channels": channels, "steps": int(f.n_steps), "seed": (f.encoder or {}).get("seed"),
                "mean_rate_hz": float(total / max(steps * channels, 1) * 1000.0),
                "layout": layout,
                "channel_names": Population.from_layout(layout).channel_names(f.channel_names),
                "encoder": f.encoder,
            }
    return info
