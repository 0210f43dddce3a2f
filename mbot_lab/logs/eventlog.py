"""LCM event logs: a tolerant reader and a writer (through the `lcm` package's EventLog).

A log is a concatenation of events, each a 28-byte big-endian header — sync word 0xEDA1DA01
(uint32), event number (int64), timestamp [µs] (int64), channel length (uint32), data length
(uint32) — then the channel name and the payload (LCM docs, "log file format").

The reader stops at the first damaged event (a truncated tail, a broken sync word, an impossible
length), after yielding every complete event before it, and reports where the damage starts once.
"""

from __future__ import annotations

import mmap
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from mbot_lab.errors import LogFormatError

SYNC = 0xEDA1DA01
HEADER = struct.Struct(">IqqII")
MAX_CHANNEL = 256  # LCM's own limit on channel names


class LogDamageWarning(UserWarning):
    """A log that ends in, or contains, a damaged event."""


@dataclass(frozen=True, slots=True)
class Event:
    """One logged message: number, timestamp [µs] of the logging machine, channel, payload bytes."""

    number: int
    timestamp: int
    channel: str
    data: bytes


def read_events(path: str | Path, on_damage: Callable[[str], None] | None = None) -> Iterator[Event]:
    """Yield the events of a log in file order.

    Args:
        path: the log file.
        on_damage: called once with a sentence when the log is damaged; default: a LogDamageWarning.

    Raises:
        LogFormatError: the file does not exist, is empty, or does not start with an LCM event.
    """
    path = Path(path)
    report = on_damage or (lambda message: warnings.warn(message, LogDamageWarning, stacklevel=3))
    try:
        handle = path.open("rb")
    except FileNotFoundError:
        raise LogFormatError(f"{path}: no such log file") from None
    except OSError as exc:
        raise LogFormatError(f"{path}: cannot be opened ({exc.strerror})") from None
    with handle:
        size = path.stat().st_size
        if size == 0:
            raise LogFormatError(f"{path} is empty, not an LCM log")
        view = mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            if size < 4 or struct.unpack_from(">I", view, 0)[0] != SYNC:
                raise LogFormatError(f"{path} is not an LCM log: it does not start with the LCM "
                                     "sync word 0xEDA1DA01")
            yield from _events(view, size, path, report)
        finally:
            view.close()


def _events(view, size: int, path: Path, report: Callable[[str], None]) -> Iterator[Event]:
    offset = 0
    count = 0
    while offset < size:
        if size - offset < HEADER.size:
            report(f"{path}: truncated event header at byte {offset} after {count} complete events; "
                   "the rest of the file is ignored")
            return
        sync, number, timestamp, channel_len, data_len = HEADER.unpack_from(view, offset)
        if sync != SYNC:
            report(f"{path}: corrupt event at byte {offset} (no sync word) after {count} complete "
                   "events; the rest of the file is ignored")
            return
        if channel_len == 0 or channel_len > MAX_CHANNEL:
            report(f"{path}: corrupt event at byte {offset} (channel length {channel_len}) after "
                   f"{count} complete events; the rest of the file is ignored")
            return
        start = offset + HEADER.size
        end = start + channel_len + data_len
        if end > size:
            report(f"{path}: truncated event at byte {offset} (needs {end - offset} bytes, "
                   f"{size - offset} left) after {count} complete events; the rest is ignored")
            return
        try:
            channel = bytes(view[start:start + channel_len]).decode("utf-8")
        except UnicodeDecodeError:
            report(f"{path}: corrupt event at byte {offset} (channel name is not UTF-8) after "
                   f"{count} complete events; the rest of the file is ignored")
            return
        yield Event(number, timestamp, channel, bytes(view[start + channel_len:end]))
        count += 1
        offset = end


class LogWriter:
    """Write events with the `lcm` package's EventLog, so the course's LCM tools read the result.

    Use as a context manager; the file is flushed event by event, so a crash loses nothing already
    written.
    """

    def __init__(self, path: str | Path, *, overwrite: bool = True):
        import lcm

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._log = lcm.EventLog(str(self.path), "w", overwrite=overwrite)
        except (OSError, ValueError) as exc:
            raise LogFormatError(f"{self.path}: cannot be written ({exc})") from None
        self.count = 0

    def write(self, channel: str, utime: int, data: bytes) -> None:
        self._log.write_event(int(utime), channel, data)
        self.count += 1

    def close(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
