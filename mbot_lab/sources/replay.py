"""Replay an LCM log on the bus, in message-utime order, as fast as the driver steps it.

The log's payloads are decoded with `mbot_lab.logs.codec` (channels of unknown type are skipped)
and sorted by each message's own utime — the course's logs stamp events on the logging machine up
to 0.56 s away from the messages' utimes, and the stack associates messages by utime. A message
without a utime, or with one more than a minute away from its event's timestamp (the W18 staff's
SLAM_MAP and SLAM_PARTICLES), takes the event's timestamp.

A damaged log replays what survives: damaged stretches of bytes and payloads that do not decode
(cut short, impossible counts, NaN or infinite poses) are skipped and kept in ``damage``
(`mbot_lab.logs.damage.LogDamage`), each stretch and each channel's bad payloads said once in a
sentence to ``on_damage`` (default: a LogDamageWarning).

For a driver that paces the replay (the TUI: pause, speed, seek) the source offers ``seek(utime)``,
``advance_to(utime)``, ``duration_s``, ``progress`` and ``next_utime``.

Example:
    >>> source = ReplaySource("tests/data/logs/sweep_convex_10mx10m_5cm.log")  # doctest: +SKIP
    >>> source.attach(bus); while source.step(): pass                           # doctest: +SKIP
"""

from __future__ import annotations

import bisect
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable

from mbot_lab import messages as m
from mbot_lab.bus import Bus
from mbot_lab.errors import LogFormatError
from mbot_lab.logs import codec
from mbot_lab.logs.damage import LogDamage
from mbot_lab.logs.eventlog import LogDamageWarning, read_events

__all__ = ["ReplaySource", "ReplayEvent", "load_events", "LOG_PREFIX", "detect_preset", "recorded_robot"]

MAX_CLOCK_GAP_US = 60_000_000  # a message utime further than this from its event's timestamp is bogus


class ReplayEvent(tuple):
    """(utime, channel, message) of one decoded log event."""

    __slots__ = ()

    def __new__(cls, utime: int, channel: str, message: Any):
        return super().__new__(cls, (utime, channel, message))

    utime = property(lambda self: self[0])
    channel = property(lambda self: self[1])
    message = property(lambda self: self[2])


def load_events(path: str | Path, *, channels: Iterable[str] | None = None,
                exclude: Iterable[str] = (), gyro_units: str = "deg/s",
                damage: LogDamage | None = None) -> list[ReplayEvent]:
    """Decode a log's events (known channels only), sorted by message utime (stable).

    Damaged stretches and payloads are skipped and recorded in `damage`; without one, each
    sentence of the damage is a LogDamageWarning.
    """
    wanted = None if channels is None else set(channels)
    skip = set(exclude)
    account = damage if damage is not None else LogDamage(path)
    events = []
    for event in read_events(path, on_damage=account.add_stretch):
        if (wanted is not None and event.channel not in wanted) or event.channel in skip:
            continue
        try:
            message = codec.decode(event.channel, event.data, gyro_units=gyro_units)
        except codec.DamagedPayload as exc:
            account.add_payload(event, exc)
            continue
        if message is None:
            continue
        utime = getattr(message, "utime", None)
        if utime is None or abs(int(utime) - event.timestamp) > MAX_CLOCK_GAP_US:
            # no utime, or one on no clock at all (the W18 staff SLAM_MAP / SLAM_PARTICLES carry
            # garbage utimes): the logging machine's timestamp is the best time we have
            utime = event.timestamp
        events.append(ReplayEvent(int(utime), event.channel, message))
    events.sort(key=lambda e: e[0])
    if damage is None:
        for sentence in account.sentences():
            warnings.warn(sentence, LogDamageWarning, stacklevel=2)
    return events


class ReplaySource:
    """A Source that publishes a log's messages in utime order.

    Args:
        log_path: the LCM log.
        channels: publish only these log channels (default: every decodable one).
        exclude: log channels not to publish.
        remap: publish log channel A as B (e.g. ``{"SLAM_POSE": "LOG/SLAM_POSE"}`` so a SLAM node
            that publishes SLAM_POSE can still read the log's own).
        gyro_units: the IMU gyro units on the wire ("deg/s" in the course logs).
        batch: publish every event sharing the next utime in one step (default) or one per step.
        on_damage: called with each sentence of the damage account (see `LogDamage.sentences`);
            default: a LogDamageWarning each.
    """

    def __init__(self, log_path: str | Path, *, channels: Iterable[str] | None = None,
                 exclude: Iterable[str] = (), remap: dict[str, str] | None = None,
                 gyro_units: str = "deg/s", batch: bool = True,
                 on_damage: Callable[[str], None] | None = None):
        self.path = Path(log_path)
        self.name = f"replay:{self.path.name}"
        self.damage = LogDamage(self.path)
        self.events = load_events(self.path, channels=channels, exclude=exclude,
                                  gyro_units=gyro_units, damage=self.damage)
        report = on_damage or (lambda text: warnings.warn(text, LogDamageWarning, stacklevel=3))
        for sentence in self.damage.sentences():
            report(sentence)
        if not self.events:
            why = (f" ({self.damage.bytes_skipped} damaged bytes skipped, "
                   f"{len(self.damage.payloads)} payloads that do not decode)") if self.damage else ""
            raise LogFormatError(f"{self.path}: no messages of a known type to replay{why}")
        self.remap = dict(remap or {})
        self.batch = batch
        self._utimes = [e[0] for e in self.events]
        self._index = 0
        self._utime = self.start_utime
        self.bus: Bus | None = None

    # -- the Source protocol ----------------------------------------------------------------------

    def attach(self, bus: Bus) -> None:
        self.bus = bus  # a log takes no commands

    def step(self) -> bool:
        """Publish the next event (all events of the next utime when batching); False at the end."""
        if self._index >= len(self.events):
            return False
        utime = self.events[self._index][0]
        while self._index < len(self.events) and self.events[self._index][0] == utime:
            self._publish(self.events[self._index])
            self._index += 1
            if not self.batch:
                break
        self._utime = utime
        return True

    @property
    def utime(self) -> int:
        """The utime of the last published event (the log's start before any)."""
        return self._utime

    def close(self) -> None:
        self.bus = None

    # -- pacing -----------------------------------------------------------------------------------

    @property
    def start_utime(self) -> int:
        return self.events[0][0]

    @property
    def end_utime(self) -> int:
        return self.events[-1][0]

    @property
    def duration_s(self) -> float:
        return (self.end_utime - self.start_utime) / 1e6

    @property
    def progress(self) -> float:
        """Fraction of the log's duration already replayed, in [0, 1]."""
        span = self.end_utime - self.start_utime
        if self._index >= len(self.events):
            return 1.0
        return 0.0 if span <= 0 else (self._utime - self.start_utime) / span

    @property
    def next_utime(self) -> int | None:
        """The utime of the next event to publish (None at the end)."""
        return self.events[self._index][0] if self._index < len(self.events) else None

    @property
    def finished(self) -> bool:
        return self._index >= len(self.events)

    def seek(self, utime: int) -> None:
        """Continue from the first event at or after `utime` (nothing is published)."""
        self._index = bisect.bisect_left(self._utimes, int(utime))
        self._utime = max(self.start_utime, min(int(utime), self.end_utime))

    def advance_to(self, utime: int) -> int:
        """Publish every event with utime ≤ `utime`; returns how many were published."""
        start = self._index
        stop = bisect.bisect_right(self._utimes, int(utime))
        for event in self.events[start:stop]:
            self._publish(event)
        self._index = max(start, stop)
        self._utime = max(self._utime, min(int(utime), self.end_utime))
        return max(0, stop - start)

    def run(self) -> int:
        """Publish everything left; returns the number of events published."""
        start = self._index
        self.advance_to(self.end_utime)
        return self._index - start

    def _publish(self, event: ReplayEvent) -> None:
        if self.bus is not None:
            self.bus.publish(self.remap.get(event[1], event[1]), event[2])


#: The log's own SLAM channels are replayed under this prefix, so ours can take their names.
LOG_PREFIX = "LOG/"


def detect_preset(source: ReplaySource) -> str | None:
    """``botlab-w18`` for a Scanse Sweep log (beam thetas running downward), else None."""
    for utime, channel, message in source.events:
        if channel == m.LIDAR and len(message) > 1:
            return "botlab-w18" if message.thetas[0] > message.thetas[-1] else None
    return None


def recorded_robot(source: ReplaySource):
    """The robot of the log's SENSOR_DESCRIPTION message (an imported log), else None."""
    from mbot_lab.config import robot_from_description

    for _, channel, message in source.events:
        if channel == m.SENSOR_DESCRIPTION:
            return robot_from_description(message, f"{source.path}: SENSOR_DESCRIPTION")
    return None
