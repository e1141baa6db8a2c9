"""LSTMClassifier, KNNRaw, KNNSpike: learning, accuracy over time, persistence."""

import numpy as np
import pytest
import torch

from lava_proprio.models import KNNRaw, KNNSpike, LSTMClassifier, load_model
from lava_proprio.training.synthetic import rate_spikes, shape_raw

FS = 350.0


@pytest.fixture(scope="module")
def shape_task():
    x, y = shape_raw(20, 3, 4, 70, FS, seed=0)
    xt, yt = shape_raw(20, 3, 4, 70, FS, seed=1)
    return x, y, xt, yt


@pytest.fixture(scope="module")
def lstm(shape_task):
    x, y, xt, yt = shape_task
    torch.manual_seed(0)
    model = LSTMClassifier(4, 3, hidden=(16, 16), sample_rate_hz=FS)
    model.fit(x, y, epochs=20, lr=0.01, batch_size=8, progress=False)
    return model


def test_lstm_learns_curve_shapes_and_classifies_at_every_step(lstm, shape_task):
    x, y, xt, yt = shape_task
    # same mean and amplitude in every class: only the shape over time differs
    assert np.ptp([x[y == c].mean() for c in range(3)]) < 0.05
    # 60 test trials, chance 1/3 (seeds 0-3 give 0.67-0.98)
    assert lstm.score(xt, yt) >= 0.6
    with torch.no_grad():
        out = lstm.eval()(torch.as_tensor(xt))
    assert out.shape == (60, 3, 70)  # a decision at every sample
    t_ms, acc = lstm.accuracy_over_time(xt, yt, step_ms=50)
    assert list(t_ms) == [50, 100, 150, 200]
    # the decision at t is the output at the last sample recorded by t (17 samples at 50 ms)
    np.testing.assert_array_equal(
        lstm.predictions_over_time(xt, step_ms=50)[1][0], out[:, :, 16].argmax(1).numpy()
    )
    assert acc[-1] == pytest.approx(lstm.score(xt, yt))


def test_lstm_standardises_with_training_statistics_and_round_trips(lstm, shape_task, tmp_path):
    x, _, xt, _ = shape_task
    np.testing.assert_allclose(lstm.input_mean.numpy(), x.mean(axis=(0, 2)), rtol=1e-4)
    again = load_model(lstm.save(tmp_path / "lstm.pt"))
    assert isinstance(again, LSTMClassifier) and again.sample_rate_hz == FS
    np.testing.assert_array_equal(again.predict(xt), lstm.predict(xt))
    torch.testing.assert_close(again.input_std, lstm.input_std)


def test_lstm_on_padded_trials_decides_at_the_last_real_sample(lstm, shape_task):
    _, _, xt, yt = shape_task
    lengths = np.full(len(xt), 35)
    padded = xt.copy()
    padded[..., 35:] = 5.0  # garbage after the end must not matter
    np.testing.assert_array_equal(
        lstm.predict(padded, lengths=lengths),
        lstm.predictions_over_time(xt, step_ms=100)[1][0],  # 100 ms = 35 samples
    )


def test_knn_raw_chooses_k_by_cross_validation_and_learns(shape_task, tmp_path):
    x, y, xt, yt = shape_task
    knn = KNNRaw(4, 3, sample_rate_hz=FS, k_grid=(1, 3, 5, 7)).fit(x, y)
    assert knn.k_ in (1, 3, 5, 7) and set(knn.cv_scores_) == {1, 3, 5, 7}
    assert knn.cv_scores_[knn.k_] == max(knn.cv_scores_.values())
    assert knn.score(xt, yt) >= 0.8
    again = KNNRaw.load(knn.save(tmp_path / "knn.pt"))
    assert again.k_ == knn.k_
    np.testing.assert_array_equal(again.predict(xt), knn.predict(xt))
    payload = torch.load(tmp_path / "knn.pt", weights_only=True)
    assert set(payload["arrays"]) == {"train_features", "train_labels", "mean", "std"}


def test_knn_spike_uses_only_windows_closed_by_t():
    # the classes differ only after 150 ms: before, kNN must be at chance
    x, y = rate_spikes(15, 3, 6, 400, silent_ms=150, seed=0)
    xt, yt = rate_spikes(10, 3, 6, 400, silent_ms=150, seed=1)
    knn = KNNSpike(6, 3, window_ms=100).fit(x, y)
    assert knn.window_counts(x).shape == (45, 6, 4)
    t_ms, acc = knn.accuracy_over_time(xt, yt)
    assert list(t_ms) == [100, 200, 300, 400]
    assert acc[0] == pytest.approx(1 / 3)  # the only closed window is all zeros
    assert acc[2] >= 0.9 and acc[3] >= 0.9
    # sliding windows: 100 ms every 50 ms
    sliding = KNNSpike(6, 3, window_ms=100, stride_ms=50).fit(x, y)
    assert sliding.window_counts(x).shape == (45, 6, 7)
    counts = sliding.window_counts(x[:1])
    assert counts[0, 2, 3] == x[0, 2, 150:250].sum()


def test_knn_spike_round_trip_and_bad_input(tmp_path):
    x, y = rate_spikes(10, 3, 6, 200, seed=0)
    knn = KNNSpike(6, 3).fit(x, y)
    again = load_model(knn.save(tmp_path / "k.pt"))
    np.testing.assert_array_equal(again.predict(x), knn.predict(x))
    with pytest.raises(ValueError, match="fitted on 200 ms"):
        again.predict(x[..., :150])
    with pytest.raises(ValueError, match="not fitted"):
        KNNSpike(6, 3).predict(x)
    with pytest.raises(ValueError, match=r"\(trials, 6, time\)"):
        knn.predict(x[:, :4])
    with pytest.raises(ValueError, match="not a KNNRaw"):
        KNNRaw.load(tmp_path / "k.pt")
    with pytest.raises(FileNotFoundError):
        load_model(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="junk.pt"):
        load_model(tmp_path / "junk.pt")
    # a dataset or an exported .net given for a saved model: said so, not torch's weights_only advice
    import h5py

    with h5py.File(tmp_path / "data.h5", "w") as f:
        f["raw"] = np.zeros((1, 2, 3))
    with pytest.raises(ValueError, match=r"data\.h5: is an HDF5 file .* not a model saved by \.save\(\)") as err:
        load_model(tmp_path / "data.h5")
    assert "weights_only" not in str(err.value)


def test_raw_models_use_every_sample_when_the_trial_length_is_not_whole_ms():
    # 100 samples at 350 Hz = 285.7 ms; only the last sample tells the classes apart
    rng = np.random.default_rng(0)
    y = np.repeat(np.arange(3), 6)
    x = (0.01 * rng.standard_normal((18, 2, 100))).astype(np.float32)
    x[:, :, -1] += y[:, None]
    xt = (0.01 * rng.standard_normal((18, 2, 100))).astype(np.float32)
    xt[:, :, -1] += y[:, None]
    knn = KNNRaw(2, 3, sample_rate_hz=FS, k_grid=(1,)).fit(x, y)
    assert knn.score(xt, y) == 1.0
    torch.manual_seed(0)
    lstm = LSTMClassifier(2, 3, hidden=(4, 4), sample_rate_hz=FS)
    with torch.no_grad():
        out = lstm.eval()(torch.as_tensor(xt))
    np.testing.assert_array_equal(lstm.predict(xt), out[:, :, -1].argmax(1).numpy())


@pytest.mark.parametrize("cls, name, bad, message", [
    (KNNRaw, "sample_rate_hz", "abc", "sample_rate_hz must be a positive number, got 'abc'"),
    (KNNRaw, "sample_rate_hz", 0, "sample_rate_hz must be a positive number, got 0"),
    (KNNRaw, "k_grid", (1, "x"), "k_grid's k must be a whole number, got 'x'"),
    (KNNRaw, "cv_folds", "abc", "cv_folds must be a whole number, got 'abc'"),
    (KNNSpike, "window_ms", "abc", "window_ms must be a whole number, got 'abc'"),
    (KNNSpike, "stride_ms", 0, "stride_ms must be at least 1, got 0"),
    (LSTMClassifier, "hidden", "abc", "hidden must be two positive layer sizes, got 'abc'"),
    (LSTMClassifier, "hidden", (4, 2.5), "hidden's layer size must be a whole number, got 2.5"),
    (LSTMClassifier, "sample_rate_hz", "abc", "sample_rate_hz must be a positive number, got 'abc'"),
])
def test_a_baseline_parameter_of_the_wrong_kind_is_refused_by_name(cls, name, bad, message):
    # before, int() and float() failed with their own messages ("invalid literal for int()"),
    # naming no parameter, and a sample rate as text failed on a comparison
    with pytest.raises(ValueError) as caught:
        cls(4, 3, **{name: bad})
    assert str(caught.value) == message


@pytest.mark.parametrize("key", ["hybrid", "cuba", "lstm", "knn-spike"])
def test_get_params_rebuilds_the_same_model(key):
    """scikit-learn's contract: the constructor's parameters, enough to build the same estimator."""
    from lava_proprio.models import CubaSNN, HybridSNN, KNNSpike, LSTMClassifier

    model = {
        "hybrid": lambda: HybridSNN(8, 3, hidden=(8, 8), time_cells=4, time_cell_relay=1.0, rf_period=500.0,
                                    cuba_threshold=(1.25, 1.5, 1.5)),
        "cuba": lambda: CubaSNN(8, 3, hidden=(6, 4), rate_window=100),
        "lstm": lambda: LSTMClassifier(4, 3, hidden=(5, 5)),
        "knn-spike": lambda: KNNSpike(8, 3, window_ms=50),
    }[key]()
    params = model.get_params()
    again = type(model)(**params)
    assert again.get_params() == params and params == model.config()
    if hasattr(model, "parameters"):  # the same network: every weight's shape
        assert [tuple(p.shape) for p in again.parameters()] == [tuple(p.shape) for p in model.parameters()]
