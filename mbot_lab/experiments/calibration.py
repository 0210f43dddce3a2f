"""The duty sweep that calibrates the motors on the simulator (report II.A.1): the wheels turn in
opposite directions (the robot spins in place) while the duty steps from −1 to 1, and each wheel's
steady speed, measured from the encoders, is fitted per wheel and direction (`control.calibration`).
"""

from __future__ import annotations

import numpy as np

from mbot_lab.control.kinematics import wheel_travel
from mbot_lab.experiments._sim import hold, open_sim
from mbot_lab.messages import MBOT_MOTOR_PWM_CMD, WheelDuty

__all__ = ["calibration_sweep"]


def calibration_sweep(world="square", seed: int = 0, *, robot=None, registry=None, noise=None,
                      duty_step: float = 0.05, hold_s: float = 0.8) -> dict:
    """Sweep the duty from −1 to 1 and measure each wheel's steady speed from the encoders.

    The wheels are driven in opposite directions so the robot spins in place. Each duty is held
    `hold_s`; the speed is the tick change over the second half of the hold (eqs. 1–2 / Δt).

    Returns duties, left_speeds, right_speeds [m/s] (arrays), the fitted Calibration
    (`control.calibration.fit_calibration` from the registry) and max/min wheel speeds.
    """
    sim, bus = open_sim(world, seed=seed, robot=robot, registry=registry, noise=noise, lidar=False)
    calibration = sim.registry.load("control.calibration")
    n = int(round(1.0 / duty_step))
    duties = np.concatenate([-np.arange(n, 0, -1), np.arange(1, n + 1)]) * duty_step
    left_speeds, right_speeds = [], []
    for duty in duties:
        message = lambda utime, d=float(duty): WheelDuty(utime, d, -d)
        hold(sim, bus, MBOT_MOTOR_PWM_CMD, message, hold_s / 2)
        ticks0, t0 = sim.encoders.read(), sim.utime
        hold(sim, bus, MBOT_MOTOR_PWM_CMD, message, hold_s / 2)
        ticks1, t1 = sim.encoders.read(), sim.utime
        ds_left, ds_right = wheel_travel(ticks1[0] - ticks0[0], ticks1[1] - ticks0[1], sim.robot)
        left_speeds.append(ds_left / ((t1 - t0) * 1e-6))
        right_speeds.append(ds_right / ((t1 - t0) * 1e-6))
    bus.publish(MBOT_MOTOR_PWM_CMD, WheelDuty(sim.utime, 0.0, 0.0))
    # The right wheel ran at −d while the left ran at d; the duty list is symmetric, so the
    # right wheel's speed at duties[i] was measured at step n − 1 − i.
    left, right = np.asarray(left_speeds), np.asarray(right_speeds)[::-1]
    fit = calibration.fit_calibration(duties, left, right)
    speeds = np.abs(np.concatenate([left, right]))
    moving = speeds[speeds > 1e-3]
    return {"duties": duties, "left_speeds": left, "right_speeds": right, "calibration": fit,
            "max_wheel_speed": float(speeds.max()),
            "min_wheel_speed": float(moving.min()) if moving.size else 0.0,
            "sim_time_s": sim.utime * 1e-6}
