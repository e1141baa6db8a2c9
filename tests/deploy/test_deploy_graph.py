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
