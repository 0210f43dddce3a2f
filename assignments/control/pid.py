"""Student stub: PID controller with output and integral limits and a filtered derivative
(report II.A.1, Table I).

The gains are the fields of `PIDGains`: `PIDGains.kp`, `PIDGains.ki`, `PIDGains.kd`, `PIDGains.tf`
(derivative filter time constant [s], 0: no filter), `PIDGains.out_min`, `PIDGains.out_max`,
`PIDGains.integral_limit`, `PIDGains.integral_band` (the limits default to ±inf).

Run it: ``mbot-lab check control.pid``; ``mbot-lab step-test --wheel 0.5 --student control.pid``
(the simulated wheel-speed and body loops are built from your PID: rise, settling, overshoot;
without --student the same run uses the reference, to compare).
"""

from __future__ import annotations

from mbot_lab.control.pid import PIDGains

__all__ = ["PIDGains", "PID"]


class PID:
    """One PID loop; call `update(error, dt)` every control tick.

    Args:
        gains: a PIDGains, kept as self.gains (the controllers build one PID per loop).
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
                  on the first update after reset there is no e_{k-1}: D stays 0, so a setpoint
                  step gives no kick)
            u_k = clip(kp·e_k + ki·I_k + kd·D_k, out_min, out_max)

        (kp … integral_band: the fields of self.gains.) Keep I_k in self.integral and D_k in
        self.derivative (the checks read them) and e_k for the next update.
        """
        raise NotImplementedError
