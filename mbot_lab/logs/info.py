"""Summaries of LCM logs: channels, their types, message counts, rates and duration."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mbot_lab.logs.codec import FingerprintMismatch, lcm_type_for, type_name
from mbot_lab.logs.eventlog import read_events


@dataclass
class ChannelSummary:
    type: str | None                  # LCM type name, None for a channel of unknown type
    count: int = 0
    first_utime: int = 0
    last_utime: int = 0
    bad_fingerprints: int = 0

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
    damage: str | None = None

    @property
    def duration_s(self) -> float:
        return (self.last_timestamp - self.first_timestamp) / 1e6 if self.events else 0.0

    def as_dict(self) -> dict:
        return {
            "path": str(self.path),
            "events": self.events,
            "duration_s": round(self.duration_s, 6),
            "damage": self.damage,
            "channels": {
                name: {"type": c.type, "count": c.count, "rate_hz": round(c.rate_hz, 3),
                       "bad_fingerprints": c.bad_fingerprints}
                for name, c in sorted(self.channels.items())
            },
        }


def summarize(path: str | Path) -> LogSummary:
    """Read a whole log; rates use the log's event timestamps (one clock for every channel)."""
    summary = LogSummary(Path(path))
    damage: list[str] = []
    for event in read_events(path, on_damage=damage.append):
        if summary.events == 0:
            summary.first_timestamp = event.timestamp
        summary.last_timestamp = event.timestamp
        summary.events += 1
        channel = summary.channels.get(event.channel)
        if channel is None:
            channel = summary.channels[event.channel] = ChannelSummary(None, 0, event.timestamp)
        try:
            lcm_type = lcm_type_for(event.channel, event.data)
            if lcm_type is not None:
                channel.type = type_name(lcm_type)
        except FingerprintMismatch:
            channel.bad_fingerprints += 1
        channel.count += 1
        channel.last_utime = event.timestamp
    summary.damage = damage[0] if damage else None
    return summary


def format_summary(summary: LogSummary) -> str:
    lines = [f"{summary.path}: {summary.events} events, {summary.duration_s:.1f} s"]
    width = max((len(n) for n in summary.channels), default=7)
    lines.append(f"  {'channel':<{width}}  {'type':<22} {'count':>7} {'rate Hz':>8}")
    for name, c in sorted(summary.channels.items()):
        kind = c.type or "(unknown type, skipped)"
        extra = f"  {c.bad_fingerprints} with a foreign fingerprint" if c.bad_fingerprints else ""
        lines.append(f"  {name:<{width}}  {kind:<22} {c.count:>7} {c.rate_hz:>8.2f}{extra}")
    if summary.damage:
        lines.append(f"  warning: {summary.damage}")
    return "\n".join(lines)
