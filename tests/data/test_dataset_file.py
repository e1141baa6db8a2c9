"""The HDF5 dataset format: round trips, validation, atomic writes and appends."""

import json
import os

import h5py
import numpy as np
import pytest

from lava_proprio.data import (
    FORMAT_VERSION,
    ProprioData,
    append_trial,
    read_dataset,
    write_data,
    write_dataset,
)


def _raw(n=6, c=4, s=70, seed=0):
    rng = np.random.default_rng(seed)
    return (10 + 5 * rng.standard_normal((n, c, s))).astype(np.float32)


def test_round_trip_keeps_every_field(tmp_path):
    raw = _raw()
    labels = np.array([0, 1, 2, 0, 1, 2])
    path = tmp_path / "d.h5"
    write_dataset(path, raw, labels, 350.0, ["apple", "ball", "cup"],
                  channel_names=["thumb", "index", "middle", "ring"],
                  attrs={"kind": "simulated", "settings": {"objects": 3, "seed": 7}, "operator": "sim"})
    d = read_dataset(path)
    assert isinstance(d, ProprioData)
    np.testing.assert_array_equal(d.raw, raw)
    assert d.raw.dtype == np.float32 and d.labels.dtype == np.int64
    np.testing.assert_array_equal(d.labels, labels)
    assert d.sample_rate_hz == 350.0
    assert d.label_names == ["apple", "ball", "cup"]
    assert d.channel_names == ["thumb", "index", "middle", "ring"]
    np.testing.assert_array_equal(d.lengths, [70] * 6)
    # Data calibration: min and max of each channel over all trials.
    np.testing.assert_allclose(d.calibration[:, 0], raw.min(axis=(0, 2)))
    np.testing.assert_allclose(d.calibration[:, 1], raw.max(axis=(0, 2)))
    assert d.spikes is None and d.encoder is None
    assert (d.n_trials, d.n_channels, d.n_classes) == (6, 4, 3)
    assert d.attrs["kind"] == "simulated"
    assert d.attrs["settings"] == {"objects": 3, "seed": 7}
    assert d.attrs["operator"] == "sim"
    assert d.attrs["calibration_source"] == "data"
    assert "created" in d.attrs
    with h5py.File(path, "r") as h:
        assert h.attrs["format_version"] == FORMAT_VERSION
        assert h["raw"].chunks == (1, 4, 70)          # one chunk per trial
        assert h["raw"].compression == "gzip"


def test_variable_length_trials_pad_with_held_value(tmp_path):
    trials = [np.arange(8, dtype=np.float32).reshape(2, 4), np.ones((2, 7), np.float32),
              np.full((2, 2), 3.0, np.float32)]
    path = tmp_path / "v.h5"
    write_dataset(path, trials, [0, 1, 0], 100.0, ["a", "b"], calibration=[[0, 10], [0, 10]])
    d = read_dataset(path)
    assert d.raw.shape == (3, 2, 7)
    np.testing.assert_array_equal(d.lengths, [4, 7, 2])
    np.testing.assert_array_equal(d.trial(0), trials[0])
    np.testing.assert_array_equal(d.raw[0, :, 4:], np.repeat(trials[0][:, -1:], 3, axis=1))
    np.testing.assert_array_equal(d.calibration, [[0, 10], [0, 10]])
    assert d.attrs["calibration_source"] == "given"
    np.testing.assert_array_equal(d.durations_ms(), [40, 70, 20])


def test_spikes_are_bitpacked_and_round_trip(tmp_path):
    raw = _raw(n=3, c=2, s=35)
    rng = np.random.default_rng(1)
    spikes = rng.random((3, 4, 100)) < 0.1
    lengths_ms = np.array([100, 100, 100])
    d = ProprioData(raw=raw, labels=np.array([0, 1, 0]), sample_rate_hz=350.0, label_names=["x", "y"],
                    channel_names=["a", "b"], calibration=np.array([[0.0, 20.0], [0.0, 20.0]]),
                    lengths=np.array([35, 35, 35]), spikes=spikes, spike_lengths=lengths_ms,
                    encoder={"seed": 5, "params": {"S": 0.156}}, attrs={"kind": "simulated"})
    path = tmp_path / "s.h5"
    write_data(path, d)
    back = read_dataset(path)
    np.testing.assert_array_equal(back.spikes, spikes)
    assert back.spikes.dtype == bool
    np.testing.assert_array_equal(back.spike_lengths, lengths_ms)
    assert back.encoder["seed"] == 5 and back.encoder["params"] == {"S": 0.156}
    with h5py.File(path, "r") as h:
        assert h["spikes/packed"].dtype == np.uint8
        assert h["spikes/packed"].shape == (3, 4, 13)  # ceil(100 / 8)
        assert h["spikes"].attrs["n_steps"] == 100
    assert read_dataset(path, spikes=False).spikes is None


def _good(tmp_path):
    path = tmp_path / "good.h5"
    write_dataset(path, _raw(n=3, c=2, s=10), [0, 1, 1], 350.0, ["a", "b"])
    return path


def _mutate(path, fn):
    with h5py.File(path, "r+") as h:
        fn(h)


@pytest.mark.parametrize("mutation, message", [
    (lambda h: h.__delitem__("labels"), "missing field 'labels'"),
    (lambda h: h.__delitem__("calibration"), "missing field 'calibration'"),
    (lambda h: h.attrs.__setitem__("format_version", 99), "unknown format version 99"),
    (lambda h: h.attrs.__delitem__("format"), "not a lava-proprio dataset"),
    (lambda h: h.attrs.__delitem__("sample_rate_hz"), "missing attribute 'sample_rate_hz'"),
    (lambda h: (h.__delitem__("labels"), h.create_dataset("labels", data=[0, 1])), "field 'labels' has shape"),
    (lambda h: h["labels"].__setitem__(2, 5), "field 'labels', trial 2: label 5 is outside the class list"),
    (lambda h: h["lengths"].__setitem__(1, 11), "field 'lengths', trial 1: length 11 outside 1..10"),
    (lambda h: h["raw"].__setitem__((1, 1, 4), np.nan), "field 'raw', trial 1, channel 1: non-finite"),
    (lambda h: h["calibration"].__setitem__(0, [5.0, 1.0]), "field 'calibration', channel 0"),
    (lambda h: (h.__delitem__("channel_names"), h.create_dataset("channel_names", data=[b"x"])),
     "'channel_names' has 1 names, 'raw' has 2 channels"),
])
def test_read_rejects_bad_files_naming_file_field_and_trial(tmp_path, mutation, message):
    path = _good(tmp_path)
    _mutate(path, mutation)
    with pytest.raises(ValueError) as err:
        read_dataset(path)
    assert message in str(err.value)
    assert str(path) in str(err.value)


def test_read_rejects_non_hdf5_and_missing_files(tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"definitely not hdf5\n" * 10)
    with pytest.raises(ValueError, match="not an HDF5 file"):
        read_dataset(junk)
    with pytest.raises(FileNotFoundError):
        read_dataset(tmp_path / "absent.h5")


def test_write_rejects_bad_input_and_leaves_old_file(tmp_path):
    path = _good(tmp_path)
    before = path.read_bytes()
    raw = _raw(n=2, c=2, s=10)
    raw[1, 0, 3] = np.inf
    with pytest.raises(ValueError, match="trial 1, channel 0: non-finite"):
        write_dataset(path, raw, [0, 1], 350.0, ["a", "b"])
    with pytest.raises(ValueError, match="trial 1: label 2 is outside"):
        write_dataset(path, _raw(n=2, c=2, s=10), [0, 2], 350.0, ["a", "b"])
    with pytest.raises(ValueError, match="sample_rate_hz"):
        write_dataset(path, _raw(n=2, c=2, s=10), [0, 1], 0.0, ["a", "b"])
    with pytest.raises(ValueError, match="field 'labels' must hold integers"):
        write_dataset(path, _raw(n=2, c=2, s=10), ["a", "b"], 350.0, ["a", "b"])
    with pytest.raises(ValueError, match="sequence of names"):
        write_dataset(path, _raw(n=2, c=2, s=10), [0, 0], 350.0, "ab")
    with pytest.raises(ValueError, match="sample_rate_hz"):
        write_dataset(path, _raw(n=2, c=2, s=10), [0, 1], None, ["a", "b"])
    with pytest.raises(ValueError, match="'channel_names' has 3 names, expected 2"):
        write_dataset(path, _raw(n=2, c=2, s=10), [0, 1], 350.0, ["a", "b"], channel_names=["x", "y", "z"])
    with pytest.raises(ValueError, match="kind"):
        write_dataset(path, _raw(n=2, c=2, s=10), [0, 1], 350.0, ["a", "b"], attrs={"kind": "dreamt"})
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["good.h5"]  # no temp files left


def test_written_files_get_the_usual_permissions(tmp_path):
    path = _good(tmp_path)
    mask = os.umask(0)
    os.umask(mask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~mask       # not mkstemp's 0600
    os.chmod(path, 0o640)
    append_trial(path, np.zeros((2, 10)), "a")
    assert os.stat(path).st_mode & 0o777 == 0o640                # a replaced file keeps its mode


def test_interrupted_write_leaves_old_file(tmp_path, monkeypatch):
    path = _good(tmp_path)
    before = path.read_bytes()
    def crash(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        write_dataset(path, _raw(n=4, c=2, s=10), [0, 1, 1, 0], 350.0, ["a", "b"])
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["good.h5"]
    assert read_dataset(path).n_trials == 3


def test_append_creates_extends_classes_and_keeps_earlier_trials(tmp_path):
    path = tmp_path / "rec.h5"
    t0 = np.full((2, 5), 1.0)
    assert append_trial(path, t0, "apple", sample_rate_hz=350.0, channel_names=["a", "b"],
                        attrs={"settings": {"port": "loop://"}}) == 0
    assert append_trial(path, np.full((2, 7), 2.0), "ball") == 1
    assert append_trial(path, np.full((2, 3), 5.0), "apple") == 2
    d = read_dataset(path)
    assert d.attrs["kind"] == "recorded"
    assert d.attrs["settings"] == {"port": "loop://"}
    assert d.label_names == ["apple", "ball"]
    np.testing.assert_array_equal(d.labels, [0, 1, 0])
    np.testing.assert_array_equal(d.lengths, [5, 7, 3])
    np.testing.assert_array_equal(d.trial(0), t0)
    np.testing.assert_array_equal(d.raw[0, :, 5:], 1.0)   # widened for trial 1: trial 0 held
    np.testing.assert_array_equal(d.raw[2, :, 3:], 5.0)
    np.testing.assert_array_equal(d.calibration, [[1.0, 5.0], [1.0, 5.0]])  # follows the data
    assert "modified" in d.attrs
    with pytest.raises(ValueError, match="3 channels, the file has 2"):
        append_trial(path, np.zeros((3, 5)), "apple")
    with pytest.raises(ValueError, match="at 100.0 Hz, the file is at 350.0 Hz"):
        append_trial(path, np.zeros((2, 5)), "apple", sample_rate_hz=100.0)
    with pytest.raises(ValueError, match="trial 3, channel 1: non-finite"):
        append_trial(path, np.array([[1.0, 2.0], [np.nan, 1.0]]), "apple")
    assert read_dataset(path).n_trials == 3


def test_append_crash_mid_write_keeps_all_earlier_trials(tmp_path, monkeypatch):
    path = tmp_path / "rec.h5"
    for k in range(3):
        append_trial(path, np.full((2, 4), float(k)), "a", sample_rate_hz=350.0)
    import h5py as real_h5py

    def dying_create(self, *a, **k):  # dies while the new file is being written
        raise SystemExit("power cut")

    # Dies while the new file is being made, whichever way append_trial takes.
    monkeypatch.setattr(real_h5py.Group, "create_dataset", dying_create)
    monkeypatch.setattr(real_h5py.Dataset, "resize", dying_create)
    with pytest.raises(SystemExit):
        append_trial(path, np.full((2, 4), 9.0), "b")
    monkeypatch.undo()
    d = read_dataset(path)
    assert d.n_trials == 3 and d.label_names == ["a"]
    np.testing.assert_array_equal(d.raw[:, 0, 0], [0, 1, 2])
    assert [p.name for p in tmp_path.iterdir()] == ["rec.h5"]


def test_append_drops_stale_spikes_with_warning(tmp_path):
    path = tmp_path / "s.h5"
    d = ProprioData(raw=_raw(n=1, c=1, s=35), labels=np.array([0]), sample_rate_hz=350.0, label_names=["x"],
                    channel_names=["a"], calibration=np.array([[0.0, 30.0]]), lengths=np.array([35]),
                    spikes=np.zeros((1, 2, 100), bool), spike_lengths=np.array([100]), encoder={"seed": 0})
    write_data(path, d)
    with pytest.warns(UserWarning, match="drops the stored spikes"):
        append_trial(path, np.full((1, 35), 3.0), "x")
    back = read_dataset(path)
    assert back.spikes is None and back.n_trials == 2
    np.testing.assert_array_equal(back.calibration, [[0.0, 30.0]])  # given calibration is kept


def test_attrs_json_round_trip(tmp_path):
    path = tmp_path / "a.h5"
    write_dataset(path, _raw(n=1, c=1, s=3), [0], 10.0, ["x"],
                  attrs={"objects": ["apple", "ball"], "note": "hi", "n": 3})
    a = read_dataset(path).attrs
    assert a["objects"] == ["apple", "ball"] and a["note"] == "hi" and a["n"] == 3
    with h5py.File(path, "r") as h:
        assert json.loads(h.attrs["settings"]) == {}


def test_file_written_by_hand_from_the_docs_reads_and_appends(tmp_path):
    """A third-party writer following docs/dataset-format.md with plain h5py (no chunking)."""
    path = tmp_path / "hand.h5"
    raw = np.arange(2 * 3 * 5, dtype=np.float32).reshape(2, 3, 5)
    with h5py.File(path, "w") as h:
        h.attrs["format"] = "lava-proprio-dataset"
        h.attrs["format_version"] = 1
        h.attrs["sample_rate_hz"] = 350.0
        h.attrs["kind"] = "imported"
        h["raw"] = raw
        h["labels"] = np.array([1, 0])
        h["lengths"] = np.array([5, 4])
        h["label_names"] = np.array([b"cup", b"mug"])
        h["channel_names"] = np.array([b"a", b"b", b"c"])
        h["calibration"] = np.array([[0.0, 30.0]] * 3)
    d = read_dataset(path)
    assert d.label_names == ["cup", "mug"] and d.channel_names == ["a", "b", "c"]
    assert d.attrs["kind"] == "imported" and d.attrs.get("settings", {}) == {}
    assert append_trial(path, np.ones((3, 6)), "bowl") == 2       # not resizable: rebuilt
    d = read_dataset(path)
    assert d.label_names == ["cup", "mug", "bowl"] and d.lengths.tolist() == [5, 4, 6]
    np.testing.assert_array_equal(d.trial(1), raw[1, :, :4])
    np.testing.assert_array_equal(d.raw[1, :, 4:], np.repeat(raw[1, :, 3:4], 2, axis=1))
    assert append_trial(path, np.ones((3, 2)), "cup") == 3         # now resizable: in place
    assert read_dataset(path).labels.tolist() == [1, 0, 2, 0]
    # No calibration_source attribute: the writer's calibration is kept, not recomputed.
    np.testing.assert_array_equal(read_dataset(path).calibration, [[0.0, 30.0]] * 3)


def test_old_simulated_channel_names_read_in_the_current_convention(tmp_path):
    """Simulated files once named channels 'stretch_thumb'; they read (and append) as 'thumb', like recorded ones."""
    path = tmp_path / "old.h5"
    old = ["stretch_thumb", "stretch_index", "stretch_middle", "stretch_ring"]
    write_dataset(path, _raw(n=2), [0, 1], 350.0, ["a", "b"], channel_names=old)
    with h5py.File(path, "r") as h:  # the file itself keeps what was written
        assert [x.decode() if isinstance(x, bytes) else x for x in h["channel_names"][()]] == old
    assert read_dataset(path).channel_names == ["thumb", "index", "middle", "ring"]
    append_trial(path, _raw(n=1)[0], "a", channel_names=["thumb", "index", "middle", "ring"])
    with pytest.raises(ValueError, match="channels"):
        append_trial(path, _raw(n=1)[0], "a", channel_names=["a", "b", "c", "d"])
    assert len(read_dataset(path).labels) == 3
