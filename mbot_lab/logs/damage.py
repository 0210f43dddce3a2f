"""The account of what a reader skipped in one log: damaged stretches of bytes (from
`mbot_lab.logs.eventlog`) and payloads that do not decode (`mbot_lab.logs.codec.DamagedPayload`).

Readers (`log info`, the replay source) skip both and keep going; this says what was skipped, in one
sentence per stretch and one per channel, and as JSON.

Example:
    >>> damage = LogDamage("run.log")                                        # doctest: +SKIP
    >>> for event in read_events("run.log", on_damage=damage.add_stretch):   # doctest: +SKIP
    ...     try: codec.decode(event.channel, event.data)
    ...     except codec.DamagedPayload as exc: damage.add_payload(event, exc)
    >>> damage.sentences()                                                    # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mbot_lab.logs.eventlog import DamagedStretch, Event

LISTED = 3  # events named in a channel's sentence; the JSON lists them all


@dataclass(frozen=True, slots=True)
class BadPayload:
    """One event whose payload does not decode: its channel, event number, header offset and why."""

    channel: str
    number: int
    offset: int
    reason: str

    def as_dict(self) -> dict:
        return {"event": self.number, "offset": self.offset, "reason": self.reason}


@dataclass
class LogDamage:
    """Damaged stretches and undecodable payloads of the log at `path`, in file order."""

    path: Path
    stretches: list[DamagedStretch] = field(default_factory=list)
    payloads: list[BadPayload] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.path = Path(self.path)

    def add_stretch(self, stretch: DamagedStretch) -> None:
        """The `on_damage` callback of `read_events`."""
        self.stretches.append(stretch)

    def add_payload(self, event: Event, error: Exception) -> None:
        self.payloads.append(BadPayload(event.channel, event.number, event.offset, str(error)))

    def __bool__(self) -> bool:
        return bool(self.stretches or self.payloads)

    @property
    def bytes_skipped(self) -> int:
        return sum(stretch.length for stretch in self.stretches)

    def by_channel(self) -> dict[str, list[BadPayload]]:
        channels: dict[str, list[BadPayload]] = {}
        for payload in self.payloads:
            channels.setdefault(payload.channel, []).append(payload)
        return channels

    def sentences(self) -> list[str]:
        """One sentence per damaged stretch, then one per channel with undecodable payloads."""
        lines = [str(stretch) for stretch in self.stretches]
        for channel, bad in sorted(self.by_channel().items()):
            what = (f"1 {channel} message does not decode and was skipped" if len(bad) == 1 else
                    f"{len(bad)} {channel} messages do not decode and were skipped")
            named = "; ".join(f"event {p.number} at byte {p.offset} ({p.reason})" for p in bad[:LISTED])
            more = f"; and {len(bad) - LISTED} more" if len(bad) > LISTED else ""
            lines.append(f"{self.path}: {what}: {named}{more}")
        return lines

    def as_dict(self) -> dict:
        return {"stretches": [s.as_dict() for s in self.stretches],
                "bytes_skipped": self.bytes_skipped,
                "payloads": {channel: {"count": len(bad), "events": [p.as_dict() for p in bad]}
                             for channel, bad in sorted(self.by_channel().items())}}
