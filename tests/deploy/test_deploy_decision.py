"""Decision rule (numpy) and source specs."""

import numpy as np
import pytest

from lava_proprio.deploy.decision import DecisionState, decide_batch, leading
from lava_proprio.deploy.graph import parse_source, parse_trials


def test_leading_class_and_margin():
    assert leading(np.array([0, 0, 0])) == (-1, 0)
    assert leading(np.array([3, 5, 5])) == (1, 0)  # first on ties, like torch.argmax
    assert leading(np.array([9, 2, 4])) == (0, 5)


def test_window_mode_splits_a_stream_without_trial_boundaries():
    st = DecisionState(2, margin=2, window=4)
    spikes = np.array([[1, 1], [1, 0], [1, 0], [0, 0], [0, 1], [0, 1], [0, 1], [0, 0], [0, 0]])
    events = [e for s in spikes for e in st.update(s)]
    kinds = [k for k, _ in events]
    assert kinds == ["early", "end", "early", "end"]
    hist, counts = st.finished()
    assert counts.tolist() == [[3, 1], [0, 3]]
    assert hist[:, 2].tolist() == [0, 1]
    assert hist[:, 4].tolist() == [3, 2]  # steps into each window when the flag rose


def test_decide_batch_matches_argmax_of_counts():
    rng = np.random.default_rng(0)
    out = rng.random((6, 4, 200)) < rng.random((6, 4, 1)) * 0.3
    res = decide_batch(out, margin=5)
    np.testing.assert_array_equal(res["counts"], out.sum(axis=2))
    np.testing.assert_array_equal(res["decision"], out.sum(axis=2).argmax(axis=1))
    for n in range(6):  # the early step is the first time the margin reaches 5
        c = np.cumsum(out[n], axis=1)
        top = np.sort(c, axis=0)
        first = np.flatnonzero(top[-1] - top[-2] >= 5)
        assert res["early_step"][n] == (first[0] + 1 if first.size else -1)


def test_history_ring_keeps_the_newest_trials():
    st = DecisionState(2, margin=1, max_trials=3)
    for k in range(5):
        st.update([1, 0], trial=k)
    st.flush()
    hist, _ = st.finished()
    assert hist[:, 0].tolist() == [2, 3, 4]


def test_source_specs():
    assert parse_source("file:data/x.h5").trials is None
    s = parse_source("file:data/x.h5:0-3,7")
    assert (s.kind, s.target, s.trials) == ("file", "data/x.h5", [0, 1, 2, 3, 7])
    s = parse_source("serial:socket://localhost:7000")
    assert (s.kind, s.target) == ("serial", "socket://localhost:7000")
    with pytest.raises(ValueError, match="expected file:DATA.h5"):
        parse_source("tcp://x")
    with pytest.raises(ValueError, match="end before start"):
        parse_trials("5-2")
    with pytest.raises(ValueError, match="margin must be at least 1"):
        DecisionState(3, margin=0)
