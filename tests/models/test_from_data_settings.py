"""Every model's from_data takes the protocol's settings and refuses any other name, before it builds."""

import numpy as np
import pytest

from lava_proprio.data import ProprioData
from lava_proprio.models import MODEL_CLASSES
from lava_proprio.models.base import FROM_DATA_SETTINGS


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    return ProprioData(raw=rng.random((4, 4, 60)).astype(np.float32), labels=np.array([0, 1, 0, 1]),
                       sample_rate_hz=350.0, label_names=["a", "b"], channel_names=["s0", "s1", "s2", "s3"],
                       calibration=np.tile([0.0, 1.0], (4, 1)), lengths=np.full(4, 60),
                       spikes=rng.random((4, 8, 170)) < 0.05)


PROTOCOL_SETTINGS = {"snn": {"hidden": [8, 8]}, "lstm_hidden": [8, 8], "window_ms": 50, "stride_ms": 50}


@pytest.mark.parametrize("key", sorted(MODEL_CLASSES))
def test_each_model_takes_every_protocol_setting_and_uses_its_own(data, key):
    assert set(PROTOCOL_SETTINGS) == set(FROM_DATA_SETTINGS)
    model = MODEL_CLASSES[key].from_data(data, seed=1, **PROTOCOL_SETTINGS)
    params = model.get_params()
    if key in ("hybrid", "cuba"):
        assert list(params["hidden"]) == [8, 8]
    if key == "lstm":
        assert list(params["hidden"]) == [8, 8]
    if key == "knn-spike":
        assert params["window_ms"] == 50


HINTS = {"hybrid": "'hidden' (a constructor parameter: snn={'hidden': ...}), 'epochs';",
         "cuba": "'hidden' (a constructor parameter: snn={'hidden': ...}), 'epochs';",
         "lstm": "'hidden' (did you mean 'lstm_hidden'?), 'epochs';",
         "knn-raw": "'hidden', 'epochs';", "knn-spike": "'hidden', 'epochs';"}


@pytest.mark.parametrize("key", sorted(MODEL_CLASSES))
def test_a_constructor_parameter_given_to_from_data_is_refused_by_name(data, key):
    cls = MODEL_CLASSES[key]
    assert set(HINTS) == set(MODEL_CLASSES)
    with pytest.raises(TypeError) as err:
        cls.from_data(data, hidden=(16, 16), epochs=1)
    msg = str(err.value)
    assert msg.startswith(f"{cls.__name__}.from_data() got unknown setting(s) {HINTS[key]}"), msg
    assert "snn, lstm_hidden, window_ms, stride_ms" in msg and "go to fit()" in msg


def test_a_misspelt_setting_names_the_one_meant(data):
    with pytest.raises(TypeError, match=r"'lstm_hiden' \(did you mean 'lstm_hidden'\?\)"):
        MODEL_CLASSES["lstm"].from_data(data, lstm_hiden=(8, 8))
    with pytest.raises(TypeError, match=r"'window' \(did you mean 'window_ms'\?\)"):
        MODEL_CLASSES["knn-spike"].from_data(data, window=50)


@pytest.mark.parametrize("key", sorted(MODEL_CLASSES))
def test_a_value_the_model_cannot_take_is_named_by_trial_channel_and_time(data, key):
    cls = MODEL_CLASSES[key]
    model = cls.from_data(data, **PROTOCOL_SETTINGS)
    spikes = cls.input_kind == "spikes"
    x = (data.spikes if spikes else data.raw).astype(np.float32)
    bad = x.copy()
    bad[2, 3, 17] = 2.0 if spikes else np.nan
    with pytest.raises(ValueError) as err:
        model.fit(bad, data.labels)
    want = ("expects 0/1 spikes" if spikes else "expects finite readings")
    assert f"{cls.__name__} {want}" in str(err.value)
    assert (f"trial 2, channel 3 holds {2.0 if spikes else float('nan')!r} at "
            f"{'step' if spikes else 'sample'} 17") in str(err.value)
    if spikes:  # NaN is not a spike either; a bool array passes without a scan
        bad[2, 3, 17] = np.nan
        with pytest.raises(ValueError, match="holds nan at step 17"):
            model.fit(bad, data.labels)
        import torch

        with pytest.raises(ValueError, match="trial 2, channel 3 holds 2.0"):
            model._check_input(torch.as_tensor(np.where(np.isnan(bad), 2.0, bad)))
        model._check_input(data.spikes)
