"""encode_dataset and the `encode` / `info` subcommands on real files."""

import json

import numpy as np
import pytest

from lava_proprio.cli import main
from lava_proprio.data import encode_dataset, read_dataset, write_dataset
from lava_proprio.encoding import SpindleParams, encode
from lava_proprio.sensors.emulator import grasp_signal


def _grasps(n=4, fs=350.0, seconds=(0.6, 0.5, 0.6, 0.4)):
    sig = grasp_signal(4, period_s=0.6, seed=1)
    trials = [np.stack([sig(k / fs) for k in range(int(s * fs))], axis=1).astype(np.float32)
              for s in seconds[:n]]
    return trials


@pytest.fixture()
def raw_file(tmp_path):
    path = tmp_path / "grasps.h5"
    write_dataset(path, _grasps(), [0, 1, 0, 1], 350.0, ["light", "heavy"],
                  channel_names=["thumb", "index", "middle", "ring"], attrs={"kind": "simulated"})
    return path


def test_encode_dataset_matches_encode_per_trial(raw_file, tmp_path):
    out = tmp_path / "enc.h5"
    before = raw_file.read_bytes()
    encode_dataset(raw_file, out=out, seed=3, batch_trials=3, progress=False)
    assert raw_file.read_bytes() == before                  # --out leaves the input alone
    d = read_dataset(out)
    src = read_dataset(raw_file)
    np.testing.assert_array_equal(d.raw, src.raw)
    assert d.spikes.shape == (4, 8, 600) and d.spikes.dtype == bool
    np.testing.assert_array_equal(d.spike_lengths, [600, 500, 600, 400])
    # The same as one call of the batch encoder over all trials ...
    ref = encode(src.raw, 350.0, calibration=src.calibration, seed=3, lengths=src.lengths)
    np.testing.assert_array_equal(d.spikes, ref)
    # ... and as each trial alone with its own (seed, k) stream.
    k = 2
    alone = encode(src.raw[k:k + 1], 350.0, calibration=src.calibration, seed=3,
                   lengths=src.lengths[k:k + 1], trial_offset=k)
    np.testing.assert_array_equal(d.spikes[k:k + 1], alone)
    assert not d.spikes[3, :, 400:].any()                    # nothing after a trial's end
    assert d.spikes[:, :, :400].mean() > 0.005               # and real activity before it
    assert d.encoder["seed"] == 3 and d.encoder["gamma_dynamic"] == 70.0
    assert SpindleParams.from_dict(d.encoder["params"]) == SpindleParams()   # Table 1, recorded
    np.testing.assert_allclose(d.encoder["calibration"], src.calibration)
    # In place, another seed gives other spikes; the batch size does not matter.
    encode_dataset(raw_file, seed=4, batch_trials=1, progress=False)
    other = read_dataset(raw_file)
    assert not np.array_equal(other.spikes, d.spikes)
    np.testing.assert_array_equal(
        other.spikes, encode(src.raw, 350.0, calibration=src.calibration, seed=4, lengths=src.lengths))


def test_encode_and_info_commands(raw_file, capsys):
    assert main(["info", str(raw_file)]) == 0
    text = capsys.readouterr().out
    assert "trials: 4 in 2 classes" in text
    assert "light" in text and "heavy" in text
    assert "channels: 4 (thumb, index, middle, ring)" in text
    assert "sample rate: 350 Hz" in text
    assert "lengths: 140..210 samples" in text
    assert "spikes: none" in text and "provenance: simulated" in text
    assert main(["encode", str(raw_file), "--seed", "1", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "8 afferent channels x 600 steps" in out and "replaced" not in out
    # encoding again says what it replaced (the same seed: the same spikes as before)
    assert main(["encode", str(raw_file), "--seed", "1", "--quiet"]) == 0
    assert "replaced its spikes of 1 spindle per sensor, seed 1" in capsys.readouterr().out
    assert main(["info", str(raw_file), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [c["trials"] for c in info["classes"]] == [2, 2]
    assert info["spikes"]["seed"] == 1 and info["spikes"]["channels"] == 8
    assert 1.0 < info["spikes"]["mean_rate_hz"] < 300.0
    assert info["calibration_source"] == "data"
    assert main(["info", str(raw_file), "--layout"]) == 0
    layout = capsys.readouterr().out
    assert 'DATASET "packed"' in layout and "CHUNKED ( 1, 8, 75 )" in layout
    png = raw_file.parent / "grasps.png"
    assert main(["info", str(raw_file), "--plot", str(png)]) == 0
    import matplotlib.image

    img = matplotlib.image.imread(png)
    assert img.shape[1] == 1100 and img.shape[0] > 1000       # 4 channel panels + the spike raster
    assert img[..., :3].std() > 0.05                            # something was drawn


def test_commands_report_bad_files_in_one_line(tmp_path, capsys):
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    assert main(["info", str(junk)]) == 1
    err = capsys.readouterr().err
    assert "not an HDF5 file" in err and str(junk) in err and "Traceback" not in err
    assert main(["encode", str(tmp_path / "missing.h5")]) == 1
    assert "no such file" in capsys.readouterr().err


def test_info_summarises_long_settings_and_json_shows_them_all(tmp_path, capsys):
    settings = {"seed": 7, "generator": "lava_proprio.sim",
                "hand": {f"param_{k}": [0.1 * k] * 3 for k in range(40)},
                "objects": {f"object_{k}": {"mass": k} for k in range(12)},
                "note": "word " * 200}
    path = tmp_path / "long.h5"
    write_dataset(path, _grasps(), [0, 1, 0, 1], 350.0, ["light", "heavy"],
                  attrs={"kind": "simulated", "settings": settings})
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert max(len(line) for line in text.splitlines()) <= 120
    assert "  seed: 7" in text and "  generator: lava_proprio.sim" in text
    assert "  hand: 40 entries: param_0, param_1," in text and text.count("param_") < 40
    assert "  objects: 12 entries: object_0," in text
    note = next(line for line in text.splitlines() if line.startswith("  note: "))
    assert note.endswith("word ...")                            # cut at a word, said so
    assert "--json" in text
    assert main(["info", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["provenance"]["settings"] == settings
