"""The lava-proprio dataset: HDF5 files, their API and training-side access.

- :class:`ProprioData` and its validation (``dataset.py``); :func:`write_dataset` /
  :func:`write_data` (``writer.py``); :class:`DatasetFile` and :func:`read_dataset`,
  the open file (``dataset_file.py``); :func:`append_trial` (``append.py``): the file
  format (docs/dataset-format.md, field names in ``format.py``).
- :func:`encode_dataset`: add spikes from :func:`lava_proprio.encoding.encode`;
  :func:`encoder_draws`: other Poisson draws of them (training on a fresh draw per epoch).
- :class:`ProprioDataset`: a torch Dataset over a file.
- :func:`stratified_split`: the shared, seeded train/test split.
"""

from lava_proprio.data.format import FORMAT_VERSION
from lava_proprio.data.append import append_trial
from lava_proprio.data.dataset import ProprioData, pack_spikes, unpack_spikes
from lava_proprio.data.dataset_file import DatasetFile, read_dataset
from lava_proprio.data.writer import write_data, write_dataset
from lava_proprio.data.split import stratified_split

__all__ = [
    "FORMAT_VERSION",
    "DatasetFile",
    "ProprioData",
    "ProprioDataset",
    "append_trial",
    "encode_dataset",
    "encoder_draws",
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
    if name in ("encode_dataset", "encoder_draws"):
        from lava_proprio.data import encode

        return getattr(encode, name)
    raise AttributeError(f"module 'lava_proprio.data' has no attribute {name!r}")
