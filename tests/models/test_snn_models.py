"""HybridSNN / CubaSNN: lava-dl blocks, learning a timing-only task, persistence."""

import inspect

import h5py
import numpy as np
import pytest
import torch

import lava.lib.dl.slayer as slayer
from lava_proprio.models import CubaSNN, HybridSNN, KNNSpike, load_model
from lava_proprio.models import snn
from lava_proprio.models.snn import PAPER_NETWORK
from lava_proprio.training.synthetic import timing_spikes

SILENT_MS = 100  # the first 100 ms carry no spikes: accuracy there must be chance


@pytest.fixture(scope="module")
def timing_task():
    x, y = timing_spikes(20, 3, 8, 300, silent_ms=SILENT_MS, seed=0)
    xt, yt = timing_spikes(20, 3, 8, 300, silent_ms=SILENT_MS, seed=1)
    return x, y, xt, yt


@pytest.fixture(scope="module", params=[HybridSNN, CubaSNN])
def trained(request, timing_task):
    x, y, xt, yt = timing_task
    torch.manual_seed(0)
    model = request.param(8, 3, hidden=(32, 32))
    model.fit(x, y, epochs=8, lr=0.01, batch_size=8, eval_data=(xt, yt), progress=False, seed=0)
    return model


def _neurons(hyb, cub):
    """(RF-IZ threshold, period, decay), [(threshold, current decay, voltage decay) per CUBA layer]."""
    rf = hyb.blocks[0].neuron
    rf_params = (rf.threshold, float(np.ravel(rf.period)[0]), float(np.ravel(rf.decay)[0]))
    cuba = [(b.neuron.threshold, float(b.neuron.current_decay) / b.neuron.p_scale,
             float(b.neuron.voltage_decay) / b.neuron.p_scale) for b in list(hyb.blocks[1:]) + list(cub.blocks)]
    return rf_params, cuba


@pytest.mark.parametrize("preset", ["paper", "default"])
def test_blocks_match_the_paper_layers_and_the_default(preset):
    params = {k: v for k, v in PAPER_NETWORK.items() if k != "hidden"} if preset == "paper" else {}
    hyb, cub = HybridSNN(8, 5, hidden=(12, 7), **params), CubaSNN(8, 5, hidden=(12, 7), **params)
    assert [type(b) for b in hyb.blocks] == [slayer.block.rf_iz.Dense, slayer.block.cuba.Dense,
                                             slayer.block.cuba.Dense]
    assert all(type(b) is slayer.block.cuba.Dense for b in cub.blocks)
    # the paper's Table II, or the default network (docs/training.md); lava-dl keeps decays
    # on Loihi's 12-bit fixed-point scale
    rf, cuba = _neurons(hyb, cub)
    if preset == "paper":
        want_rf, voltage = (1.0, 10.0, 0.02), [0.03] * 5
    else:
        want_rf, voltage = (1.0, 100.0, 0.005), [0.002, 0.002, 0.03, 0.002, 0.002]
    assert rf == pytest.approx(want_rf, rel=0.01, abs=1e-3)
    assert [x for layer in cuba for x in layer] == pytest.approx([x for v in voltage for x in (1.25, 0.25, v)],
                                                                  abs=1e-3)
    assert all(b.delay is None for b in list(hyb.blocks) + list(cub.blocks))  # nothing netx would not get
    out = hyb(torch.zeros(2, 8, 50))
    assert out.shape == (2, 5, 50)


def test_cuba_threshold_per_layer(tmp_path):
    """One threshold per CUBA layer, as cuba_voltage_decay; the hybrid's RF-IZ first layer keeps
    rf_threshold and ignores the first value."""
    cub = CubaSNN(8, 3, hidden=(8, 8), cuba_threshold=[1.0, 1.5, 2.0])
    hyb = HybridSNN(8, 3, hidden=(8, 8), cuba_threshold=[1.0, 1.5, 2.0], rf_threshold=0.75)
    assert [float(b.neuron.threshold) for b in cub.blocks] == [1.0, 1.5, 2.0]
    assert [float(b.neuron.threshold) for b in hyb.blocks] == [0.75, 1.5, 2.0]
    again = load_model(hyb.save(tmp_path / "h.pt"))
    assert again.config()["cuba_threshold"] == [1.0, 1.5, 2.0]
    assert [float(b.neuron.threshold) for b in again.blocks] == [0.75, 1.5, 2.0]
    # one value is every layer's
    assert [float(b.neuron.threshold) for b in CubaSNN(8, 3, cuba_threshold=1.5).blocks] == [1.5] * 3


def test_neuron_and_loss_parameters_are_saved_with_the_model(tmp_path):
    torch.manual_seed(0)
    model = HybridSNN(8, 3, hidden=(8, 8), rf_period=40, rf_decay=0.01, rf_threshold=2.0,
                      cuba_voltage_decay=[0.03, 0.01, 0.004], cuba_threshold=1.5, true_rate=0.4, false_rate=0.05)
    # the constructor keeps its parameters as given; config() lists every one of them
    assert model.config()["cuba_voltage_decay"] == [0.03, 0.01, 0.004] and model.config()["balance"] == "default"
    assert set(model.config()) == set(inspect.signature(HybridSNN.__init__).parameters) - {"self"}
    again = load_model(model.save(tmp_path / "m.pt"))
    assert again.config() == model.config()
    assert _neurons(again, CubaSNN(8, 3))[0] == pytest.approx((2.0, 40.0, 0.01), rel=0.01, abs=1e-3)
    assert [float(b.neuron.voltage_decay) / 4096 for b in again.blocks[1:]] == pytest.approx([0.01, 0.004], abs=1e-4)
    assert again.blocks[1].neuron.threshold == pytest.approx(1.5)
    loss = again.make_loss()
    assert (loss.true_rate, loss.false_rate) == (0.4, 0.05)
    x = torch.as_tensor(timing_spikes(2, 2, 8, 60, spikes_per_channel=4)[0], dtype=torch.float32)
    with torch.no_grad():
        assert torch.equal(model.eval()(x), again.eval()(x))
    # a file from before these parameters were saved was built with the paper's neurons
    paper = {k: v for k, v in PAPER_NETWORK.items() if k != "hidden"}
    before = HybridSNN(8, 3, hidden=(8, 8), **paper)
    payload = torch.load(before.save(tmp_path / "p.pt"), weights_only=True)
    payload["kwargs"] = {k: payload["kwargs"][k] for k in ("n_inputs", "n_classes", "hidden", "weight_scale",
                                                           "weight_norm", "balance", "hold_balance", "input_gain")}
    torch.save(payload, tmp_path / "old.pt")
    old = load_model(tmp_path / "old.pt")
    assert {k: old.config()[k] for k in paper} == {k: before.config()[k] for k in paper}
    assert _neurons(old, CubaSNN(8, 3))[0] == pytest.approx((1.0, 10.0, 0.02), rel=0.01, abs=1e-3)
    with torch.no_grad():
        assert torch.equal(old.eval()(x), before.eval()(x))
    with pytest.raises(ValueError, match="cuba_voltage_decay"):
        HybridSNN(8, 3, cuba_voltage_decay=[0.1, 0.2])
    with pytest.raises(ValueError, match="cuba_threshold"):
        CubaSNN(8, 3, cuba_threshold=[1.25, 1.5])
    with pytest.raises(ValueError, match="cuba_threshold must be positive"):
        CubaSNN(8, 3, cuba_threshold=[1.25, 0.0, 1.25])
    with pytest.raises(ValueError, match="rf_period"):
        HybridSNN(8, 3, rf_period=2)
    with pytest.raises(ValueError, match="false_rate"):
        HybridSNN(8, 3, true_rate=0.1, false_rate=0.2)


def test_a_bank_of_resonator_periods_trains_reloads_and_is_refused_by_export(tmp_path):
    from lava_proprio.deploy import export_blocks

    torch.manual_seed(0)
    model = HybridSNN(8, 3, hidden=(16, 8), rf_period=(100, 1000), rf_decay=0.01)
    neuron = model.blocks[0].neuron
    # one period per neuron, log-spaced from the longest down to the shortest, all at the one decay
    periods = np.asarray(neuron.period)
    assert periods.shape == (16,) and np.all(np.diff(periods) < 0)
    assert periods[0] == pytest.approx(1000, rel=0.03) and periods[-1] == pytest.approx(100, rel=0.01)
    assert np.asarray(neuron.decay) == pytest.approx(np.full(16, 0.01), abs=2e-4)
    xs, ys = timing_spikes(2, 2, 8, 300, spikes_per_channel=20)
    x = torch.as_tensor(xs, dtype=torch.float32)
    model.fit(xs, ys, epochs=1, batch_size=2, progress=False)
    again = load_model(model.save(tmp_path / "bank.pt"))
    assert again.config()["rf_period"] == [100, 1000]
    assert torch.equal(again.blocks[0].neuron.sin_decay, neuron.sin_decay)
    with torch.no_grad():
        assert torch.equal(model.eval()(x), again.eval()(x))
    with pytest.raises(ValueError, match="block 0: per-neuron decays"):
        export_blocks(model.blocks, tmp_path / "bank.net")
    assert not (tmp_path / "bank.net").exists()
    for bad in [(1000, 100), (2, 100), (10, 20, 30)]:
        with pytest.raises(ValueError, match="rf_period must be"):
            HybridSNN(8, 3, rf_period=bad)


def _saved_and_exported_as_trained(model, xs, stem):
    """Save, reload and export ``model``: the reloaded model's and the exported integer network's
    output spikes on ``xs`` are the model's (which fire). Returns the exported layers."""
    from lava_proprio.deploy import FixedPointNetwork, export_blocks, load_layers

    again = load_model(model.save(stem.with_suffix(".pt")))
    x = torch.as_tensor(xs, dtype=torch.float32)
    with torch.no_grad():
        want = model.eval()(x)
        assert torch.equal(again.eval()(x), want)
        assert want.sum() >= 20  # the outputs fire: agreement below means something
    layers = load_layers(export_blocks(model.blocks, stem.with_suffix(".net")))
    np.testing.assert_array_equal(FixedPointNetwork(layers).run(xs), want.numpy() > 0)
    return layers


def test_learned_resonator_dynamics_are_saved_and_exported_as_trained(tmp_path):
    torch.manual_seed(0)
    model = HybridSNN(8, 3, hidden=(16, 8), rf_period=200.0, rf_decay=0.01, rf_dynamics_lr_scale=1.0,
                      input_gain=3.0)
    neuron = model.blocks[0].neuron
    start = (neuron.sin_decay.detach().clone(), neuron.cos_decay.detach().clone())
    assert neuron.sin_decay.requires_grad and neuron.sin_decay.numel() == 1
    groups = model.optimizer_groups()  # their own group: their factor, no L2
    assert groups[2] == {"params": [neuron.sin_decay, neuron.cos_decay], "lr_scale": 1.0, "weight_decay": 0.0}
    assert sum(len(g["params"]) for g in groups) == len(list(model.parameters()))
    xs, ys = timing_spikes(4, 2, 8, 300, spikes_per_channel=20)
    model.fit(xs, ys, epochs=6, batch_size=1, lr=0.1, progress=False)
    # the period and the decay both learn (one each for the layer), across steps of the 12-bit grid
    learned = (int(neuron.cx_sin_decay), int(neuron.cx_cos_decay))
    assert learned[0] != int(torch.round(start[0])) and learned[1] != int(torch.round(start[1]))
    assert float(np.ravel(neuron.period)[0]) != pytest.approx(200.0, abs=0.5)
    assert load_model(model.save(tmp_path / "learned.pt")).config()["rf_dynamics_lr_scale"] == 1.0
    # netx receives the learned (quantised) decays, and the integer network is the trained one
    layers = _saved_and_exported_as_trained(model, xs, tmp_path / "learned")
    assert (layers[0].sin_decay, layers[0].cos_decay) == learned
    # the default keeps them fixed; CUBA has no resonators to learn
    assert not HybridSNN(8, 3).blocks[0].neuron.sin_decay.requires_grad
    assert "rf_dynamics_lr_scale" in CubaSNN.unused_params
    for bad in (-1, "fast", float("nan")):
        with pytest.raises(ValueError, match="rf_dynamics_lr_scale must be a factor"):
            HybridSNN(8, 3, rf_dynamics_lr_scale=bad)


@pytest.mark.parametrize("cls", [HybridSNN, CubaSNN])
def test_axonal_delays_are_learned_saved_and_exported_as_trained(cls, tmp_path):
    torch.manual_seed(0)
    model = cls(8, 3, hidden=(16, 8), axon_delay=(40, 20), weight_decay=1e-3)
    start = [b.delay.delay.detach().clone() for b in model.blocks[:2]]
    assert model.blocks[2].delay is None
    assert 0 <= start[0].min() and start[0].max() < 40 and start[0].max() > 20 and start[1].max() < 20
    groups = model.optimizer_groups()
    assert groups[-1]["weight_decay"] == 0 and len(groups[-1]["params"]) == 2  # delays: no L2
    assert sum(len(g["params"]) for g in groups) == len(list(model.parameters()))
    xs, ys = timing_spikes(2, 2, 8, 300, spikes_per_channel=20)
    model.fit(xs, ys, epochs=2, batch_size=2, progress=False)
    moved = [float((b.delay.delay.detach() - s).abs().max()) for b, s in zip(model.blocks[:2], start)]
    assert max(moved) > 0  # the delays learn
    # the exported integer network is the trained one, delays included
    layers = _saved_and_exported_as_trained(model, xs, tmp_path / "delays")
    np.testing.assert_array_equal(layers[1].input_delay, np.floor(model.blocks[0].delay.delay.detach().numpy()))
    for bad in [-1, 63, (10, 20, 30)]:
        with pytest.raises(ValueError, match="axon_delay"):
            cls(8, 3, axon_delay=bad)


def test_training_sees_the_exported_8bit_weights(tmp_path):
    model = CubaSNN(8, 3, hidden=(16, 16))
    syn = model.blocks[1].synapse
    w = syn.weight
    used = syn.pre_hook_fx(w)  # what forward multiplies with
    assert not torch.equal(used, w)
    model(torch.zeros(1, 8, 5))  # lava-dl blocks learn their neuron shape on the first forward
    with torch.no_grad(), h5py.File(tmp_path / "net.h5", "w") as f:
        for i, b in enumerate(model.blocks):
            b.export_hdf5(f.create_group(f"layer/{i}"))
        exported = f["layer/1/weight"][()]
    # export_hdf5 writes the quantised weights as integers on the 8-bit grid ...
    assert np.array_equal(exported, np.round(exported))
    assert exported.min() >= -256 and exported.max() <= 255
    # ... and those are exactly (up to the weight scale) what training used.
    scale = used.abs().max().item() / np.abs(exported).max()
    np.testing.assert_allclose(used.detach().numpy().reshape(exported.shape), exported * scale, rtol=1e-5, atol=1e-7)


def test_snn_learns_a_timing_only_task_and_knn_on_counts_does_not(trained, timing_task):
    x, y, xt, yt = timing_task
    # equal spike counts on every channel: a rate code cannot tell the classes apart
    counts = x.sum(axis=-1)
    assert all(np.ptp(counts[y == c].mean(axis=0)) < 1.5 for c in range(3))
    knn = KNNSpike(8, 3, window_ms=x.shape[-1]).fit(x, y)  # whole-trial counts
    assert knn.score(xt, yt) < 0.5
    acc = trained.score(xt, yt)
    # 60 test trials, chance 1/3: P(>= 55 % by luck) < 0.1 %; seeds 0-2 give 0.65-0.88
    assert acc >= 0.55, f"{type(trained).__name__} test accuracy {acc:.2f} (chance 0.33)"


def test_accuracy_over_time_is_chance_until_information_arrives(trained, timing_task):
    _, _, xt, yt = timing_task
    t_ms, acc = trained.accuracy_over_time(xt, yt, step_ms=50)
    assert list(t_ms) == [50, 100, 150, 200, 250, 300]
    # no input spikes yet -> no output spikes -> no class yet (never right), as the Lava Decision says
    _, preds = trained.predictions_over_time(xt, step_ms=50)
    assert (preds[:2] == -1).all() and acc[0] == 0 and acc[1] == 0
    assert acc[-1] > acc[1] + 0.2
    assert acc[-1] == pytest.approx(trained.score(xt, yt))
    assert acc[-1] >= 0.55
    # the decision at the end is slayer.classifier.Rate's on the whole output (no class if silent)
    with torch.no_grad():
        trained.eval()
        out = trained(torch.as_tensor(xt, dtype=torch.float32))
    silent = out.sum(dim=(1, 2)).numpy() == 0
    want = np.where(silent, -1, slayer.classifier.Rate.predict(out).numpy())
    np.testing.assert_array_equal(want, trained.predict(xt))


def test_save_load_round_trip_gives_identical_outputs(trained, timing_task, tmp_path):
    _, _, xt, _ = timing_task
    path = trained.save(tmp_path / "model.pt", metadata={"label_names": ["a", "b", "c"]})
    payload = torch.load(path, weights_only=True)  # loadable without unpickling code
    assert payload["class"] == type(trained).__name__
    again = load_model(path)
    assert type(again) is type(trained) and again.metadata["label_names"] == ["a", "b", "c"]
    np.testing.assert_array_equal(again.predict(xt), trained.predict(xt))
    with torch.no_grad():
        a = trained.eval()(torch.as_tensor(xt[:4], dtype=torch.float32))
        b = again.eval()(torch.as_tensor(xt[:4], dtype=torch.float32))
    assert torch.equal(a, b)


def test_bad_shapes_and_sizes_are_rejected():
    with pytest.raises(ValueError, match="hidden"):
        HybridSNN(8, 3, hidden=(16,))
    with pytest.raises(ValueError, match="n_classes"):
        CubaSNN(8, 1)
    model = HybridSNN(8, 3, hidden=(8, 8))
    with pytest.raises(ValueError, match=r"\(trials, 8, steps\)"):
        model.predict(np.zeros((2, 6, 100), bool))
    with pytest.raises(ValueError, match="epochs"):
        model.fit(np.zeros((3, 8, 50), bool), [0, 1, 2], epochs=0)
    with pytest.raises(ValueError, match="labels"):
        model.fit(np.zeros((3, 8, 50), bool), [0, 1, 3], epochs=1)


_KINDS = snn.NUMBER_PARAMS + snn.NUMBERS_PARAMS + tuple(snn.NUMBER_OR_WORD_PARAMS) + tuple(snn.FLAG_PARAMS) + (
    "hidden", "balance", "time_cells", "time_cell_interval", "time_cell_span", "rate_window")


@pytest.mark.parametrize("cls", [HybridSNN, CubaSNN])
@pytest.mark.parametrize("name", _KINDS)
def test_a_parameter_of_the_wrong_kind_is_refused_by_name(cls, name):
    # a word where a number belongs ("abc": float() would say only "could not convert"), a word for a
    # flag ("no": bool() reads it as True), for both networks, whether or not the network uses it
    bad = "no" if name in snn.FLAG_PARAMS else "abc"
    with pytest.raises(ValueError, match=f"^{name} must be .*, got '{bad}'$"):
        cls(8, 3, **{name: bad})


def test_balance_takes_layer_indices_as_numbers_or_as_json_writes_them():
    assert HybridSNN(8, 3, balance={"1": 3.0}).balance_gains == {1: 3.0}
    with pytest.raises(ValueError, match=r"^balance must be a dict of layer index: gain, 'default' or None, "
                                         r"got \{'first': 3.0\}$"):
        CubaSNN(8, 3, balance={"first": 3.0})


def test_a_value_of_the_wrong_kind_on_the_command_line_names_its_parameter(tmp_path, capsys):
    from lava_proprio.cli import main
    from lava_proprio.training.synthetic import write_synthetic_dataset

    data = write_synthetic_dataset(tmp_path / "d.h5", n_per_class=2)
    assert main(["train", data, "--model", "hybrid", "--snn", "rf_decay=0.o1", "--out", str(tmp_path / "run")]) == 1
    assert "rf_decay must be a number, got '0.o1'" in capsys.readouterr().err
    assert not (tmp_path / "run" / "hybrid").exists()  # refused before any training


@pytest.mark.filterwarnings("ignore:torch.nn.utils.weight_norm is deprecated:UserWarning")
def test_weight_norm_option_round_trips_and_exports_quantised_weights(tmp_path):
    torch.manual_seed(0)
    model = HybridSNN(4, 2, hidden=(6, 5), weight_norm=True)
    x = torch.as_tensor(timing_spikes(2, 2, 4, 60, spikes_per_channel=4)[0], dtype=torch.float32)
    again = load_model(model.save(tmp_path / "wn.pt"))
    assert again.weight_norm is True
    with torch.no_grad():
        assert torch.equal(model.eval()(x), again.eval()(x))
        with h5py.File(tmp_path / "wn.h5", "w") as f:
            for i, b in enumerate(again.blocks):
                b.export_hdf5(f.create_group(f"layer/{i}"))
            w = f["layer/1/weight"][()]
    assert w.shape == (5, 6) and np.array_equal(w, np.round(w))


def test_the_timed_batch_of_an_estimate_leaves_out_a_slow_first_call():
    # a fresh install compiles or loads kernels on their first call: the estimate's timed batch
    # must not count that (a 3 s first call here; a step of this network takes milliseconds, so a
    # loaded machine leaves a wide margin), or the estimate says an hour for minutes
    import time

    from lava_proprio.models import CubaSNN
    from lava_proprio.models.fitting import time_one_batch

    class SlowFirstCall(CubaSNN):
        calls = 0

        def forward(self, spikes):
            type(self).calls += 1
            if type(self).calls == 2:  # the first call after the constructor's own silent step
                time.sleep(3.0)
            return super().forward(spikes)

    rng = np.random.default_rng(0)
    x = (rng.random((4, 6, 200)) < 0.1).astype(np.float32)
    model = SlowFirstCall(6, 2, hidden=(8, 8))
    seconds = time_one_batch(model, x, np.array([0, 1, 0, 1]), batch_size=4, lr=0.01)
    assert SlowFirstCall.calls == 4 and seconds < 2.5
    # a slow first full step (buffers faulted in) is not the estimate either
    SlowFirstCall.calls = -1
    assert time_one_batch(SlowFirstCall(6, 2, hidden=(8, 8)), x, np.array([0, 1, 0, 1]), batch_size=4,
                          lr=0.01) < 2.5


@pytest.mark.parametrize("cls", [HybridSNN, CubaSNN])
def test_dropout_acts_in_training_only_and_leaves_the_exported_network_alone(cls, tmp_path):
    from lava_proprio.deploy.export import export_blocks

    x = torch.as_tensor(timing_spikes(4, 2, 6, 120, spikes_per_channel=20)[0], dtype=torch.float32)
    torch.manual_seed(0)
    dropped = cls(6, 2, hidden=(16, 8), balance={}, input_gain=6.0, dropout=0.5)
    torch.manual_seed(0)
    plain = cls(6, 2, hidden=(16, 8), balance={}, input_gain=6.0)
    plain.load_state_dict(dropped.state_dict())
    with torch.no_grad():
        first = lambda m: m.blocks[0](m.with_clock(x))  # noqa: E731
        assert first(plain.eval()).sum() > 0
        assert torch.equal(first(dropped.eval()), first(plain))  # evaluation never drops
        assert torch.equal(dropped(x), plain(x))
        dropped.train()
        torch.manual_seed(1)
        train_out = first(dropped)
        silenced = train_out.sum(-1) == 0  # a dropped neuron is silent for the whole trial
        assert 0.2 < float((silenced & (first(plain).sum(-1) > 0)).float().mean()) < 0.8
    again = load_model(dropped.save(tmp_path / "d.pt"))
    assert again.dropout == 0.5 and again.config()["dropout"] == 0.5
    a = export_blocks(dropped.eval().blocks, tmp_path / "dropped.net")
    b = export_blocks(plain.eval().blocks, tmp_path / "plain.net")

    def layers(path):  # every dataset of the network's layers: weights and neuron parameters
        with h5py.File(path) as f:
            out = {}
            f["layer"].visititems(lambda n, o: out.update({n: o[()]}) if isinstance(o, h5py.Dataset) else None)
            return out

    la, lb = layers(a), layers(b)
    assert la.keys() == lb.keys() and all(np.array_equal(la[k], lb[k]) for k in la)
    with pytest.raises(ValueError, match="dropout must lie in"):
        cls(6, 2, dropout=1.0)


def test_first_layer_lr_scale_sets_the_first_layers_own_rate(timing_task):
    x, y, _, _ = timing_task
    for scale in (0.0, 2.0):
        torch.manual_seed(0)
        model = HybridSNN(8, 3, hidden=(16, 16), balance={}, first_layer_lr_scale=scale)
        weights = [[p for p in b.synapse.parameters()] for b in model.blocks]
        start = [[p.detach().clone() for p in w] for w in weights]
        model.fit(x[:16], y[:16], epochs=2, lr=0.01, batch_size=8, progress=False, seed=0)
        moved = [[not torch.equal(a, b) for a, b in zip(s, w)] for s, w in zip(start, weights)]
        assert all(moved[1]) and all(moved[2])  # the other layers learn at the full rate either way
        assert all(m == (scale > 0) for m in moved[0])  # a zero scale freezes the first layer
    assert [g.get("lr_scale", 1.0) for g in HybridSNN(8, 3, first_layer_lr_scale=0.5).optimizer_groups()] == [0.5, 1.0]
    with pytest.raises(ValueError, match="first_layer_lr_scale"):
        HybridSNN(8, 3, first_layer_lr_scale=-1)
    with pytest.raises(ValueError, match="first_layer_lr_scale"):
        HybridSNN(8, 3, first_layer_lr_scale="wide")


@pytest.mark.parametrize("cls", [HybridSNN, CubaSNN])
def test_fan_in_lr_scale_slows_only_a_first_layer_wider_than_the_presets(cls):
    from lava_proprio.models.snn import REFERENCE_FAN_IN

    def first_rate(n_inputs, time_cells):
        model = cls(n_inputs, 3, hidden=(32, 32), time_cells=time_cells, first_layer_lr_scale="fan_in")
        assert model.config()["first_layer_lr_scale"] == "fan_in"  # saved as given, resolved on build
        return model.optimizer_groups()[0]["lr_scale"]

    assert REFERENCE_FAN_IN == 32 + 24  # the demo's encoding (4 spindles per sensor) and the preset's clock
    assert first_rate(32, 24) == 1.0 and first_rate(8, 0) == 1.0  # the preset on the demo; the paper's width
    assert first_rate(128, 24) == pytest.approx(56 / 152)  # 16 spindles per sensor
    assert first_rate(64, 0) == pytest.approx(56 / 64)  # the clock counts as input like any other


def test_weight_decay_pulls_every_layers_weights_toward_zero(timing_task):
    x, y, _, _ = timing_task
    norms = {}
    for decay in (0.0, 1.0):
        torch.manual_seed(0)
        model = HybridSNN(8, 3, hidden=(16, 16), balance={}, weight_decay=decay)
        model.fit(x[:16], y[:16], epochs=2, lr=0.01, batch_size=8, progress=False, seed=0)
        norms[decay] = [float(sum(p.norm() ** 2 for p in b.synapse.parameters())) for b in model.blocks]
    assert all(d < p for d, p in zip(norms[1.0], norms[0.0]))  # every layer ends smaller
    assert [g["weight_decay"] for g in HybridSNN(8, 3, weight_decay=0.5).optimizer_groups()] == [0.5, 0.5]
    assert HybridSNN(8, 3, weight_decay=0.5).config()["weight_decay"] == 0.5
    with pytest.raises(ValueError, match="weight_decay"):
        CubaSNN(8, 3, weight_decay=-1)


def test_rate_window_trains_on_a_moving_window_rate_and_is_saved(timing_task, tmp_path):
    import lava.lib.dl.slayer as slayer

    x, y, _, _ = timing_task
    model = CubaSNN(8, 3, hidden=(16, 16), rate_window=50)
    loss = model.make_loss()
    assert loss.moving_window == 50 and HybridSNN(8, 3).make_loss().moving_window is None
    out = model(torch.as_tensor(x[:4], dtype=torch.float32))
    labels = torch.as_tensor(y[:4])
    want = slayer.loss.SpikeRate(0.5, 0.1, moving_window=50, reduction="sum")(out, labels[:, None].expand(4, out.shape[-1]))
    assert float(loss(out, labels)) == pytest.approx(float(want), rel=1e-5)
    # a moving-window target is not the whole-trial one: the two losses differ on the same output
    assert float(loss(out, labels)) != pytest.approx(float(CubaSNN(8, 3).make_loss()(out, labels)), rel=1e-2)
    torch.manual_seed(0)
    model.fit(x[:16], y[:16], epochs=2, lr=0.01, batch_size=8, progress=False, seed=0)
    model.save(tmp_path / "m.pt")
    loaded = load_model(tmp_path / "m.pt")
    assert loaded.config()["rate_window"] == 50 and loaded.make_loss().moving_window == 50
    for bad in (0, 2.5, -3):
        with pytest.raises(ValueError, match="rate_window"):
            HybridSNN(8, 3, rate_window=bad)
    # an onset of the class's target is a saved parameter of the loss, and needs the moving window
    onset = CubaSNN(8, 3, hidden=(16, 16), rate_window=50, rate_onset=30)
    onset.save(tmp_path / "onset.pt")
    assert load_model(tmp_path / "onset.pt").make_loss().onset == 30 and model.make_loss().onset == 0
    assert float(onset.make_loss()(out, labels)) != pytest.approx(float(loss(out, labels)), rel=1e-3)
    with pytest.raises(ValueError, match="rate_onset=30 needs rate_window"):
        HybridSNN(8, 3, rate_onset=30)
    with pytest.raises(ValueError, match="rate_onset"):
        HybridSNN(8, 3, rate_window=50, rate_onset=-1)


@pytest.mark.parametrize("cls", [HybridSNN, CubaSNN])
def test_tied_spindles_start_pooling_each_sensors_population(cls):
    from lava_proprio.data import ProprioData
    from lava_proprio.encoding.population import Population

    sensors, n = 3, 4
    torch.manual_seed(0)
    model = cls(2 * sensors * n, 3, hidden=(16, 16), time_cells=4, time_cell_span=100, tied_spindles=n)
    torch.manual_seed(0)
    untied = cls(2 * sensors * n, 3, hidden=(16, 16), time_cells=4, time_cell_span=100)
    for p, q in zip(model._balanced_weights(model.blocks[0]), untied._balanced_weights(untied.blocks[0])):
        w, r = p.detach().view(p.shape[0], -1), q.detach().view(q.shape[0], -1)
        rows = slice(4, None)  # the first 4 neurons relay the time cells
        aff = w[rows, : 2 * sensors * n].reshape(-1, sensors, n, 2)
        assert torch.equal(aff, aff[:, :, :1].expand_as(aff))  # one weight per sensor and afferent type ...
        assert not torch.equal(aff[:, 0, 0, 0], aff[:, 0, 0, 1]) and not torch.equal(aff[:, 0, 0, 0], aff[:, 1, 0, 0])
        # ... the mean of the random start's weights over the sensor's spindles; the time cells' as drawn
        mean = r[rows, : 2 * sensors * n].reshape(-1, sensors, n, 2).mean(2, keepdim=True).expand_as(aff)
        assert torch.allclose(aff, mean) and torch.equal(w[rows, 2 * sensors * n:], r[rows, 2 * sensors * n:])
    assert model.config()["tied_spindles"] == n
    with pytest.raises(ValueError, match="multiple of 8"):
        cls(2 * sensors * n + 2, 3, tied_spindles=n)
    for bad in (0, "all"):
        with pytest.raises(ValueError, match="tied_spindles"):
            cls(2 * sensors * n, 3, tied_spindles=bad)

    # "data": the file's spindles per sensor
    spikes = np.zeros((2, 2 * sensors * n, 50), dtype=bool)
    data = ProprioData(raw=np.zeros((2, sensors, 20), np.float32), labels=np.array([0, 1]), sample_rate_hz=350.0,
                       label_names=["a", "b"], channel_names=["s0", "s1", "s2"],
                       calibration=np.tile([0.0, 1.0], (sensors, 1)), lengths=np.array([20, 20]), spikes=spikes,
                       encoder={"layout": Population(n, gamma_spread=20.0).layout(sensors)})
    assert cls.from_data(data, snn={"hidden": (16, 16), "tied_spindles": "data"}).n_tied == n
    # a parameter for one network alone, over the shared one; the other network's is dropped
    other = "cuba" if cls.key == "hybrid" else "hybrid"
    model = cls.from_data(data, snn={"hidden": (16, 16), "balance": {0: 3.0}, f"{cls.key}.balance": {0: 6.0},
                                     f"{other}.tied_spindles": "data", f"{other}.hidden": (4, 4)})
    assert model.balance_gains == {0: 6.0} and model.n_tied == 1 and list(model.hidden) == [16, 16]


def test_network_parameters_pick_one_networks_settings():
    from lava_proprio.models.snn import network_parameters

    snn = {"balance": {0: 3}, "cuba.balance": {0: 6}, "hybrid.rf_decay": 0.02, "hidden": [8, 8]}
    assert network_parameters(snn, "cuba") == {"balance": {0: 6}, "hidden": [8, 8]}
    assert network_parameters(snn, "hybrid") == {"balance": {0: 3}, "rf_decay": 0.02, "hidden": [8, 8]}
    assert network_parameters(None, "cuba") == {}
    with pytest.raises(ValueError, match="'lstm.hidden'.*no spiking network"):
        network_parameters({"lstm.hidden": [4]}, "cuba")


def test_cuba_is_built_without_the_resonator_parameters():
    # what CubaSNN.unused_params names changes nothing it computes, so a resumed run keeps its repeats
    x = torch.as_tensor(np.random.default_rng(0).random((2, 6, 300)) < 0.05, dtype=torch.float32)
    nets = []
    for rf in ({}, {"rf_threshold": 2.0, "rf_period": 50.0, "rf_decay": 0.3, "rf_tau_grad": 0.5, "rf_scale_grad": 9.0,
               "rf_dynamics_lr_scale": 5.0}):
        torch.manual_seed(0)
        nets.append(CubaSNN(6, 3, hidden=(8, 8), **rf))
    assert set(CubaSNN.unused_params) == {"rf_threshold", "rf_period", "rf_decay", "rf_tau_grad", "rf_scale_grad",
                                         "rf_dynamics_lr_scale"}
    a, b = (n.state_dict() for n in nets)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    with torch.no_grad():
        assert torch.equal(nets[0](x), nets[1](x))
    assert HybridSNN.unused_params == ()
