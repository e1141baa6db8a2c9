"""Counts are whole numbers everywhere: one check (``lava_proprio.errors.whole_number``), refused
before any work, in the simulator, the serial readers, verify and training alike."""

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
