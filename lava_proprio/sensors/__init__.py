"""The sources of the Lava graph: a dataset file and the live sensor board.

- :class:`FileSource`: replays trials of a dataset file on the 1 ms grid.
- :class:`SensorSource`: reads the ESP32 stream through any pyserial URL.
- :mod:`~lava_proprio.sensors.protocol`: the wire protocol (docs/serial-protocol.md):
  readings lines, and the spike lines of a board that encodes (docs/hardware.md).
- :class:`SerialStream`: the non-blocking reader both the SensorSource and
  ``lava-proprio record`` use.
- :mod:`~lava_proprio.sensors.emulator`: an ESP32 emulator for tests and demos.
- :func:`stop_graph`: stops a graph also after a source failed (lava-nc 0.10's
  ``stop()`` hangs then); :func:`run_steps` runs one so that Ctrl-C stops it cleanly.

docs/sources.md describes them; docs/serial-protocol.md the wire protocol.

The Lava Processes are imported on first use so that the protocol and the
reader load without Lava.
"""

from lava_proprio.sensors.graph import run_steps, stop_graph
from lava_proprio.sensors.protocol import (
    LineParser,
    ProtocolError,
    checksum,
    format_line,
    format_spike_line,
    parse_line,
    parse_spike_line,
)
from lava_proprio.sensors.stream import (
    DEFAULT_BAUD,
    LinkTooSlow,
    Sample,
    SensorDisconnected,
    SensorError,
    SensorStalled,
    SerialStream,
    SpikeStep,
    WrongStreamKind,
)

__all__ = [
    "DEFAULT_BAUD",
    "FileSource",
    "LineParser",
    "LinkTooSlow",
    "ProtocolError",
    "Sample",
    "SensorDisconnected",
    "SensorError",
    "SensorSource",
    "SensorStalled",
    "SerialStream",
    "SpikeStep",
    "WrongStreamKind",
    "checksum",
    "format_line",
    "format_spike_line",
    "parse_line",
    "parse_spike_line",
    "run_steps",
    "stop_graph",
]


def __getattr__(name):
    if name == "FileSource":
        from lava_proprio.sensors.file_source import FileSource

        return FileSource
    if name == "SensorSource":
        from lava_proprio.sensors.sensor_source import SensorSource

        return SensorSource
    raise AttributeError(f"module 'lava_proprio.sensors' has no attribute {name!r}")
