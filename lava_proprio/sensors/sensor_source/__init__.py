"""SensorSource: a Lava Process that reads the live sensor board over pyserial (lava-nc's layout: process.py, models.py)."""

from lava_proprio.sensors.sensor_source import models  # noqa: F401  registers the ProcessModel
from lava_proprio.sensors.sensor_source.models import PySensorSourceModel
from lava_proprio.sensors.sensor_source.process import SensorSource, COUNT_NAMES

__all__ = ["SensorSource", "PySensorSourceModel", "COUNT_NAMES"]
