"""The controller experiments of the report, run on the simulator: the duty sweep that calibrates
the motors, and the wheel-speed and body-velocity step responses (report II.A.1).

The step responses are sampled at the physics rate from the simulated motors and body (the truth),
and at the Pico's rate from the encoders (what the controller sees); the metrics use the truth:

- rise time: from 10 % to 90 % of the setpoint;
- settling time: from the step until the response stays within ±5 % of the setpoint;
- overshoot: (max − setpoint)/setpoint [%], 0 when it never exceeds the setpoint;
- steady-state error: mean of the last 0.5 s − setpoint.
"""

from __future__ import annotations

import math

import numpy as np

from mbot_lab.bus import Bus
from mbot_lab.messages import (MBOT_MOTOR_COMMAND, MBOT_MOTOR_PWM_CMD, MBOT_MOTOR_VEL_CMD,
                               MotorCommand, WheelDuty, WheelSpeeds)

__all__ = ["BODY_SEQUENCE", "step_metrics", "calibration_sweep", "wheel_step_test",
           "body_step_test"]

BODY_SEQUENCE = (
    ("forward", 0.25, 2.0), ("forward", 0.5, 2.0), ("forward", 1.0, 1.0),
    ("turn", math.pi / 8, 2.0), ("turn", math.pi / 2, 2.0), ("turn", math.pi, 2.0),
)
"""The report's body-frame sequences: (axis, setpoint [m/s or rad/s], duration [s])."""


def step_metrics(t, y, setpoint: float, band: float = 0.05, tail_s: float = 0.5) -> dict:
    """Rise time, settling time [s], overshoot [%] and steady-state error of a step response
    `y(t)` (t from the step, in s) towards `setpoint` (see the module docstring)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float) * math.copysign(1.0, setpoint)
    target = abs(setpoint)
    def first(mask):
        idx = np.flatnonzero(mask)
        return float(t[idx[0]]) if idx.size else None
    t10, t90 = first(y >= 0.1 * target), first(y >= 0.9 * target)
    outside = np.flatnonzero(np.abs(y - target) > band * target)
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == len(t) - 1:
        settling = None
    else:
        settling = float(t[outside[-1] + 1])
    tail = y[t >= t[-1] - tail_s]
    return {
        "setpoint": setpoint,
        "rise_time_s": None if t10 is None or t90 is None else t90 - t10,
        "settling_time_s": settling,
        "overshoot_pct": max(float(y.max()) - target, 0.0) / target * 100.0,
        "steady_state_error": (float(tail.mean()) - target) * math.copysign(1.0, setpoint),
    }


def _sim(world, seed, robot, registry, noise, calibration):
    from mbot_lab.sources.sim import SimSource

    sim = SimSource(world, seed=seed, robot=robot, registry=registry, noise=noise, lidar=False,
                    calibration=calibration)
    bus = Bus()
    sim.attach(bus)
    return sim, bus


def _hold(sim, bus, channel, message_for, seconds, on_step=None):
    """Re-send a command at the Pico's rate (the watchdog) for `seconds`, calling on_step."""
    end = sim.utime + int(round(seconds * 1e6))
    next_send = sim.utime
    while sim.utime < end:
        if sim.utime >= next_send:
            bus.publish(channel, message_for(sim.utime))
            next_send += sim.pico.period_us
        sim.step()
        if on_step is not None:
            on_step()


def calibration_sweep(world="square", seed: int = 0, *, robot=None, registry=None, noise=None,
                      duty_step: float = 0.05, hold_s: float = 0.8) -> dict:
    """Sweep the duty from −1 to 1 and measure each wheel's steady speed from the encoders.

    The wheels are driven in opposite directions so the robot spins in place. Each duty is held
    `hold_s`; the speed is the tick change over the second half of the hold (eqs. 1–2 / Δt).

    Returns duties, left_speeds, right_speeds [m/s] (arrays), the fitted Calibration
    (`control.calibration.fit_calibration` from the registry) and max/min wheel speeds.
    """
    sim, bus = _sim(world, seed, robot, registry, noise, None)
    calibration = sim.registry.load("control.calibration")
    distances = sim.registry.load("odometry.odometry").wheel_distances
    n = int(round(1.0 / duty_step))
    duties = np.concatenate([-np.arange(n, 0, -1), np.arange(1, n + 1)]) * duty_step
    left_speeds, right_speeds = [], []
    for duty in duties:
        message = lambda utime, d=float(duty): WheelDuty(utime, d, -d)
        _hold(sim, bus, MBOT_MOTOR_PWM_CMD, message, hold_s / 2)
        ticks0, t0 = sim.encoders.read(), sim.utime
        _hold(sim, bus, MBOT_MOTOR_PWM_CMD, message, hold_s / 2)
        ticks1, t1 = sim.encoders.read(), sim.utime
        ds_left, ds_right = distances(ticks1[0] - ticks0[0], ticks1[1] - ticks0[1], sim.robot)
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


def wheel_step_test(setpoint: float = 0.5, duration_s: float = 2.0, world="square", seed: int = 0,
                    *, robot=None, registry=None, noise=None, calibration=None) -> dict:
    """Step both wheel-speed setpoints to `setpoint` [m/s] from rest (MBOT_MOTOR_VEL_CMD).

    Returns metrics per wheel and the time series: t [s], left/right true speed [m/s] at the
    physics rate, and the encoder-measured speeds at the Pico's rate.
    """
    sim, bus = _sim(world, seed, robot, registry, noise, calibration)
    r_left, r_right = sim.robot.wheel_radius_left, sim.robot.wheel_radius_right
    series = {"t": [], "left": [], "right": []}
    measured = {"t": [], "left": [], "right": []}
    t_start = sim.utime
    bus.subscribe("MBOT_MOTOR_VEL", lambda m: (measured["t"].append((m.utime - t_start) * 1e-6),
                                               measured["left"].append(m.left * r_left),
                                               measured["right"].append(m.right * r_right)))

    def sample():
        series["t"].append((sim.utime - t_start) * 1e-6)
        series["left"].append(sim.motor_left.speed)
        series["right"].append(sim.motor_right.speed)

    _hold(sim, bus, MBOT_MOTOR_VEL_CMD,
          lambda utime: WheelSpeeds(utime, setpoint / r_left, setpoint / r_right), duration_s, sample)
    return {"setpoint": setpoint, "duration_s": duration_s,
            "left": step_metrics(series["t"], series["left"], setpoint),
            "right": step_metrics(series["t"], series["right"], setpoint),
            "series": series, "measured": measured}


def body_step_test(sequence=BODY_SEQUENCE, world="square", seed: int = 0, *, robot=None,
                   registry=None, noise=None, calibration=None, rest_s: float = 1.0) -> dict:
    """The report's body-velocity steps (MBOT_MOTOR_COMMAND), each from rest at the start pose.

    Returns a list of segments, each with its metrics (on the true body velocity) and series
    t, v [m/s], w [rad/s] (truth, physics rate).
    """
    sim, bus = _sim(world, seed, robot, registry, noise, calibration)
    segments = []
    for axis, setpoint, duration in sequence:
        sim.set_pose(sim.start_pose)
        _hold(sim, bus, MBOT_MOTOR_COMMAND, lambda utime: MotorCommand(utime, 0.0, 0.0), rest_s)
        series = {"t": [], "v": [], "w": []}
        t_start = sim.utime

        def sample():
            v, w = sim.physics.twist
            series["t"].append((sim.utime - t_start) * 1e-6)
            series["v"].append(v)
            series["w"].append(w)

        v_cmd, w_cmd = (setpoint, 0.0) if axis == "forward" else (0.0, setpoint)
        _hold(sim, bus, MBOT_MOTOR_COMMAND, lambda utime: MotorCommand(utime, v_cmd, w_cmd),
              duration, sample)
        response = series["v"] if axis == "forward" else series["w"]
        segments.append({"axis": axis, "duration_s": duration,
                         **step_metrics(series["t"], response, setpoint), "series": series})
    return {"segments": segments}
