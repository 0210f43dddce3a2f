"""Student stub: PID controller with output and integral limits and a filtered derivative
(report II.A.1, Table I). Reference: mbot_lab/control/pid.py."""

from __future__ import annotations

from mbot_lab.control.pid import PIDGains

__all__ = ["PIDGains", "PID"]


class PID:
    """One PID loop; call `update(error, dt)` every control tick.

    Args:
        gains: PIDGains(kp, ki, kd, tf, out_min, out_max, integral_limit).
    """

    def __init__(self, gains: PIDGains):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        """Forget the integral and the derivative: set self.integral = 0, self.derivative = 0 and
        forget the previous error."""
        raise NotImplementedError

    def update(self, error: float, dt: float) -> float:
        """The control output for `error` after a step of `dt` [s] (raise ValueError if dt <= 0).

            I_k = clip(I_{k-1} + e_k·Δt, −integral_limit, integral_limit)   only while
                  |e_k| ≤ integral_band (otherwise I_k = I_{k-1})
            D_k = α·D_{k-1} + (1 − α)·(e_k − e_{k-1})/Δt,  α = tf/(tf + Δt)  (α = 0 when tf = 0;
                  D = 0 on the first update, so a setpoint step gives no kick)
            u_k = clip(kp·e_k + ki·I_k + kd·D_k, out_min, out_max)
        """
        raise NotImplementedError
