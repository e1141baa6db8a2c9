"""encoder_draws: other Poisson draws of a file's spikes, and training on a fresh one every epoch."""

import json

import numpy as np
import pytest
import torch

from lava_proprio.data import encode_dataset, encoder_draws, read_dataset, write_dataset
from lava_proprio.models import CubaSNN, load_model
from lava_proprio.sensors.emulator import grasp_signal
from lava_proprio.training import run_protocol, train_torch
from lava_proprio.training.synthetic import timing_spikes, write_synthetic_dataset


@pytest.fixture()
def raw_file(tmp_path):
    sig = grasp_signal(2, period_s=0.5, seed=3)
    fs = 350.0
    trials = [np.stack([sig((k + 20 * i) / fs) for k in range(int(s * fs))], axis=1).astype(np.float32)
              for i, s in enumerate((0.4, 0.3, 0.4, 0.35, 0.4, 0.3))]
    path = tmp_path / "grasps.h5"
    write_dataset(path, trials, [0, 1, 0, 1, 0, 1], fs, ["a", "b"], channel_names=["thumb", "index"])
    return path


def test_draw_r_is_what_the_encoder_stores_with_seed_plus_r(raw_file, tmp_path):
    # a population-coded file with its own drives: the draws reuse every recorded setting
    encode_dataset(raw_file, seed=5, gamma_dynamic=80.0, afferents_per_sensor=2, gamma_spread=10.0,
                   batch_trials=4, progress=False)
    data = read_dataset(raw_file)
    rows = [4, 0, 3]                       # any order, across the encoder's batches
    draws = encoder_draws(data, 3, rows=rows)
    assert len(draws) == 2 and all(d.shape == (3, 8, 400) and d.dtype == bool for d in draws)
    for r, draw in enumerate(draws, 1):
        encode_dataset(raw_file, out=tmp_path / f"seed{r}.h5", seed=5 + r, gamma_dynamic=80.0,
                       afferents_per_sensor=2, gamma_spread=10.0, progress=False)
        np.testing.assert_array_equal(draw, read_dataset(tmp_path / f"seed{r}.h5").spikes[rows])
    stored = np.asarray(data.spikes)[rows]
    assert not np.array_equal(draws[0], stored) and not np.array_equal(draws[0], draws[1])
    # the same trials, so the same rates: only the Poisson noise differs
    assert abs(draws[0].mean() - stored.mean()) < 0.1 * stored.mean()
    assert not draws[0][2, :, 350:].any()  # trial 3 ends at 350 steps, in every draw
    assert encoder_draws(data, 1) == []
    with pytest.raises(ValueError, match="at least 1"):
        encoder_draws(data, 0)


def test_spikes_the_encoder_did_not_make_cannot_be_drawn_again(tmp_path):
    path = write_synthetic_dataset(tmp_path / "syn.h5", n_per_class=4, n_classes=2, n_sensors=2, steps=100)
    with pytest.raises(ValueError, match=r"syn\.h5.*spike_draws=1"):
        encoder_draws(read_dataset(path), 2)
    # asked for: refused before any training; the preset's default falls back to the stored spikes
    with pytest.raises(ValueError, match=r"syn\.h5: spike_draws=3 \(cuba\)"):
        run_protocol(path, tmp_path / "asked", models="cuba", epochs=1, hidden=(4, 4), spike_draws=3,
                     progress=False, estimate=False, report=False)
    assert not (tmp_path / "asked").exists()
    lines = []
    run_protocol(path, tmp_path / "preset", models="cuba", epochs=1, hidden=(4, 4), progress=False,
                 estimate=False, report=False, log=lines.append)
    assert any("train on the stored spikes alone" in line for line in lines)
    assert json.loads((tmp_path / "preset" / "results.json").read_text())["settings"]["spike_draws"] == 1


def test_each_epoch_trains_on_its_draw(monkeypatch):
    x, y = timing_spikes(4, 2, 4, 40, spikes_per_channel=3, seed=0)
    draws = [np.zeros_like(x), np.ones_like(x)]
    model = CubaSNN(4, 2, hidden=(4, 4))
    seen = []
    to_tensor = model._to_tensor

    def recording(batch, device):
        seen.append(float(np.asarray(batch).mean()))
        return to_tensor(batch, device)

    monkeypatch.setattr(model, "_to_tensor", recording)
    torch.manual_seed(0)
    train_torch(model, x, y, epochs=4, batch_size=len(y), x_draws=draws, progress=False)
    # one batch per epoch: x, draw 1 (zeros), draw 2 (ones), x again
    assert seen == [float(x.mean()), 0.0, 1.0, float(x.mean())]
    with pytest.raises(ValueError, match=r"x_draws\[0\] has shape \(8, 4, 39\)"):
        train_torch(model, x, y, epochs=1, x_draws=[x[..., :-1]], progress=False)


def test_the_protocol_trains_the_snns_on_the_draws(raw_file, tmp_path):
    encode_dataset(raw_file, seed=0, progress=False)
    run_protocol(raw_file, tmp_path / "run", models="cuba", epochs=2, hidden=(4, 4), spike_draws=2,
                 progress=False, estimate=False, report=False)
    settings = json.loads((tmp_path / "run" / "results.json").read_text())["settings"]
    assert settings["spike_draws"] == 2
    from lava_proprio.training import protocol

    assert protocol._DRAWS == []  # the run's draws are not kept once its trainings are done
    run_protocol(raw_file, tmp_path / "one", models="cuba", epochs=2, hidden=(4, 4), spike_draws=1,
                 progress=False, estimate=False, report=False)
    # the same seeds and start; only the second epoch's input differs
    two, one = (load_model(tmp_path / r / "cuba" / "repeat_0" / "model.pt").state_dict()
                for r in ("run", "one"))
    assert any(not torch.equal(two[k], one[k]) for k in two)
    # the paper's protocol trains on the stored spikes
    from lava_proprio.training.protocol import resolve_preset

    assert resolve_preset("paper")["spike_draws"] == 1 and resolve_preset("cpu")["spike_draws"] == 10
