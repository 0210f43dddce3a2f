"""Wheel-speed control: calibrated feed-forward plus a PID per wheel (report II.A.1).

For each wheel, with setpoint v* and measured speed v (from the encoder ticks of the last tick) [m/s]:

    d = clip(FF(v*) + PID(v* − v), −1, 1),     FF(v*) = m·v* + c   (the calibration line)

A zero setpoint gives zero duty and resets that wheel's PID, so a stopped robot does not creep on
an integral that wound up.
"""

from __future__ import annotations

from mbot_lab.control.calibration import Calibration
from mbot_lab.control.pid import PID, PIDGains

__all__ = ["DEFAULT_WHEEL_GAINS", "WheelSpeedController"]

DEFAULT_WHEEL_GAINS = PIDGains(kp=0.3, ki=3.0, kd=0.0, tf=0.04, out_min=-1.0, out_max=1.0,
                               integral_limit=0.05, integral_band=0.08)
"""Duty per m/s of speed error, tuned on the simulated MBot at the 25 Hz loop: the calibrated
feed-forward does the step, the PI loop removes what the calibration misses (5 % overshoot,
0.1 s settling, 0.2 % steady-state error on a 0.5 m/s step; `mbot-lab step-test`). The report's
Table I numbers were not in the material available to us; these take their place in the same form."""


class WheelSpeedController:
    """Feed-forward + PID per wheel → duties in [-1, 1].

    Args:
        calibration: the duty ↔ speed lines (default: `Calibration.nominal()`).
        gains: PID gains used for both wheels.
        feedforward: False runs PID only (for the step-test comparison).
        pid_class: the PID implementation (the simulated Pico passes the registry's `control.pid`).
    """

    def __init__(self, calibration: Calibration | None = None, gains: PIDGains = DEFAULT_WHEEL_GAINS,
                 feedforward: bool = True, pid_class: type = PID):
        self.calibration = calibration or Calibration.nominal()
        self.feedforward = feedforward
        self.left = pid_class(gains)
        self.right = pid_class(gains)

    def reset(self) -> None:
        self.left.reset()
        self.right.reset()

    def update(self, setpoint_left: float, setpoint_right: float, measured_left: float,
               measured_right: float, dt: float) -> tuple[float, float]:
        """Duties (left, right) for wheel speed setpoints and measurements [m/s] after `dt` [s]."""
        return (self._wheel("left", self.left, setpoint_left, measured_left, dt),
                self._wheel("right", self.right, setpoint_right, measured_right, dt))

    def _wheel(self, side: str, pid: PID, setpoint: float, measured: float, dt: float) -> float:
        if setpoint == 0.0:
            pid.reset()
            return 0.0
        ff = self.calibration.duty(side, setpoint) if self.feedforward else 0.0
        return min(max(ff + pid.update(setpoint - measured, dt), -1.0), 1.0)
