"""The simulated Pico: the MBot firmware's control loop, with the stack's components inside.

Every tick (25 Hz by default, `RobotConfig.control_rate_hz`), as the firmware does:

1. read the encoders, and turn the tick changes into wheel speeds (eqs. 1–2 / Δt,
   `mbot_lab.control.kinematics.wheel_travel`: the wheel loop does not depend on the odometry component);
2. integrate odometry (`odometry.odometry`, or `odometry.gyrodometry` with the gyro);
3. run the controllers on the latest command: a body velocity (MBOT_MOTOR_COMMAND) goes through
   `control.body_frame` then `control.wheel_speed`; wheel speeds (MBOT_MOTOR_VEL_CMD, rad/s) through
   `control.wheel_speed`; raw duties (MBOT_MOTOR_PWM_CMD) go straight to the motors;
4. stop the motors when no command has arrived for 1 s (the firmware's watchdog);
5. publish MBOT_ENCODERS, ODOMETRY, MBOT_IMU, and MBOT_VEL, MBOT_MOTOR_VEL, MBOT_MOTOR_PWM.

Components come from a Registry, so a student's controller or odometry runs on the simulated robot.
A part whose component fails (an unfilled stub, a function that raises or hangs) is switched off
and the loop carries on without it, as a firmware with a fault flag would: without odometry no
ODOMETRY is published, without the controllers the motors hold still (raw duties still work).
`faults` holds the sentence of each part switched off; `take_faults` returns each once, so the
source can say it.
"""

from __future__ import annotations

from typing import Callable

from mbot_lab.components import REFERENCE, Registry
from mbot_lab.config import RobotConfig
from mbot_lab.control.calibration import Calibration
from mbot_lab.control.kinematics import wheel_travel
from mbot_lab.errors import MbotLabError
from mbot_lab.messages import (MBOT_ENCODERS, MBOT_IMU, MBOT_MOTOR_PWM, MBOT_MOTOR_VEL, MBOT_VEL,
                               ODOMETRY, Encoders, Imu, MotorCommand, WheelDuty, WheelSpeeds)

__all__ = ["SimPico", "WATCHDOG_US"]

WATCHDOG_US = 1_000_000


class SimPico:
    """The firmware loop. Feed commands with `command_*`, call `tick` at the loop rate.

    Args:
        robot: the robot description (the firmware's build constants).
        registry: where the controllers and odometry come from.
        calibration: the motor calibration the wheel-speed controller loads.
        gyrodometry: integrate ODOMETRY with `odometry.gyrodometry` instead of `odometry.odometry`.
        publish: ``publish(channel, message)``.
        start: the pose odometry starts from (default the origin, like the firmware).
    """

    def __init__(self, robot: RobotConfig, publish: Callable[[str, object], None], *,
                 registry: Registry = REFERENCE, calibration: Calibration | None = None,
                 gyrodometry: bool = False, start=None):
        self.robot = robot
        self.publish = publish
        self.period_us = int(round(1e6 / robot.control_rate_hz))
        self.faults: dict[str, str] = {}
        self._unreported: list[MbotLabError] = []
        pid = registry.load("control.pid").PID
        if gyrodometry:
            self.odometry = self._safely("odometry", lambda: registry.load("odometry.gyrodometry").Gyrodometry(
                robot, pose=start))
        else:
            self.odometry = self._safely("odometry", lambda: registry.load("odometry.odometry").Odometry(
                robot, pose=start))
        self.gyrodometry = gyrodometry
        self.body = self._safely("controllers", lambda: registry.load("control.body_frame").BodyFrameController(
            robot.wheelbase, robot.max_wheel_speed, pid_class=pid))
        self.wheels = self._safely("controllers", lambda: registry.load("control.wheel_speed").WheelSpeedController(
            calibration or Calibration.nominal(robot.max_wheel_speed), pid_class=pid))
        self.mode = "stop"
        self.command: tuple[float, float] = (0.0, 0.0)
        self.last_command_utime: int | None = None
        self.duties = (0.0, 0.0)
        self._last_ticks: tuple[int, int] | None = None
        self._last_utime: int | None = None
        self.watchdog_stops = 0

    # -- commands --------------------------------------------------------------------------------
    def command_velocity(self, message: MotorCommand, utime: int) -> None:
        self._command("velocity", (float(message.trans_v), float(message.angular_v)), utime)

    def command_wheel_speeds(self, message: WheelSpeeds, utime: int) -> None:
        """Wheel speed setpoints in rad/s (MBOT_MOTOR_VEL_CMD), forward positive."""
        self._command("wheel", (message.left * self.robot.wheel_radius_left,
                                message.right * self.robot.wheel_radius_right), utime)

    def command_pwm(self, message: WheelDuty, utime: int) -> None:
        self._command("pwm", (float(message.left), float(message.right)), utime)

    def _command(self, mode: str, value: tuple[float, float], utime: int) -> None:
        if mode != self.mode:
            self._safely("controllers", lambda: (self.body.reset(), self.wheels.reset()))
        self.mode, self.command, self.last_command_utime = mode, value, utime

    # -- faults ----------------------------------------------------------------------------------
    def _safely(self, part: str, call: Callable[[], object], default=None):
        """`call()`, or `default` once `part` has failed (its first failure switches it off)."""
        if part in self.faults:
            return default
        try:
            return call()
        except MbotLabError as exc:
            self.faults[part] = str(exc)
            self._unreported.append(exc)
            return default

    def take_faults(self) -> list[MbotLabError]:
        """The failures since the last call, each once."""
        faults, self._unreported = self._unreported, []
        return faults

    # -- the loop --------------------------------------------------------------------------------
    def tick(self, utime: int, ticks: tuple[int, int], imu: Imu) -> tuple[float, float]:
        """One loop iteration at `utime` [µs] with the encoder totals and an IMU reading.

        Returns the duties (left, right) to hold until the next tick.
        """
        dt_us = self.period_us if self._last_utime is None else utime - self._last_utime
        dt = dt_us * 1e-6
        last = self._last_ticks or ticks
        delta = (ticks[0] - last[0], ticks[1] - last[1])
        encoders = Encoders(int(utime), int(ticks[0]), int(ticks[1]), int(delta[0]), int(delta[1]),
                            int(dt_us if self._last_utime is not None else 0))
        self._last_ticks, self._last_utime = ticks, utime
        ds_left, ds_right = wheel_travel(delta[0], delta[1], self.robot)
        v_left, v_right = ds_left / dt, ds_right / dt
        v_body = 0.5 * (v_left + v_right)
        w_body = (v_right - v_left) / self.robot.wheelbase
        if self.gyrodometry:
            pose = self._safely("odometry", lambda: self.odometry.update(encoders, float(imu.gyro[2]) * dt))
        else:
            pose = self._safely("odometry", lambda: self.odometry.update(encoders))

        if self.last_command_utime is not None and utime - self.last_command_utime > WATCHDOG_US:
            if self.mode != "stop":
                self.watchdog_stops += 1
            self._command("stop", (0.0, 0.0), self.last_command_utime)
        if self.mode == "velocity":
            duties = self._safely("controllers", lambda: self.wheels.update(
                *self.body.update(*self.command, v_body, w_body, dt), v_left, v_right, dt), (0.0, 0.0))
        elif self.mode == "wheel":
            duties = self._safely("controllers", lambda: self.wheels.update(
                *self.command, v_left, v_right, dt), (0.0, 0.0))
        elif self.mode == "pwm":
            duties = tuple(min(max(d, -1.0), 1.0) for d in self.command)
        else:
            duties = (0.0, 0.0)
        self.duties = (float(duties[0]), float(duties[1]))

        publish = self.publish
        publish(MBOT_ENCODERS, encoders)
        if pose is not None:
            publish(ODOMETRY, pose)
        publish(MBOT_IMU, imu)
        publish(MBOT_VEL, MotorCommand(int(utime), v_body, w_body))
        publish(MBOT_MOTOR_VEL, WheelSpeeds(int(utime), v_left / self.robot.wheel_radius_left,
                                            v_right / self.robot.wheel_radius_right))
        publish(MBOT_MOTOR_PWM, WheelDuty(int(utime), *self.duties))
        return self.duties
