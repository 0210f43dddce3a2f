"""Body-frame velocity control: forward and turn-rate PIDs → wheel speed setpoints (report II.A.1).

With command (v*, ω*) and the body velocity measured from the encoders (v, ω):

    v_c = v* + PID_v(v* − v)
    ω_c = ω* + PID_ω(ω* − ω)
    v_L = v_c − ω_c·b/2,    v_R = v_c + ω_c·b/2                 (inverse differential kinematics)

and both wheel setpoints are scaled down together when one exceeds the wheels' maximum speed, so a
saturated command keeps its curvature. A zero command gives zero setpoints and resets the loops.
"""

from __future__ import annotations

from mbot_lab.control.pid import PID, PIDGains

__all__ = ["DEFAULT_FORWARD_GAINS", "DEFAULT_TURN_GAINS", "BodyFrameController"]

DEFAULT_FORWARD_GAINS = PIDGains(kp=0.1, ki=1.0, kd=0.0, tf=0.04, out_min=-0.3, out_max=0.3,
                                 integral_limit=0.1, integral_band=0.05)
"""Correction [m/s] per m/s of forward-speed error (tuned on the simulator, in the form of the
report's Table I; see `control.wheel_speed`)."""
DEFAULT_TURN_GAINS = PIDGains(kp=0.1, ki=1.0, kd=0.0, tf=0.04, out_min=-1.0, out_max=1.0,
                              integral_limit=0.2, integral_band=0.5)
"""Correction [rad/s] per rad/s of turn-rate error."""



class BodyFrameController:
    """(v*, ω*) [m/s, rad/s] → (v_L, v_R) wheel surface speed setpoints [m/s].

    Args:
        wheelbase: b [m].
        max_wheel_speed: [m/s] the setpoints are scaled to stay within it.
        forward_gains, turn_gains: the two PID loops (the correction added to the command).
        pid_class: the PID implementation (the simulated Pico passes the registry's `control.pid`).
    """

    def __init__(self, wheelbase: float, max_wheel_speed: float = 0.662,
                 forward_gains: PIDGains = DEFAULT_FORWARD_GAINS,
                 turn_gains: PIDGains = DEFAULT_TURN_GAINS, pid_class: type = PID):
        self.wheelbase = wheelbase
        self.max_wheel_speed = max_wheel_speed
        self.forward = pid_class(forward_gains)
        self.turn = pid_class(turn_gains)

    def reset(self) -> None:
        self.forward.reset()
        self.turn.reset()

    def update(self, v_cmd: float, w_cmd: float, v_meas: float, w_meas: float,
               dt: float) -> tuple[float, float]:
        """Wheel setpoints (left, right) [m/s]."""
        if v_cmd == 0.0 and w_cmd == 0.0:
            self.reset()
            return 0.0, 0.0
        v = v_cmd + self.forward.update(v_cmd - v_meas, dt)
        w = w_cmd + self.turn.update(w_cmd - w_meas, dt)
        left = v - 0.5 * w * self.wheelbase
        right = v + 0.5 * w * self.wheelbase
        peak = max(abs(left), abs(right))
        if peak > self.max_wheel_speed:
            left, right = left * self.max_wheel_speed / peak, right * self.max_wheel_speed / peak
        return left, right
