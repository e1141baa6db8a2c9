"""The ``SpindleEncoder`` Lava Process and its CPU process model.

Kept in its own folder, as lava's processes are (``lava/proc/lif/``): Lava
looks for process models by importing every module beside the process.
"""

from lava_proprio.encoding.spindle_encoder.models import PySpindleEncoderModel
from lava_proprio.encoding.spindle_encoder.process import SpindleEncoder

__all__ = ["PySpindleEncoderModel", "SpindleEncoder"]
