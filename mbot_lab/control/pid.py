"""PID controller with output and integral limits and a filtered derivative (report II.A.1, Table I).

In discrete time, with error e_k and step Δt:

    I_k = clip(I_{k-1} + e_k·Δt, −I_max, I_max)                  integral, clamped (anti-windup),
                                                                 and only while |e_k| ≤ e_band
    D_k = α·D_{k-1} + (1 − α)·(e_k − e_{k-1})/Δt,  α = T_f/(T_f + Δt)   first-order filtered derivative
    u_k = clip(Kp·e_k + Ki·I_k + Kd·D_k, u_min, u_max)

T_f is the derivative filter's time constant (the firmware's `Tf`); the derivative is zero on the
first update so a step in the setpoint gives no kick. The integral band e_band keeps the integral
from winding up while the loop is still rising towards a new setpoint (the feed-forward does
that part), which is what makes a PI loop on a lagging motor overshoot.

Example:
    >>> pid = PID(PIDGains(kp=2.0, ki=1.0))
    >>> round(pid.update(0.5, 0.04), 3)
    1.02
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PIDGains", "PID"]


@dataclass(frozen=True)
class PIDGains:
    """Gains and limits of one PID loop.

    Args:
        kp: output per unit of error.
        ki: output per unit of error · s.
        kd: output per unit of error / s.
        tf: derivative filter time constant [s] (0: no filter).
        out_min, out_max: output limits.
        integral_limit: bound on the integral of the error [error · s].
        integral_band: integrate only while |error| is at most this [error].
    """

    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    tf: float = 0.0
    out_min: float = -float("inf")
    out_max: float = float("inf")
    integral_limit: float = float("inf")
    integral_band: float = float("inf")


class PID:
    """One PID loop; call `update(error, dt)` every control tick."""

    def __init__(self, gains: PIDGains):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        """Forget the integral and the derivative (e.g. when the motors are stopped)."""
        self.integral = 0.0
        self.derivative = 0.0
        self._previous: float | None = None

    def update(self, error: float, dt: float) -> float:
        """The control output for `error` after a step of `dt` [s]."""
        g = self.gains
        if dt <= 0.0:
            raise ValueError(f"PID step must be positive, got dt={dt}")
        if abs(error) <= g.integral_band:
            self.integral = min(max(self.integral + error * dt, -g.integral_limit), g.integral_limit)
        if self._previous is not None:
            alpha = g.tf / (g.tf + dt) if g.tf > 0.0 else 0.0
            self.derivative = alpha * self.derivative + (1.0 - alpha) * (error - self._previous) / dt
        self._previous = error
        out = g.kp * error + g.ki * self.integral + g.kd * self.derivative
        return min(max(out, g.out_min), g.out_max)
