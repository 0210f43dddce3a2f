"""The synchronous in-process message bus that connects the nodes of the stack.

``publish`` calls every subscriber of the channel in subscription order, in the caller's thread,
before it returns: a simulated or replayed run is therefore deterministic. Observers (the recorder,
the TUI, grader probes) subscribe to every channel with ``subscribe_all``.

Example:
    >>> bus = Bus()
    >>> seen = []
    >>> bus.subscribe("ODOMETRY", seen.append)
    >>> bus.publish("ODOMETRY", 42)
    >>> seen
    [42]
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Callable

Handler = Callable[[Any], None]
ChannelHandler = Callable[[str, Any], None]


class Bus:
    def __init__(self) -> None:
        self._handlers: dict[str, list[Handler]] = defaultdict(list)
        self._observers: list[ChannelHandler] = []
        self.counts: dict[str, int] = defaultdict(int)
        """Messages published per channel since the bus was made."""

    def subscribe(self, channel: str, handler: Handler) -> Callable[[], None]:
        """Call ``handler(message)`` for every message on `channel`; returns an unsubscribe function."""
        self._handlers[channel].append(handler)
        return lambda: self._handlers[channel].remove(handler)

    def subscribe_all(self, handler: ChannelHandler) -> Callable[[], None]:
        """Call ``handler(channel, message)`` for every message on every channel (after the nodes)."""
        self._observers.append(handler)
        return lambda: self._observers.remove(handler)

    def publish(self, channel: str, message: Any) -> None:
        self.counts[channel] += 1
        for handler in tuple(self._handlers.get(channel, ())):
            handler(message)
        for observer in tuple(self._observers):
            observer(channel, message)
