"""Sources: the only part of the stack that differs between the simulator, the robot and a log.

A source publishes timestamped sensor messages (LIDAR, MBOT_ENCODERS, MBOT_IMU, ODOMETRY, and
TRUE_POSE where it knows it) on the bus, and takes the robot's commands from the bus
(MBOT_MOTOR_COMMAND for body velocities, MBOT_MOTOR_PWM_CMD for wheel duties). The nodes of the
stack never know which source they run on.

The driver of a run (a command, the TUI's worker, a test) calls ``step()`` until it returns False.
A simulated or replayed source runs on its own clock, as fast as the CPU allows; pacing to the wall
clock is the driver's business. A robot source runs on the wall clock and blocks in ``step()`` only
briefly.

Implementations: `mbot_lab.sources.sim` (pymunk world), `mbot_lab.sources.replay` (LCM log),
`mbot_lab.sources.serial` (the Pico and the RPLidar).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from mbot_lab.bus import Bus


@runtime_checkable
class Source(Protocol):
    name: str
    """What the UI shows: ``sim:convex``, ``replay:drive_square.log``, ``serial:/dev/ttyACM0``."""

    def attach(self, bus: Bus) -> None:
        """Publish on `bus` from now on and subscribe to the command channels."""

    def step(self) -> bool:
        """Advance by one tick of the source, publishing what is due; False once it has ended."""

    @property
    def utime(self) -> int:
        """The source's current time [µs]."""

    def close(self) -> None:
        """Stop the robot (where there is one) and release files and ports."""
