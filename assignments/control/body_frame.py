"""Student stub: body-frame velocity control, forward and turn PIDs → wheel speed setpoints
(report II.A.1). Reference: mbot_lab/control/body_frame.py."""

from __future__ import annotations

from mbot_lab.control.body_frame import DEFAULT_FORWARD_GAINS, DEFAULT_TURN_GAINS
from mbot_lab.control.pid import PID, PIDGains

__all__ = ["DEFAULT_FORWARD_GAINS", "DEFAULT_TURN_GAINS", "BodyFrameController"]


class BodyFrameController:
    """(v*, ω*) [m/s, rad/s] → (v_L, v_R) wheel surface speed setpoints [m/s].

    Args:
        wheelbase: b [m].
        max_wheel_speed: [m/s] the setpoints are scaled to stay within it.
        forward_gains, turn_gains: the two PID loops; pid_class builds them: pid_class(gains).
    """

    def __init__(self, wheelbase: float, max_wheel_speed: float = 0.662,
                 forward_gains: PIDGains = DEFAULT_FORWARD_GAINS,
                 turn_gains: PIDGains = DEFAULT_TURN_GAINS, pid_class: type = PID):
        self.wheelbase = wheelbase
        self.max_wheel_speed = max_wheel_speed
        self.forward = pid_class(forward_gains)
        self.turn = pid_class(turn_gains)

    def reset(self) -> None:
        """Reset both loops."""
        raise NotImplementedError

    def update(self, v_cmd: float, w_cmd: float, v_meas: float, w_meas: float,
               dt: float) -> tuple[float, float]:
        """Wheel setpoints (left, right) [m/s]:

            v_c = v* + PID_v(v* − v),   ω_c = ω* + PID_ω(ω* − ω)
            v_L = v_c − ω_c·b/2,        v_R = v_c + ω_c·b/2

        scaled together so that max(|v_L|, |v_R|) ≤ max_wheel_speed; (0, 0) and a reset for a zero
        command.
        """
        raise NotImplementedError
