"""The MBot's DC motors: duty → wheel speed with a dead band, saturation, lag and mismatch.

Steady state, for a duty d ∈ [−1, 1] (per wheel and direction of rotation):

    v_ss(d) = 0                                              |d| < d_0   (static friction holds)
            = sign(d) · min(k · (|d| − d_off), v_max)         otherwise

with d_0 = d_off + v_min/k, so the slowest steady speed is v_min (the report's 0.065 m/s) and the
fastest v_max (≈ 0.662 m/s, reached just below full duty). The wheel follows v_ss through a
first-order lag of time constant τ:

    v ← v + (v_ss − v) · (1 − exp(−Δt/τ))

Speeds here are wheel *surface* speeds for the robot description's nominal radius [m/s]; the
motor turns the wheel at ω = v / r_nominal [rad/s]. The default pair differs left to right (gain,
dead band, top speed, lag) like two real motors of one robot, which is what calibration and the
wheel-speed PID are there to absorb.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["MotorParams", "MotorPair", "Motor"]


@dataclass(frozen=True)
class MotorParams:
    """One motor (see the module docstring for v_ss(d)).

    Args:
        k_forward, k_backward: speed per unit duty driving forward and backward [m/s].
        d_off: the duty below which the motor does not turn [duty].
        v_min: the slowest steady speed [m/s].
        v_max: the fastest steady speed [m/s].
        tau: the speed's time constant [s].
    """

    k_forward: float = 0.744
    k_backward: float = 0.744
    d_off: float = 0.06
    v_min: float = 0.065
    v_max: float = 0.662
    tau: float = 0.05

    def steady_speed(self, duty: float) -> float:
        """v_ss(d) [m/s] (see the module docstring)."""
        magnitude = abs(duty)
        k = self.k_forward if duty >= 0 else self.k_backward
        if magnitude < self.d_off + self.v_min / k:
            return 0.0
        return math.copysign(min(k * (magnitude - self.d_off), self.v_max), duty)


@dataclass(frozen=True)
class MotorPair:
    """The two motors of one robot; the default pair is mismatched on purpose."""

    left: MotorParams = field(default_factory=lambda: MotorParams(
        k_forward=0.744, k_backward=0.730, d_off=0.060, v_max=0.662, tau=0.050))
    right: MotorParams = field(default_factory=lambda: MotorParams(
        k_forward=0.712, k_backward=0.721, d_off=0.070, v_max=0.648, tau=0.060))

    def scaled(self, left_gain: float, right_gain: float) -> "MotorPair":
        """This pair with each motor's gains multiplied (a robot-to-robot spread)."""
        def scale(p: MotorParams, g: float) -> MotorParams:
            return MotorParams(p.k_forward * g, p.k_backward * g, p.d_off, p.v_min, p.v_max, p.tau)
        return MotorPair(scale(self.left, left_gain), scale(self.right, right_gain))


class Motor:
    """The state of one motor: the duty it is driven with and its current surface speed."""

    def __init__(self, params: MotorParams):
        self.params = params
        self.speed = 0.0  # [m/s]
        self.duty = 0.0
        self._lag = (None, 0.0)     # (dt, 1 − exp(−dt/τ)) of the last step

    @property
    def duty(self) -> float:
        return self._duty

    @duty.setter
    def duty(self, duty: float) -> None:
        # the steady speed changes only with the duty (the Pico sets it at its control rate, the
        # physics steps eight times as often): computed here, once per new duty
        self._duty = duty
        self._target = self.params.steady_speed(duty)

    def step(self, dt: float) -> float:
        """Advance the first-order lag by `dt` [s]; returns the new speed [m/s]:
        v ← v + (v_ss(d) − v)·(1 − exp(−dt/τ))."""
        last_dt, gain = self._lag
        if dt != last_dt:
            gain = 1.0 - math.exp(-dt / self.params.tau)
            self._lag = (dt, gain)
        self.speed += (self._target - self.speed) * gain
        return self.speed
