"""The lava-proprio dataset: HDF5 files, their API and training-side access.

- :func:`write_dataset`, :func:`read_dataset` (-> :class:`ProprioData`),
  :func:`append_trial`: the file format (docs/dataset-format.md).
- :func:`encode_dataset`: add spikes from :func:`lava_proprio.encoding.encode`.
- :class:`ProprioDataset`: a torch Dataset over a file.
- :func:`stratified_split`: the shared, seeded train/test split.
"""

from lava_proprio.data.format import FORMAT_VERSION
from lava_proprio.data.hdf5 import (
    DatasetFile,
    ProprioData,
    append_trial,
    pack_spikes,
    read_dataset,
    unpack_spikes,
    write_data,
    write_dataset,
)
from lava_proprio.data.split import stratified_split

__all__ = [
    "FORMAT_VERSION",
    "DatasetFile",
    "ProprioData",
    "ProprioDataset",
    "append_trial",
    "encode_dataset",
    "pack_spikes",
    "read_dataset",
    "stratified_split",
    "unpack_spikes",
    "write_data",
    "write_dataset",
]


def __getattr__(name):
    # torch and the encoder load only when asked for.
    if name == "ProprioDataset":
        from lava_proprio.data.torch_dataset import ProprioDataset

        return ProprioDataset
    if name == "encode_dataset":
        from lava_proprio.data.encode import encode_dataset

        return encode_dataset
    raise AttributeError(f"module 'lava_proprio.data' has no attribute {name!r}")
