"""Student stub: body-frame velocity control, forward and turn PIDs → wheel speed setpoints
(report II.A.1).

Run it: ``mbot-lab check control.body_frame``; ``mbot-lab step-test --body --student
control.body_frame`` (the report's forward and turn steps on the simulator; without --student it
runs the reference, to compare); ``mbot-lab drive-square --student control.body_frame``.
"""

from __future__ import annotations

from mbot_lab.control.body_frame import DEFAULT_FORWARD_GAINS, DEFAULT_TURN_GAINS
from mbot_lab.control.pid import PID, PIDGains

__all__ = ["DEFAULT_FORWARD_GAINS", "DEFAULT_TURN_GAINS", "BodyFrameController"]


class BodyFrameController:
    """(v*, ω*) [m/s, rad/s] → (v_L, v_R) wheel surface speed setpoints [m/s].

    Args:
        wheelbase: b [m] (the simulated robot passes `RobotConfig.wheelbase`).
        max_wheel_speed: [m/s] the setpoints are scaled to stay within it
            (`RobotConfig.max_wheel_speed`).
        forward_gains, turn_gains: the two PID loops (PIDGains); pid_class builds them:
            self.forward = pid_class(forward_gains), self.turn = pid_class(turn_gains) (the
            simulated robot passes control.pid's PID, yours with --student control.pid).
    """

    def __init__(self, wheelbase: float, max_wheel_speed: float = 0.662,
                 forward_gains: PIDGains = DEFAULT_FORWARD_GAINS,
                 turn_gains: PIDGains = DEFAULT_TURN_GAINS, pid_class: type = PID):
        self.wheelbase = wheelbase
        self.max_wheel_speed = max_wheel_speed
        self.forward = pid_class(forward_gains)
        self.turn = pid_class(turn_gains)

    def reset(self) -> None:
        """Reset both loops (self.forward.reset(), self.turn.reset())."""
        raise NotImplementedError

    def update(self, v_cmd: float, w_cmd: float, v_meas: float, w_meas: float,
               dt: float) -> tuple[float, float]:
        """Wheel setpoints (left, right) [m/s]:

            v_c = v* + PID_v(v* − v),   ω_c = ω* + PID_ω(ω* − ω)
            v_L = v_c − ω_c·b/2,        v_R = v_c + ω_c·b/2

        PID_v is self.forward.update(v* − v, dt), PID_ω is self.turn.update(ω* − ω, dt); b =
        self.wheelbase. When max(|v_L|, |v_R|) > self.max_wheel_speed both are multiplied by
        max_wheel_speed / max(|v_L|, |v_R|) (the curvature is kept). A zero command (v* = 0 and
        ω* = 0) returns (0.0, 0.0) and resets both loops, without updating them.
        """
        raise NotImplementedError
