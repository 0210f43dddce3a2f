"""Summaries of LCM logs: channels, their types, message counts, rates and duration, and the damage.

Every payload is decoded (`mbot_lab.logs.codec`), so a log is called healthy only when a replay
would use every message of a known type: a payload that does not decode is counted on its channel
and named (event number, byte offset) in the damage account, as are damaged stretches of bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mbot_lab.logs import codec
from mbot_lab.logs.damage import LogDamage
from mbot_lab.logs.eventlog import read_events


@dataclass
class ChannelSummary:
    type: str | None                  # LCM type name, None for a channel of unknown type
    count: int = 0
    first_utime: int = 0
    last_utime: int = 0
    damaged: int = 0                  # payloads that do not decode (counted in `count` too)

    @property
    def rate_hz(self) -> float:
        span = (self.last_utime - self.first_utime) / 1e6
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0


@dataclass
class LogSummary:
    path: Path
    events: int = 0
    first_timestamp: int = 0
    last_timestamp: int = 0
    channels: dict[str, ChannelSummary] = field(default_factory=dict)
    damage: LogDamage | None = None

    def __post_init__(self) -> None:
        if self.damage is None:
            self.damage = LogDamage(self.path)

    @property
    def duration_s(self) -> float:
        return (self.last_timestamp - self.first_timestamp) / 1e6 if self.events else 0.0

    @property
    def healthy(self) -> bool:
        return not self.damage

    def as_dict(self) -> dict:
        return {
            "path": str(self.path),
            "events": self.events,
            "duration_s": round(self.duration_s, 6),
            "healthy": self.healthy,
            "damage": self.damage.as_dict(),
            "warnings": self.damage.sentences(),
            "channels": {
                name: {"type": c.type, "count": c.count, "rate_hz": round(c.rate_hz, 3),
                       "damaged": c.damaged}
                for name, c in sorted(self.channels.items())
            },
        }


def summarize(path: str | Path) -> LogSummary:
    """Read and decode a whole log; rates use the log's event timestamps (one clock for every
    channel)."""
    summary = LogSummary(Path(path))
    damage = summary.damage
    for event in read_events(path, on_damage=damage.add_stretch):
        if summary.events == 0:
            summary.first_timestamp = event.timestamp
        summary.last_timestamp = event.timestamp
        summary.events += 1
        channel = summary.channels.get(event.channel)
        if channel is None:
            channel = summary.channels[event.channel] = ChannelSummary(None, 0, event.timestamp)
        try:
            lcm_type = codec.lcm_type_for(event.channel, event.data)
            if lcm_type is not None:
                channel.type = codec.type_name(lcm_type)
                codec.decode(event.channel, event.data)
        except codec.DamagedPayload as exc:
            channel.damaged += 1
            damage.add_payload(event, exc)
        channel.count += 1
        channel.last_utime = event.timestamp
    return summary


def format_summary(summary: LogSummary) -> str:
    lines = [f"{summary.path}: {summary.events} events, {summary.duration_s:.1f} s"]
    width = max((len(n) for n in summary.channels), default=7)
    lines.append(f"  {'channel':<{width}}  {'type':<22} {'count':>7} {'rate Hz':>8}")
    for name, c in sorted(summary.channels.items()):
        kind = c.type or "(unknown type, skipped)"
        extra = f"  {c.damaged} damaged, skipped" if c.damaged else ""
        lines.append(f"  {name:<{width}}  {kind:<22} {c.count:>7} {c.rate_hz:>8.2f}{extra}")
    lines.extend(f"  warning: {sentence}" for sentence in summary.damage.sentences())
    return "\n".join(lines)
