"""The synchronous in-process message bus that connects the nodes of the stack.

``publish`` calls every subscriber of the channel in subscription order, in the caller's thread,
before it returns: a simulated or replayed run is therefore deterministic. Observers (the recorder,
the TUI, grader probes) subscribe to every channel with ``subscribe_all``.

Example:
    >>> bus = Bus()
    >>> seen = []
    >>> _ = bus.subscribe("ODOMETRY", seen.append)
    >>> bus.publish("ODOMETRY", 42)
    >>> seen
    [42]
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Callable

from mbot_lab.errors import MbotLabError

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


class GuardedBus:
    """The bus as one node sees it: its handlers stop, and report once, when they fail.

    Args:
        bus: the bus the node is on.
        on_failure: called once with the `MbotLabError` of the first handler that failed.
    """

    def __init__(self, bus: Bus, on_failure: Callable[[MbotLabError], None]):
        self._bus = bus
        self._on_failure = on_failure
        self.enabled = True
        self._unsubscribe: list[Callable[[], None]] = []

    def subscribe(self, channel: str, handler: Handler) -> Callable[[], None]:
        def guarded(message):
            if not self.enabled:
                return
            try:
                handler(message)
            except MbotLabError as exc:
                self.enabled = False
                self._on_failure(exc)

        stop = self._bus.subscribe(channel, guarded)
        self._unsubscribe.append(stop)
        return stop

    def publish(self, channel: str, message: Any) -> None:
        self._bus.publish(channel, message)

    def close(self) -> None:
        """Unsubscribe every handler and stay off."""
        for stop in self._unsubscribe:
            stop()
        self._unsubscribe.clear()
        self.enabled = False
