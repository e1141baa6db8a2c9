"""Trials of different lengths: losses, decisions and training see only each trial's valid part.

The dataset is an HDF5 file whose trials last 0.3 s or 1.5 s (5-fold), written
and read back with the data API; spikes and readings are padded to 1.5 s
(silence / the last reading held), as recorded files of varying length are.
"""

import numpy as np
import pytest
import torch

from lava_proprio.models import HybridSNN, KNNRaw, KNNSpike, LSTMClassifier
from lava_proprio.models.loss import SpikeRateLoss, StepCrossEntropy

FS = 350.0
SHORT_MS, LONG_MS = 300, 1500  # 5-fold
N_SENSORS = 4


def write_two_length_dataset(path, n_per_class, seed):
    """Two classes told apart by rates (spikes) and plateaus (readings); every other trial is short."""
    from lava_proprio.data import ProprioData, write_data

    rng = np.random.default_rng(seed)
    labels = np.repeat([0, 1], n_per_class)
    steps_ms = np.where(np.arange(labels.size) % 2 == 0, SHORT_MS, LONG_MS).astype(np.int64)
    samples = np.round(steps_ms * FS / 1000.0).astype(np.int64)
    spikes = np.zeros((labels.size, 2 * N_SENSORS, LONG_MS), bool)
    raw = np.zeros((labels.size, N_SENSORS, int(samples.max())), np.float32)
    for i, c in enumerate(labels):
        rate = np.full(2 * N_SENSORS, 0.015)
        rate[c::2] = 0.06  # class c: channels c, c+2, ... at 60 Hz, the others at 15 Hz
        spikes[i, :, : steps_ms[i]] = rng.random((2 * N_SENSORS, steps_ms[i])) < rate[:, None]
        raw[i, :, : samples[i]] = 0.3 + 0.4 * c + 0.05 * rng.standard_normal((N_SENSORS, samples[i]))
    data = ProprioData(
        raw=raw, labels=labels, sample_rate_hz=FS, label_names=["small", "large"],
        channel_names=[f"sensor{s}" for s in range(N_SENSORS)],
        calibration=np.tile([0.0, 1.0], (N_SENSORS, 1)), lengths=samples,
        spikes=spikes, spike_lengths=steps_ms, encoder={"synthetic": "two lengths"},
        attrs={"kind": "imported", "source": __name__},
    )
    write_data(path, data)
    return path


@pytest.fixture(scope="module")
def two_lengths(tmp_path_factory):
    from lava_proprio.data import read_dataset

    d = read_dataset(write_two_length_dataset(tmp_path_factory.mktemp("len") / "two.h5", 12, seed=0))
    assert sorted(set(d.spike_lengths.tolist())) == [SHORT_MS, LONG_MS]
    assert d.spikes.shape[-1] == LONG_MS and d.raw.shape[-1] == round(LONG_MS * FS / 1000)
    return d


def _other_tail(x, lengths, seed, spikes=True):
    """``x`` with every trial's padding replaced by other content."""
    rng = np.random.default_rng(seed)
    y = np.array(x, copy=True)
    for i, n in enumerate(lengths):
        tail = y[i, :, n:]
        y[i, :, n:] = rng.random(tail.shape) < 0.3 if spikes else rng.normal(3.0, 1.0, tail.shape)
    return y


def _loss_and_grads(model, loss, x, y, lengths):
    from lava_proprio.models.fitting import enable_accel

    enable_accel()
    model.zero_grad()
    value = loss(model(torch.as_tensor(x, dtype=torch.float32)), torch.as_tensor(y), lengths)
    value.backward()
    return value.detach(), [p.grad.clone() for p in model.parameters() if p.grad is not None]


@pytest.mark.parametrize("kind", ["snn", "lstm"])
def test_masked_losses_ignore_the_padded_tail(two_lengths, kind):
    d = two_lengths
    idx = np.arange(6)  # short and long trials of both classes
    torch.manual_seed(0)
    if kind == "snn":
        model, loss = HybridSNN(2 * N_SENSORS, 2, hidden=(16, 16)), SpikeRateLoss()
        x, lengths = d.spikes[idx], d.spike_lengths[idx]
    else:
        model, loss = LSTMClassifier(N_SENSORS, 2, hidden=(8, 8)), StepCrossEntropy()
        x, lengths = d.raw[idx], d.lengths[idx]
    x2 = _other_tail(x, lengths, seed=1, spikes=kind == "snn")
    y = d.labels[idx]
    v1, g1 = _loss_and_grads(model, loss, x, y, lengths)
    v2, g2 = _loss_and_grads(model, loss, x2, y, lengths)
    assert v1 > 0 and len(g1) == len(g2) > 0
    torch.testing.assert_close(v1, v2, rtol=1e-6, atol=0)
    for a, b in zip(g1, g2):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-9)
    # the same loss over the whole padded array does see the tail
    u1, _ = _loss_and_grads(model, loss, x, y, None)
    u2, _ = _loss_and_grads(model, loss, x2, y, None)
    assert abs(float(u1 - u2)) > 1e-3 * float(u1)


def test_masked_spike_rate_is_slayers_rate_on_the_valid_steps():
    import lava.lib.dl.slayer as slayer

    rng = np.random.default_rng(2)
    out = torch.as_tensor(rng.random((3, 4, 500)) < 0.2, dtype=torch.float32)
    labels, lengths = torch.tensor([0, 3, 1]), np.array([500, 120, 37])
    want = sum(float(slayer.loss.SpikeRate(0.5, 0.1, reduction="sum")(out[i : i + 1, :, :n], labels[i : i + 1]))
               for i, n in enumerate(lengths))
    assert float(SpikeRateLoss(0.5, 0.1)(out, labels, lengths)) == pytest.approx(want, rel=1e-6)
    # no lengths: SLAYER's loss unchanged
    assert float(SpikeRateLoss(0.5, 0.1)(out, labels)) == float(slayer.loss.SpikeRate(0.5, 0.1)(out, labels))
    # moving window: the padding's steps drop out of the sum
    full = SpikeRateLoss(0.5, 0.1, moving_window=20)(out[1:2, :, :120], labels[1:2])
    masked = SpikeRateLoss(0.5, 0.1, moving_window=20)(out[1:2], labels[1:2], [120])
    assert float(masked) == pytest.approx(float(full), rel=1e-6)


def test_moving_window_rate_is_slayers_and_so_is_its_gradient():
    import lava.lib.dl.slayer as slayer

    rng = np.random.default_rng(3)
    spikes = torch.as_tensor(rng.random((3, 4, 700)) < 0.2, dtype=torch.float32)
    labels = torch.tensor([0, 3, 1])
    for window in (1, 25, 300):
        ours = spikes.clone().requires_grad_()
        theirs = spikes.clone().requires_grad_()
        a = SpikeRateLoss(0.5, 0.1, moving_window=window)(ours, labels)
        b = slayer.loss.SpikeRate(0.5, 0.1, moving_window=window)(theirs, labels[:, None].expand(3, 700))
        a.backward(), b.backward()
        assert float(a) == pytest.approx(float(b), rel=1e-5)
        torch.testing.assert_close(ours.grad, theirs.grad, rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="moving_window"):
        SpikeRateLoss(moving_window=0)


@pytest.mark.parametrize("name", ["hybrid", "lstm", "knn-spike", "knn-raw"])
def test_decisions_over_time_use_only_the_valid_part(two_lengths, name):
    d = two_lengths
    spikes = name in ("hybrid", "knn-spike")
    x = d.spikes if spikes else d.raw
    lengths = d.spike_lengths if spikes else d.lengths
    torch.manual_seed(0)
    if name == "hybrid":
        model = HybridSNN(2 * N_SENSORS, 2, hidden=(16, 16), weight_scale=3.0)
    elif name == "lstm":
        model = LSTMClassifier(N_SENSORS, 2, hidden=(8, 8))
    elif name == "knn-spike":
        model = KNNSpike(2 * N_SENSORS, 2, window_ms=100).fit(x[:16], d.labels[:16])
    else:
        model = KNNRaw(N_SENSORS, 2, sample_rate_hz=FS).fit(x[:16], d.labels[:16])
    test = np.arange(16, 24)
    xt, lt = x[test], lengths[test]
    t_ms, preds = model.predictions_over_time(xt, step_ms=100, lengths=lt)
    _, preds2 = model.predictions_over_time(_other_tail(xt, lt, seed=3, spikes=spikes), step_ms=100, lengths=lt)
    np.testing.assert_array_equal(preds, preds2)  # the padding changes nothing
    short = d.spike_lengths[test] == SHORT_MS
    assert short.any() and (~short).any()
    after = t_ms >= SHORT_MS
    # a short trial keeps the decision it had at its end
    np.testing.assert_array_equal(preds[after][:, short], np.broadcast_to(preds[t_ms == SHORT_MS][:, short],
                                                                          (after.sum(), short.sum())))
    np.testing.assert_array_equal(model.predict(xt, lengths=lt), preds[-1])


def test_models_trained_by_the_protocol_on_two_lengths_classify_short_and_long_trials(tmp_path):
    """``run_protocol`` on the file: the losses, decisions and evaluation get each trial's length."""
    from lava_proprio.data import read_dataset
    from lava_proprio.training.protocol import run_protocol
    from lava_proprio.training.run_dir import RunDir, read_json

    path = write_two_length_dataset(tmp_path / "two.h5", 20, seed=5)
    res = run_protocol(path, tmp_path / "run", models="hybrid,cuba,knn-spike", epochs=12, repeats=1,
                       hidden=(32, 32), lr=0.01, batch_size=8, window_ms=100, train_fraction=0.6,
                       lr_schedule="cosine", progress=False, report=False, log=lambda *a, **k: None)
    d = read_dataset(path)
    test = RunDir(tmp_path / "run").test_indices()
    short = d.spike_lengths[test] == SHORT_MS
    assert short.sum() >= 5 and (~short).sum() >= 5
    for key in ("hybrid", "cuba", "knn-spike"):
        ev = read_json(RunDir(tmp_path / "run").eval_path(key, 0))
        right = np.asarray(ev["predictions"]) == np.asarray(ev["labels"])
        # the short trials are classified from their 300 ms, not from 1.5 s of padding
        assert right[short].mean() >= 0.9 and right[~short].mean() >= 0.9, (key, right[short], right[~short])
        assert res[key]["accuracy_mean"] >= 0.9


def test_a_trial_shorter_than_the_window_is_one_window():
    rng = np.random.default_rng(4)
    out = torch.as_tensor(rng.random((2, 3, 400)) < 0.3, dtype=torch.float32)
    labels, lengths = torch.tensor([2, 0]), [400, 150]
    loss = SpikeRateLoss(0.5, 0.1, moving_window=300)
    # the short trial (150 < 300 steps): its whole-trial rate's squared error at each of its 150 steps
    rate = out[1, :, :150].mean(dim=-1)
    target = torch.tensor([0.5, 0.1, 0.1])
    short = float(((rate - target) ** 2).sum() * 150)
    long = float(SpikeRateLoss(0.5, 0.1, moving_window=300)(out[:1], labels[:1]))  # a whole window fits
    assert float(loss(out, labels, lengths)) == pytest.approx(long + short, rel=1e-5)
    # ... so its padding does not matter and a target it cannot reach is not asked of it
    padded = out.clone()
    padded[1, :, 150:] = 1.0
    assert float(loss(padded, labels, lengths)) == pytest.approx(long + short, rel=1e-5)


def test_before_the_onset_every_output_is_asked_for_the_false_rate():
    import lava.lib.dl.slayer as slayer

    rng = np.random.default_rng(5)
    spikes = torch.as_tensor(rng.random((3, 4, 600)) < 0.2, dtype=torch.float32)
    labels, onset, window = torch.tensor([0, 3, 1]), 250, 100
    ours = spikes.clone().requires_grad_()
    theirs = spikes.clone().requires_grad_()
    a = SpikeRateLoss(0.5, 0.1, moving_window=window, onset=onset)(ours, labels)
    # by hand: the causal moving-window rate (steps before the first count as silent) against a
    # target that names the class from the onset on, every output at the false rate before it
    rate = torch.nn.functional.conv1d(torch.nn.functional.pad(theirs.reshape(12, 1, 600), (window - 1, 0)),
                                      torch.ones(1, 1, window) / window).reshape(3, 4, 600)
    target = torch.full((3, 4, 600), 0.1)
    for n, c in enumerate(labels.tolist()):
        target[n, c, onset:] = 0.5
    b = ((rate - target) ** 2).sum()
    a.backward(), b.backward()
    assert float(a) == pytest.approx(float(b), rel=1e-5)
    torch.testing.assert_close(ours.grad, theirs.grad, rtol=1e-4, atol=1e-6)
    # it asks less of the early steps than the loss without an onset, and nothing changes after it
    plain = SpikeRateLoss(0.5, 0.1, moving_window=window)
    assert float(a) != pytest.approx(float(plain(spikes, labels)), rel=1e-3)
    late = spikes.clone()
    late[..., :onset] = 0
    grad_late = late.clone().requires_grad_()
    SpikeRateLoss(0.5, 0.1, moving_window=window, onset=onset)(grad_late, labels).backward()
    grad_plain = late.clone().requires_grad_()
    plain(grad_plain, labels).backward()
    torch.testing.assert_close(grad_late.grad[..., onset + window:], grad_plain.grad[..., onset + window:])
    # a fraction of each trial's valid length: the trial of 600 steps from step 200, the one of 300 from 100
    third = SpikeRateLoss(0.5, 0.1, moving_window=window, onset=1 / 3)
    lengths = [600, 300, 600]
    by_steps = [SpikeRateLoss(0.5, 0.1, moving_window=window, onset=k)(spikes[n:n + 1, :, :lengths[n]], labels[n:n + 1])
                for n, k in enumerate((200, 100, 200))]
    assert float(third(spikes, labels, lengths)) == pytest.approx(float(sum(by_steps)), rel=1e-5)
    for bad in (-1, 2.5, 1.0 + 1e-9, True, "1/3"):
        with pytest.raises(ValueError, match="onset"):
            SpikeRateLoss(moving_window=window, onset=bad)
    with pytest.raises(ValueError, match="moving window"):
        SpikeRateLoss(onset=10)
