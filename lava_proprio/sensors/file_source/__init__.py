"""FileSource: a Lava Process that replays the trials of a dataset file on the 1 ms grid (lava-nc's layout: process.py, models.py)."""

from lava_proprio.sensors.file_source import models  # noqa: F401  registers the ProcessModel
from lava_proprio.sensors.file_source.models import PyFileSourceModel
from lava_proprio.sensors.file_source.process import FileSource

__all__ = ["FileSource", "PyFileSourceModel"]
