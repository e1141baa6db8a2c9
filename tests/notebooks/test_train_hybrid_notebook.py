"""Execute notebooks/train_hybrid_snn.ipynb in its tiny configuration (nbclient)."""

import json
import os
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "train_hybrid_snn.ipynb"


def test_notebook_is_stored_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)


def test_notebook_runs_end_to_end_exports_a_net_file_and_runs_it_in_lava(tmp_path, monkeypatch):
    monkeypatch.setenv("LAVA_PROPRIO_NOTEBOOK_TINY", "1")
    monkeypatch.setenv("LAVA_PROPRIO_NOTEBOOK_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    out = tmp_path / "out"
    for png in ["spikes_trial0.png", "training_curves.png", "accuracy_over_time.png", "lava_decisions.png"]:
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    assert (out / "checkpoints" / "last.pt").is_file()

    # what the notebook printed is what the saved model does
    text = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "test accuracy" in text and "hybrid.net" in text
    from lava_proprio.data import read_dataset, stratified_split
    from lava_proprio.models import HybridSNN, load_model

    data = read_dataset(out / "tiny.h5")
    # the population code of the full run, at two spindles per sensor
    assert data.spike_layout["afferents_per_sensor"] == 2
    assert data.spikes is not None and data.spikes.shape[1] == 2 * 2 * data.n_channels
    model = load_model(out / "model.pt")
    assert isinstance(model, HybridSNN) and model.hidden == (32, 32)
    # the library's default network (the cpu preset's), at the notebook's tiny size
    from lava_proprio.training.protocol import resolve_preset

    assert model.clock is not None and model.clock.n_cells == resolve_preset("cpu")["snn"]["time_cells"]
    assert model.clock.span == data.spikes.shape[-1] and model.rate_window == 1000
    _, test = stratified_split(data.labels, 0.8, seed=0)
    acc = model.score(data.spikes[test], data.labels[test])
    assert f"test accuracy {acc:.3f}" in text

    # the exported file is the CLI's .net format, with the trained layer sizes and the dataset's metadata
    import h5py

    from lava_proprio.deploy import read_model_info

    with h5py.File(out / "hybrid.net") as f:
        assert sorted(f["layer"]) == ["0", "1", "2"]
        w = f["layer/2/weight"][()]
    assert w.shape == (data.n_classes, 32)
    assert np.array_equal(w, np.round(w))
    info = read_model_info(out / "hybrid.net")
    assert info.class_names == data.label_names and info.sample_rate_hz == data.sample_rate_hz
    assert info.calibration is not None and info.model_class == "HybridSNN"
    assert info.time_cells == model.clock.to_dict()  # the graph's encoder appends the same clock
    assert info.decision["calibrated_on"] == "training trials"

    # it ran in the Lava graph on every test trial and printed its decisions by name
    header = next(line for line in text.splitlines() if line.split()[:3] == ["trial", "label", "decision"])
    rows = text.split(header)[1].strip().splitlines()[: len(test)]
    assert sorted(int(r.split()[0]) for r in rows) == sorted(int(i) for i in test)
    assert all(r.split()[1] in data.label_names for r in rows)
    assert f"on {len(test)} test trials" in text
