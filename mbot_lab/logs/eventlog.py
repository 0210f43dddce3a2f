"""LCM event logs: a reader that resynchronises after damage, and a writer (through the `lcm`
package's EventLog).

A log is a concatenation of events, each a 28-byte big-endian header — sync word 0xEDA1DA01
(uint32), event number (int64), timestamp [µs] (int64), channel length (uint32), data length
(uint32) — then the channel name and the payload (LCM docs, "log file format").

A header that does not decode (no sync word, a channel length of 0 or above 256, a payload that
runs past the end of the file, a channel name that is not UTF-8) starts a damaged stretch. The
reader resumes at the next sync word whose header decodes, as the serial decoder
(`mbot_lab.link.frames`) does, and reports each stretch once: its bytes, and the events lost by the
event numbers either side (the logger numbers events 0, 1, 2, …). A damaged length is caught by the
header after it: one that does not decode, or whose number does not follow, sends the reader back
into the previous event for a header that does. The `lcm` package's own reader stops at the first
damaged header and loses the rest of the file.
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
SYNC_BYTES = struct.pack(">I", SYNC)
HEADER = struct.Struct(">IqqII")
MAX_CHANNEL = 256  # LCM's own limit on channel names


class LogDamageWarning(UserWarning):
    """A log that ends in, or contains, a damaged event."""


@dataclass(frozen=True, slots=True)
class Event:
    """One logged message: number, timestamp [µs] of the logging machine, channel, payload bytes,
    and the byte offset of its header in the file."""

    number: int
    timestamp: int
    channel: str
    data: bytes
    offset: int = 0


@dataclass(frozen=True, slots=True)
class DamagedStretch:
    """Bytes the reader skipped: `length` bytes from byte `offset`, for `reason`.

    tail: the file ends in the stretch. events_lost: the events missing between the event numbers
    either side; None at the tail, or when those numbers cannot be right (they go backwards, or
    leave more events than the skipped bytes could hold).
    """

    path: Path
    offset: int
    length: int
    reason: str
    tail: bool
    events_lost: int | None

    def __str__(self) -> str:
        if self.tail:
            return (f"{self.path}: the last {self.length} bytes, from byte {self.offset}, are not a "
                    f"complete event ({self.reason}) and were skipped")
        lost = ("an unknown number of events" if self.events_lost is None else
                "1 event" if self.events_lost == 1 else f"{self.events_lost} events")
        return (f"{self.path}: {self.length} damaged bytes from byte {self.offset} ({self.reason}) "
                f"were skipped, losing {lost}; reading resumed at byte {self.offset + self.length}")

    def as_dict(self) -> dict:
        return {"offset": self.offset, "bytes": self.length, "reason": self.reason,
                "tail": self.tail, "events_lost": self.events_lost}


def read_events(path: str | Path,
                on_damage: Callable[[DamagedStretch], None] | None = None) -> Iterator[Event]:
    """Yield the events of a log in file order, skipping damaged stretches.

    Args:
        path: the log file.
        on_damage: called with each damaged stretch; default: a LogDamageWarning with its sentence.

    Raises:
        LogFormatError: the file does not exist, is empty, or does not start with an LCM event.
    """
    path = Path(path)
    report = on_damage or (lambda stretch: warnings.warn(str(stretch), LogDamageWarning, stacklevel=3))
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
            if size < 4 or view[:4] != SYNC_BYTES:
                raise LogFormatError(f"{path} is not an LCM log: it does not start with the LCM "
                                     "sync word 0xEDA1DA01")
            yield from _events(view, size, path, report)
        finally:
            view.close()


def _events(view, size: int, path: Path, report: Callable[[DamagedStretch], None]) -> Iterator[Event]:
    # An event is held back until the header after it decodes and follows it in number: a damaged
    # length makes the next header land in the wrong place (or, by chance, on a later event's),
    # and a header found inside the held event then shows the held event is the damaged one.
    offset, last, held = 0, -1, None  # last: number of the last event yielded

    def stretch(start: int, resume: int, reason: str) -> DamagedStretch:
        lost = None
        if resume < size:
            lost = HEADER.unpack_from(view, resume)[1] - last - 1
            if not 0 <= lost <= (resume - start) // (HEADER.size + 1) + 1:
                lost = None  # a damaged event number, or logs joined end to end
        return DamagedStretch(path, start, resume - start, reason, resume == size, lost)

    while offset < size:
        header = _header(view, size, offset)
        if held is not None and (isinstance(header, str) or header[0] != held.number + 1):
            inside = _resync(view, held.offset + 1, offset)
            if inside < offset:
                report(stretch(held.offset, inside, "an event length is damaged"))
                offset, held = inside, None
                continue
        if held is not None:
            yield held
            last, held = held.number, None
        if isinstance(header, str):  # damaged from here: resume at the next header that decodes
            resume = _resync(view, offset + 1, size)
            report(stretch(offset, resume, header))
            offset = resume
            continue
        number, timestamp, channel, start, end = header
        held = Event(number, timestamp, channel, bytes(view[start:end]), offset)
        offset = end
    if held is not None:
        yield held


def _header(view, size: int, offset: int) -> tuple[int, int, str, int, int] | str:
    """(number, timestamp, channel, payload start, payload end) of the event at `offset`, or why
    there is none."""
    if size - offset < HEADER.size:
        return f"a header cut short, {size - offset} of {HEADER.size} bytes"
    sync, number, timestamp, channel_len, data_len = HEADER.unpack_from(view, offset)
    if sync != SYNC:
        return "no sync word"
    if channel_len == 0 or channel_len > MAX_CHANNEL:
        return f"channel length {channel_len}"
    start = offset + HEADER.size
    end = start + channel_len + data_len
    if end > size:
        return f"the event needs {end - offset} bytes, {size - offset} are left"
    try:
        channel = bytes(view[start:start + channel_len]).decode("utf-8")
    except UnicodeDecodeError:
        return "the channel name is not UTF-8"
    return number, timestamp, channel, start + channel_len, end


def _resync(view, start: int, stop: int) -> int:
    """The offset of the first sync word in [start, stop) whose header decodes (`stop`: none)."""
    size = len(view)
    candidate = view.find(SYNC_BYTES, start, stop)
    while candidate >= 0:
        if not isinstance(_header(view, size, candidate), str):
            return candidate
        candidate = view.find(SYNC_BYTES, candidate + 1, stop)
    return stop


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
