"""The run directory of ``lava-proprio train``: one class owns its layout.

::

    split.json                          {"seed", "train", "test", "dataset", "dataset_fingerprint", ...}
    <model_key>/repeat_<k>/model.pt     last-epoch model (load_model)
    <model_key>/repeat_<k>/config.json  class, kwargs, names, dataset path
    <model_key>/repeat_<k>/last.pt      resumable checkpoint (torch models)
    <model_key>/repeat_<k>/best.pt      best-epoch weights (torch models)
    <model_key>/repeat_<k>/history.json per-epoch loss and accuracy
    <model_key>/repeat_<k>/eval.json    test accuracy, over time, confusion
    results.json, results.md, *.png

The protocol writes it, the report, export, verify and the demo read it, all
through :class:`RunDir`.
"""

from __future__ import annotations

import json
from pathlib import Path

from lava_proprio.atomic import write_json

__all__ = ["RunDir", "read_json"]


def read_json(path):
    """A JSON file's content; ValueError naming the file when it is not valid JSON."""
    with open(path) as fh:
        try:
            return json.load(fh)
        except ValueError as exc:
            raise ValueError(f"{path} is not valid JSON: {exc}") from exc


class RunDir:
    """A training run's directory: where each file lives, and reading the ones others need.

    Parameters
    ----------
    path : path-like
        The run directory (``--out`` of ``lava-proprio train``).
    """

    def __init__(self, path):
        self.path = Path(path)

    def __fspath__(self) -> str:
        return str(self.path)

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    # -- files of the whole run ------------------------------------------------
    @property
    def split_path(self) -> Path:
        return self.path / "split.json"

    @property
    def results_path(self) -> Path:
        return self.path / "results.json"

    @property
    def results_md_path(self) -> Path:
        return self.path / "results.md"

    def figure_path(self, name: str) -> Path:
        """``accuracy_over_time``, ``training_curves``, ``confusion_<model>`` -> ``<name>.png``."""
        return self.path / f"{name}.png"

    # -- files of one repeat -----------------------------------------------------
    def repeat_dir(self, key: str, repeat: int) -> Path:
        """Folder of one model's repeat (also its checkpoint folder: last.pt, best.pt)."""
        return self.path / key / f"repeat_{int(repeat)}"

    def model_path(self, key: str, repeat: int) -> Path:
        return self.repeat_dir(key, repeat) / "model.pt"

    def config_path(self, key: str, repeat: int) -> Path:
        return self.repeat_dir(key, repeat) / "config.json"

    def history_path(self, key: str, repeat: int) -> Path:
        return self.repeat_dir(key, repeat) / "history.json"

    def eval_path(self, key: str, repeat: int) -> Path:
        return self.repeat_dir(key, repeat) / "eval.json"

    def evaluated_repeats(self, key: str) -> list[int]:
        """Repeats of ``key`` with an eval.json, in order."""
        found = []
        for p in (self.path / key).glob("repeat_*"):
            tail = p.name.split("_", 1)[1]
            if tail.isdigit() and (p / "eval.json").is_file():
                found.append(int(tail))
        return sorted(found)

    # -- reading -----------------------------------------------------------------
    def check(self) -> "RunDir":
        if not self.path.is_dir():
            raise FileNotFoundError(f"no run directory at {self.path}")
        return self

    def read_split(self) -> dict:
        if not self.split_path.is_file():
            raise FileNotFoundError(f"no split file at {self.split_path}")
        return read_json(self.split_path)

    def test_indices(self) -> list[int]:
        """The run's test trials (split.json's ``test``)."""
        return self._split_indices("test")

    def train_indices(self) -> list[int]:
        """The run's training trials (split.json's ``train``)."""
        return self._split_indices("train")

    def _split_indices(self, part: str) -> list[int]:
        split = self.read_split()
        if part not in split:
            raise ValueError(f"{self.split_path}: no {part!r} index list")
        return [int(i) for i in split[part]]

    def check_dataset(self, data, hint: str = "") -> bool:
        """Refuse a dataset other than the one the run was trained on (split.json's fingerprint).

        Parameters
        ----------
        data : ProprioData
            The dataset given with this run (to verify, to play its test trials, to resume).
        hint : str
            What to do instead, appended to the message.

        Returns
        -------
        bool
            True when the run records a fingerprint and ``data`` matches it;
            False when the run has none (written before fingerprints were
            recorded): the caller falls back to its own checks.

        Raises
        ------
        InputError
            ``data`` differs: one line naming both files and what differs.
        """
        from lava_proprio.data.fingerprint import fingerprint_differences
        from lava_proprio.errors import InputError

        split = self.read_split()
        recorded = split.get("dataset_fingerprint")
        if not isinstance(recorded, dict):
            return False
        differ = fingerprint_differences(recorded, data)
        if differ:
            used = split.get("dataset") or recorded.get("file")
            raise InputError(f"not the dataset the run was trained on ({self.split_path} records {used}): "
                             f"{'; '.join(differ)}{hint}", path=data.path)
        return True

    def read_results(self) -> dict:
        if not self.results_path.is_file():
            raise FileNotFoundError(f"{self.path} has no results.json (is it a lava-proprio train RUN_DIR?)")
        return read_json(self.results_path)

    def read_config(self, key: str, repeat: int) -> dict:
        p = self.config_path(key, repeat)
        return read_json(p) if p.is_file() else {}

    def find_model(self, repeat: int = 0, keys=("hybrid", "cuba")) -> tuple[Path, dict]:
        """``(model.pt, config dict)`` of the first of ``keys`` trained for ``repeat``."""
        self.check()
        for key in keys:
            if self.model_path(key, repeat).is_file():
                return self.model_path(key, repeat), self.read_config(key, repeat)
        held = sorted(f"{p.parent.parent.name} repeat {p.parent.name.split('_', 1)[1]}"
                      for p in self.path.glob("*/repeat_*/model.pt"))
        raise FileNotFoundError(
            f"{self.path}: no {' or '.join(keys)} model for repeat {repeat} "
            f"(expected {self.path}/<model>/repeat_{repeat}/model.pt; the run holds "
            f"{', '.join(held) if held else 'no trained model'})"
        )

    # -- writing -----------------------------------------------------------------
    def write_split(self, split: dict) -> Path:
        return write_json(self.split_path, split)

    def write_results(self, results: dict) -> Path:
        return write_json(self.results_path, results)
