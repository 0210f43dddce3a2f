"""Record every message on a bus to an LCM log (the course's tools and `mbot-lab log info` read it).

Each event's timestamp is the source's utime at publication; the payload is the LCM encoding of
the message (`mbot_lab.logs.codec.encode`), the gyro written in the robot's `gyro_units`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from mbot_lab.bus import Bus
from mbot_lab.logs.codec import CHANNEL_TYPES, encode
from mbot_lab.logs.eventlog import LogWriter

__all__ = ["Recorder"]


class Recorder:
    """Subscribe to every channel of `bus` and write what has an LCM type.

    Args:
        bus: the bus to record.
        path: the log file to write (overwritten).
        clock: returns the current utime [µs] (e.g. ``lambda: sim.utime``).
        gyro_units: units of the IMU gyro in the log ("deg/s" like the firmware, or "rad/s").
    """

    def __init__(self, bus: Bus, path: str | Path, clock: Callable[[], int], gyro_units: str = "deg/s"):
        self.writer = LogWriter(path)
        self.clock = clock
        self.gyro_units = gyro_units
        self.skipped: set[str] = set()
        self._unsubscribe = bus.subscribe_all(self._on_message)

    def _on_message(self, channel: str, message) -> None:
        if channel not in CHANNEL_TYPES:
            self.skipped.add(channel)
            return
        self.writer.write(channel, self.clock(), encode(channel, message, gyro_units=self.gyro_units))

    @property
    def count(self) -> int:
        return self.writer.count

    def close(self) -> None:
        self._unsubscribe()
        self.writer.close()

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
