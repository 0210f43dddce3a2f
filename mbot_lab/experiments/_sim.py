"""What the simulator experiments share: a simulator on its own bus, and a command held at the
Pico's rate."""

from __future__ import annotations

from mbot_lab.bus import Bus
from mbot_lab.sources.sim import SimSource

__all__ = ["open_sim", "hold"]


def open_sim(world, **options) -> tuple[SimSource, Bus]:
    """A `SimSource` of `world` (a name, a file or a `World`; `options` are SimSource's keywords)
    attached to a new bus."""
    sim = SimSource(world, **options)
    bus = Bus()
    sim.attach(bus)
    return sim, bus


def hold(sim: SimSource, bus: Bus, channel: str, message_for, seconds: float, on_step=None) -> None:
    """Re-send `message_for(utime)` on `channel` at the Pico's rate (its watchdog stops the motors
    1 s after the last command) for `seconds`, calling `on_step()` after every physics step."""
    end = sim.utime + int(round(seconds * 1e6))
    next_send = sim.utime
    while sim.utime < end:
        if sim.utime >= next_send:
            bus.publish(channel, message_for(sim.utime))
            next_send += sim.pico.period_us
        sim.step()
        if on_step is not None:
            on_step()
