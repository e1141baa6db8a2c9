"""Counts are whole numbers everywhere: one check (``lava_proprio.errors.whole_number``), refused
before any work, in the simulator, the serial readers, verify and training alike; positive settings
(rates, timeouts, gains, learning rates, durations) likewise (``lava_proprio.errors.positive_number``)."""

import re

import numpy as np
import pytest

from lava_proprio.errors import whole_number


@pytest.mark.parametrize("value", [2.5, True, np.bool_(True), "3", None, [3], float("nan"), float("inf")])
def test_what_int_would_silently_change_is_refused(value):
    with pytest.raises(ValueError, match="n must be a whole number"):
        whole_number(value, "n")


def test_whole_numbers_of_any_type_pass_and_the_minimum_holds():
    assert [whole_number(v, "n") for v in (3, 3.0, np.int64(3), np.float32(3))] == [3, 3, 3, 3]
    assert whole_number(0, "n", minimum=0) == 0
    with pytest.raises(ValueError, match="n must be at least 1, got 0"):
        whole_number(0, "n")


def test_the_simulator_refuses_a_fractional_count_before_writing(tmp_path):
    from lava_proprio.sim.simulate import simulate_dataset

    out = tmp_path / "sim.h5"
    with pytest.raises(ValueError, match="trials_per_object must be a whole number, got 2.5"):
        simulate_dataset(out, trials_per_object=2.5, progress=False)
    with pytest.raises(ValueError, match="workers must be at least 1"):
        simulate_dataset(out, trials_per_object=1, workers=0, progress=False)
    assert not list(tmp_path.iterdir())


def test_the_serial_readers_refuse_fractional_channel_counts():
    from lava_proprio.sensors.sensor_source import SensorSource
    from lava_proprio.sensors.stream import SerialStream

    with pytest.raises(ValueError, match="SensorSource: n_channels must be a whole number, got 4.5"):
        SensorSource("loop://", n_channels=4.5)
    with pytest.raises(ValueError, match="SensorSource: max_lag_steps must be at least 1"):
        SensorSource("loop://", max_lag_steps=0)
    with pytest.raises(ValueError, match="n_channels must be a whole number, got True"):
        SerialStream("loop://", n_channels=True)


def test_verify_refuses_a_fractional_trial_count_before_reading_any_file(tmp_path):
    from lava_proprio.deploy.verify import verify

    missing = tmp_path / "none"
    with pytest.raises(ValueError, match="--trials must be a whole number, got 1.5"):
        verify(missing / "m.net", missing, missing / "d.h5", trials=1.5)


# -- positive numbers and counts at the boundaries: the shared checks, not ad-hoc ``x <= 0`` or ``int(x)`` --
# (where the value lands, the message that names it); NaN passed ``x <= 0``, int("3") took text and
# int(0.5) reported "got 0" instead of the value given
def _executor(v):
    from lava_proprio.training.executor import check_executor

    check_executor("local", cpus_per_task=v)


def _decision_process(v):
    from lava_proprio.deploy.decision import Decision

    Decision(3, realtime_hz=v)


def _sensor_source(key):
    def make(v):
        from lava_proprio.sensors.sensor_source import SensorSource

        SensorSource("loop://", **{key: v})
    return make


def _snn_input_gain(v):
    from lava_proprio.models import HybridSNN

    HybridSNN(4, 2, hidden=(4, 4), input_gain=v)


def _fitting_lr(v):
    from lava_proprio.models.fitting import check_training_settings

    check_training_settings(1, 1, v)


POSITIVE = {
    "cpus_per_task": _executor,
    "realtime_hz": _decision_process,
    "SensorSource: rate_hz": _sensor_source("rate_hz"),
    "SensorSource: stall_timeout_s": _sensor_source("stall_timeout_s"),
    "SensorSource: startup_timeout_s": _sensor_source("startup_timeout_s"),
    "SensorSource: check_s": _sensor_source("check_s"),
    "input_gain": _snn_input_gain,
    "lr": _fitting_lr,
}


def _order_spikes(key):
    def make(v):
        from lava_proprio.training.synthetic import order_spikes

        order_spikes(**{"n_per_class": 1, "phase_ms": 4, key: v})
    return make


def _decision_state(key):
    def make(v):
        from lava_proprio.deploy.decision.state import DecisionState

        DecisionState(**{"n_classes": 3, key: v})
    return make


def _time_points(key):
    def make(v):
        from lava_proprio.models.timeline import time_points

        time_points(**{"duration_ms": 500, "step_ms": 100, key: v})
    return make


WHOLE = {
    "n_per_class": _order_spikes("n_per_class"),
    "n_channels": _order_spikes("n_channels"),
    "phase_ms": _order_spikes("phase_ms"),
    "n_classes": _decision_state("n_classes"),
    "margin": _decision_state("margin"),
    "window": _decision_state("window"),
    "step_ms": _time_points("step_ms"),
    "duration_ms": _time_points("duration_ms"),
}


@pytest.mark.parametrize("value", [float("nan"), float("inf"), "3", True, 0, -1.5])
@pytest.mark.parametrize("name", sorted(POSITIVE))
def test_positive_settings_refuse_nan_text_flags_and_nonpositive_values(name, value):
    # the SNNs refuse a value of the wrong kind before its range is checked (with the word it may be)
    kind = "a number or 'default'" if name == "input_gain" and isinstance(value, (str, bool)) else "a positive number"
    with pytest.raises(ValueError, match=f"^{name} must be {kind}, got {re.escape(repr(value))}$"):
        POSITIVE[name](value)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), "1", True, False, -1])
def test_gpus_per_task_is_zero_or_a_positive_number(value):
    from lava_proprio.training.executor import check_executor

    with pytest.raises(ValueError, match=f"^gpus_per_task must be a positive number, got {re.escape(repr(value))}$"):
        check_executor("ray", gpus_per_task=value)
    for fine in (0, 0.0, 0.25, 2):
        assert check_executor("ray", gpus_per_task=fine) == "ray"


@pytest.mark.parametrize("value", [float("nan"), "3", True, 0.5, 2.5])
@pytest.mark.parametrize("name", sorted(WHOLE))
def test_counts_refuse_nan_text_flags_and_fractions_naming_the_value_given(name, value):
    with pytest.raises(ValueError, match=f"^{name} must be a whole number, got {re.escape(repr(value))}$"):
        WHOLE[name](value)


@pytest.mark.parametrize("name", sorted(WHOLE))
def test_counts_below_their_minimum_are_refused(name):
    minimum = 2 if name == "n_channels" else 1
    with pytest.raises(ValueError, match=f"^{name} must be at least {minimum}, got 0$"):
        WHOLE[name](0)


def test_valid_settings_keep_their_values_and_types():
    from lava_proprio.deploy.decision.state import DecisionState
    from lava_proprio.models import HybridSNN
    from lava_proprio.models.timeline import time_points
    from lava_proprio.training.synthetic import order_spikes

    with pytest.raises(ValueError, match="n_channels must be an even number >= 2, got 3"):
        order_spikes(1, n_channels=3, phase_ms=4)
    x, y = order_spikes(np.int64(1), n_channels=4.0, phase_ms=4.0)
    assert x.shape == (2, 4, 16) and y.tolist() == [0, 1]
    st = DecisionState(3.0, margin=np.int64(2), window=10.0)
    assert (st.n_classes, st.margin, st.window) == (3, 2, 10)
    assert all(type(v) is int for v in (st.n_classes, st.margin, st.window))
    assert DecisionState(3, margin=None).margin is None and DecisionState(3).window is None
    assert time_points(500.0, 200.0).tolist() == [200, 400, 500]
    assert time_points(np.int64(300)).tolist() == [100, 200, 300]
    gain = HybridSNN(4, 2, hidden=(4, 4), input_gain=2).first_layer_gain
    assert gain == 2.0 and type(gain) is float


def test_the_dataset_window_is_a_positive_number(tmp_path):
    from lava_proprio.data import ProprioDataset
    from lava_proprio.training.synthetic import write_synthetic_dataset

    path = write_synthetic_dataset(tmp_path / "d.h5", n_per_class=1, n_classes=2, n_sensors=1, steps=100)
    for value in (float("nan"), "40", True, 0, -5):
        with pytest.raises(ValueError, match=f"^ProprioDataset: window_ms must be a positive number, got "
                                             f"{re.escape(repr(value))}$"):
            ProprioDataset(path, kind="spikes", window_ms=value)
    assert len(ProprioDataset(path, kind="spikes", window_ms=40.5)[0][0][0]) == 40


def test_run_refuses_a_nan_duration(tmp_path, capfd):
    from lava_proprio.cli import main

    for value in ("nan", "inf", "0", "-1"):
        assert main(["run", str(tmp_path / "m.net"), "--source", "file:d.h5:0", "--seconds", value]) == 1
        assert f"--seconds must be a positive number, got {float(value)!r}" in capfd.readouterr().err
