"""The whole graph from a file: FileSource -> SpindleEncoder -> network -> Decision."""

import numpy as np
import pytest



@pytest.fixture(scope="module")
def raw_dataset(tmp_path_factory):
    from lava_proprio.data import write_dataset

    rng = np.random.default_rng(4)
    fs, n, samples = 350.0, 3, 140  # 400 ms trials
    t = np.arange(samples) / fs
    raw = np.stack([np.stack([0.5 + 0.45 * np.sin(2 * np.pi * (1.5 + 0.7 * c + 0.4 * k) * t + c)
                              for c in range(4)]) for k in range(n)]).astype(np.float32)
    raw += rng.normal(0, 0.01, raw.shape).astype(np.float32)
    path = tmp_path_factory.mktemp("data") / "raw.h5"
    write_dataset(path, raw, np.array([0, 1, 2]), fs, ["a", "b", "c", "d"],
                  channel_names=["s0", "s1", "s2", "s3"],
                  calibration=np.tile([0.0, 1.0], (4, 1)))
    return path


@pytest.mark.parametrize("merge", [False, True], ids=["decision-process", "merged"])
def test_file_graph_decides_every_trial_like_the_batch_pipeline(hybrid_net, raw_dataset, merge):
    from lava_proprio.data import read_dataset
    from lava_proprio.deploy import FixedPointNetwork, load_layers, read_model_info
    from lava_proprio.deploy.graph import build_graph
    from lava_proprio.deploy.verify import encode_trials

    _, model = hybrid_net
    g = build_graph(model, f"file:{raw_dataset}:2,0", margin=4, pause_ms=20, merge_decision=merge)
    assert g.trials == [2, 0]
    try:
        g.run()
        res = g.results()
    finally:
        g.stop()
    hist, counts = res["history"], res["counts"]
    # the batch path: encoder API per trial (seeded by the trial index) + integer network
    data = read_dataset(raw_dataset)
    spikes = encode_trials(data, [2, 0], read_model_info(model))
    net = FixedPointNetwork(load_layers(model))
    want = np.stack([net.run(s).sum(axis=1) for s in spikes])
    assert want.sum() > 20
    assert hist[:, 0].tolist() == [2, 0]
    assert hist[:, 1].tolist() == [2, 0]  # labels recorded from the file
    assert hist[:, 5].tolist() == [s.shape[1] for s in spikes]  # steps counted per trial
    np.testing.assert_array_equal(counts, want)
    np.testing.assert_array_equal(hist[:, 2], np.where(want.sum(1) > 0, want.argmax(1), -1))


def test_netx_graph_matches_once_states_have_decayed(hybrid_net, raw_dataset):
    """The chip path: netx's processes (RF-IZ fix) in the same graph.

    netx's processes cannot be reset from the graph; a 600 ms pause lets every
    integer state decay to exactly 0, after which the next trial is again
    bit-exact with the batch pipeline.
    """
    from lava_proprio.data import read_dataset
    from lava_proprio.deploy import FixedPointNetwork, load_layers, read_model_info
    from lava_proprio.deploy.graph import build_graph
    from lava_proprio.deploy.verify import encode_trials

    _, model = hybrid_net
    g = build_graph(model, f"file:{raw_dataset}:1,2", network="netx", pause_ms=600)
    try:
        g.run()
        res = g.results()
    finally:
        g.stop()
    spikes = encode_trials(read_dataset(raw_dataset), [1, 2], read_model_info(model))
    net = FixedPointNetwork(load_layers(model))
    want = np.stack([net.run(s).sum(axis=1) for s in spikes])
    np.testing.assert_array_equal(res["counts"], want)


@pytest.mark.parametrize("setting, message", [
    ({"window_ms": 0}, "window_ms must be at least 1, got 0"),
    ({"window_ms": "abc"}, "window_ms must be a whole number, got 'abc'"),
    ({"limits": "abc"}, "limits must be one of ('slayer', 'loihi'), got 'abc'"),
    ({"pause_ms": "abc"}, "FileSource: pause_ms must be a whole number, got 'abc'"),
    ({"pause_ms": -1}, "FileSource: pause_ms must be at least 0, got -1"),
])
def test_bad_graph_settings_are_refused_by_name_before_lava_starts(hybrid_net, raw_dataset, setting, message):
    # before, window_ms=0 fell back to the trial's length, "abc" and an unknown limits passed (unread
    # with a file source; limits failed later inside the running graph) and a pause of "abc" failed in int()
    from lava_proprio.deploy.graph import build_graph

    with pytest.raises(ValueError) as caught:
        build_graph(hybrid_net[1], f"file:{raw_dataset}:0", **setting)
    assert str(caught.value) == message


def _relabelled(src, dst, names):
    """``src`` with its classes renamed and reordered: trial k keeps its object, now under ``names``."""
    import shutil

    import h5py

    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        old = [n.decode() if isinstance(n, bytes) else str(n) for n in f["label_names"][()]]
        labels = f["labels"][()]
        new_index = {name: names.index(name) if name in names else None for name in old}
        renamed = [n for n in names]
        del f["label_names"]
        f["label_names"] = np.array(renamed, dtype=h5py.string_dtype())
        f["labels"][...] = [new_index[old[k]] if new_index[old[k]] is not None else names.index("x")
                            for k in labels]
    return dst


def test_a_file_that_lists_its_classes_otherwise_is_scored_by_class_name(hybrid_net, raw_dataset, tmp_path):
    """A recording whose objects are listed in another order, or include one the model never saw:
    labels are matched to the model's classes by name, and an unknown class's trials play unscored."""
    from lava_proprio.deploy.graph import build_graph, labels_as_classes

    def history(path):
        g = build_graph(hybrid_net[1], f"file:{path}:0-2", margin=4, pause_ms=20)
        try:
            g.run()
            return g, g.results()["history"]
        finally:
            g.stop()

    _, plain = history(raw_dataset)
    reordered, hist = history(_relabelled(raw_dataset, tmp_path / "reordered.h5", ["d", "c", "b", "a"]))
    assert hist[:, 1].tolist() == plain[:, 1].tolist() == [0, 1, 2]  # the model's a, b, c
    assert hist[:, 2].tolist() == plain[:, 2].tolist() and not reordered.unknown_classes
    # trial 2's object ("c") is not one the model knows: played, decided, not scored
    novel, hist = history(_relabelled(raw_dataset, tmp_path / "novel.h5", ["a", "b", "x", "d"]))
    assert hist[:, 1].tolist() == [0, 1, -1] and hist[:, 2].tolist() == plain[:, 2].tolist()
    assert novel.unknown_classes == ["x"]
    # the same rule on its own
    got, unknown = labels_as_classes([0, 1, 2, 1], ["b", "zz", "a"], ["a", "b", "c"])
    assert got.tolist() == [1, -1, 0, -1] and unknown == ["zz"]
