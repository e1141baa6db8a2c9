"""Execute notebooks/train_hybrid_snn.ipynb in its tiny configuration (nbclient)."""

import json
import os
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "train_hybrid_snn.ipynb"


def test_notebook_runs_end_to_end_and_exports_a_netx_network(tmp_path, monkeypatch):
    monkeypatch.setenv("LAVA_PROPRIO_NOTEBOOK_TINY", "1")
    monkeypatch.setenv("LAVA_PROPRIO_NOTEBOOK_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    out = tmp_path / "out"
    for png in ["spikes_trial0.png", "training_curves.png", "accuracy_over_time.png"]:
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    assert (out / "checkpoints" / "last.pt").is_file()

    # what the notebook printed is what the saved model does
    text = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "test accuracy" in text and "hybrid_netx.h5" in text
    from lava_proprio.data import read_dataset, stratified_split
    from lava_proprio.models import HybridSNN, load_model

    data = read_dataset(out / "tiny.h5")
    assert data.spikes is not None and data.spikes.shape[1] == 2 * data.n_channels
    model = load_model(out / "model.pt")
    assert isinstance(model, HybridSNN) and model.hidden == (32, 32)
    _, test = stratified_split(data.labels, 0.8, seed=0)
    acc = model.score(data.spikes[test], data.labels[test])
    assert f"test accuracy {acc:.3f}" in text

    # the exported file is a netx network with the trained layer sizes
    import h5py

    with h5py.File(out / "hybrid_netx.h5") as f:
        assert sorted(f["layer"]) == ["0", "1", "2"]
        w = f["layer/2/weight"][()]
    assert w.shape == (data.n_classes, 32)
    assert np.array_equal(w, np.round(w))
