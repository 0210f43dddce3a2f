"""Student stub: wheel-speed control, calibrated feed-forward plus a PID per wheel (report II.A.1).

Run it: ``mbot-lab check control.wheel_speed``; ``mbot-lab step-test --wheel 0.5 --student
control.wheel_speed`` (rise, settling, overshoot and steady-state error of both wheels on the
simulator; without --student it runs the reference, to compare; ``--calibration FILE`` from
``mbot-lab calibrate``).
"""

from __future__ import annotations

from mbot_lab.control.calibration import Calibration
from mbot_lab.control.pid import PID, PIDGains
from mbot_lab.control.wheel_speed import DEFAULT_WHEEL_GAINS

__all__ = ["DEFAULT_WHEEL_GAINS", "WheelSpeedController"]


class WheelSpeedController:
    """Feed-forward + PID per wheel → duties in [-1, 1].

    Args:
        calibration: the duty ↔ speed lines (default: Calibration.nominal()).
        gains: PID gains used for both wheels: self.left = pid_class(gains), self.right =
            pid_class(gains).
        feedforward: False runs PID only.
        pid_class: the PID implementation to build the two loops with: pid_class(gains).
    """

    def __init__(self, calibration: Calibration | None = None, gains: PIDGains = DEFAULT_WHEEL_GAINS,
                 feedforward: bool = True, pid_class: type = PID):
        self.calibration = calibration or Calibration.nominal()
        self.feedforward = feedforward
        self.left = pid_class(gains)
        self.right = pid_class(gains)

    def reset(self) -> None:
        """Reset both wheels' PID loops."""
        raise NotImplementedError

    def update(self, setpoint_left: float, setpoint_right: float, measured_left: float,
               measured_right: float, dt: float) -> tuple[float, float]:
        """Duties (left, right) for wheel speed setpoints and measurements [m/s] after `dt` [s].

        For each wheel: d = clip(FF(v*) + PID(v* − v), −1, 1), FF(v*) =
        self.calibration.duty(side, v*) with side "left" or "right" (0 when self.feedforward is
        False), PID = that wheel's self.left / self.right .update(v* − v, dt). A zero setpoint
        gives duty 0.0 and resets that wheel's PID (without updating it).
        """
        raise NotImplementedError
