import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from lava_proprio.data import ProprioData, ProprioDataset, stratified_split, write_data, write_dataset


@pytest.fixture()
def encoded_file(tmp_path):
    rng = np.random.default_rng(0)
    n, c = 8, 2
    raw = rng.standard_normal((n, c, 35)).astype(np.float32)
    lengths = np.array([35, 35, 35, 21, 35, 35, 35, 35])
    spikes = rng.random((n, 2 * c, 100)) < 0.2
    spike_lengths = np.floor(lengths * 1000 / 350).astype(int)
    for i, t in enumerate(spike_lengths):
        spikes[i, :, t:] = False
    d = ProprioData(raw=raw, labels=np.array([0, 1] * 4), sample_rate_hz=350.0, label_names=["a", "b"],
                    channel_names=["x", "y"], calibration=np.array([[-5.0, 5.0]] * 2), lengths=lengths,
                    spikes=spikes, spike_lengths=spike_lengths, encoder={"seed": 0})
    path = tmp_path / "enc.h5"
    write_data(path, d)
    return path, d


def test_spikes_and_raw_items(encoded_file):
    path, d = encoded_file
    ds = ProprioDataset(path, kind="spikes")
    assert len(ds) == 8 and ds.n_classes == 2
    x, y = ds[3]
    assert x.dtype == torch.float32 and x.shape == (4, 100)
    np.testing.assert_array_equal(x.numpy(), d.spikes[3].astype(np.float32))
    assert y == 1
    raw = ProprioDataset(path, kind="raw", indices=[3, 0])
    x, y = raw[0]
    assert x.shape == (2, 35) and y == 1
    np.testing.assert_array_equal(x.numpy()[:, :21], d.raw[3, :, :21])
    np.testing.assert_array_equal(x.numpy()[:, 21:], np.repeat(d.raw[3, :, 20:21], 14, axis=1))  # held
    np.testing.assert_array_equal(raw.labels, [1, 0])


def test_window_keeps_first_ms(encoded_file):
    path, d = encoded_file
    ds = ProprioDataset(path, kind="spikes", window_ms=40)
    x, _ = ds[5]
    np.testing.assert_array_equal(x.numpy(), d.spikes[5, :, :40])
    r = ProprioDataset(path, kind="raw", window_ms=40)
    assert r[0][0].shape == (2, 14)   # samples at t = k/350 s < 40 ms: k = 0..13
    with pytest.raises(ValueError, match="window_ms=200"):
        ProprioDataset(path, kind="spikes", window_ms=200)


def test_dataloader_with_workers_and_split(encoded_file):
    path, d = encoded_file
    train, test = stratified_split(d.labels, 0.75, seed=0)
    ds = ProprioDataset(path, kind="spikes", indices=train)
    loader = DataLoader(ds, batch_size=3, num_workers=2, shuffle=False)
    xs, ys = zip(*loader)
    x = torch.cat(xs)
    np.testing.assert_array_equal(x.numpy(), d.spikes[train].astype(np.float32))
    np.testing.assert_array_equal(torch.cat(ys).numpy(), d.labels[train])


def test_spikes_needed_for_spike_kind(tmp_path):
    path = tmp_path / "raw.h5"
    write_dataset(path, np.zeros((1, 1, 5), np.float32) + np.arange(5), [0], 350.0, ["a"])
    with pytest.raises(ValueError, match="has no spikes"):
        ProprioDataset(path, kind="spikes")
    with pytest.raises(ValueError, match="kind"):
        ProprioDataset(path, kind="images")
