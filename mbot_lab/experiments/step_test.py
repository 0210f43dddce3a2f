"""The controllers' step responses on the simulator (report II.A.1): both wheel-speed setpoints,
and the report's body-velocity sequences, each stepped from rest.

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

from mbot_lab.experiments._sim import hold, open_sim
from mbot_lab.messages import MBOT_MOTOR_COMMAND, MBOT_MOTOR_VEL_CMD, MotorCommand, WheelSpeeds

__all__ = ["BODY_SEQUENCE", "step_metrics", "wheel_step_test", "body_step_test"]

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


def wheel_step_test(setpoint: float = 0.5, duration_s: float = 2.0, world="square", seed: int = 0,
                    *, robot=None, registry=None, noise=None, calibration=None) -> dict:
    """Step both wheel-speed setpoints to `setpoint` [m/s] from rest (MBOT_MOTOR_VEL_CMD).

    Returns metrics per wheel and the time series: t [s], left/right true speed [m/s] at the
    physics rate, and the encoder-measured speeds at the Pico's rate.
    """
    sim, bus = open_sim(world, seed=seed, robot=robot, registry=registry, noise=noise, lidar=False,
                        calibration=calibration)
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

    hold(sim, bus, MBOT_MOTOR_VEL_CMD,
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
    sim, bus = open_sim(world, seed=seed, robot=robot, registry=registry, noise=noise, lidar=False,
                        calibration=calibration)
    segments = []
    for axis, setpoint, duration in sequence:
        sim.set_pose(sim.start_pose)
        hold(sim, bus, MBOT_MOTOR_COMMAND, lambda utime: MotorCommand(utime, 0.0, 0.0), rest_s)
        series = {"t": [], "v": [], "w": []}
        t_start = sim.utime

        def sample():
            v, w = sim.physics.twist
            series["t"].append((sim.utime - t_start) * 1e-6)
            series["v"].append(v)
            series["w"].append(w)

        v_cmd, w_cmd = (setpoint, 0.0) if axis == "forward" else (0.0, setpoint)
        hold(sim, bus, MBOT_MOTOR_COMMAND, lambda utime: MotorCommand(utime, v_cmd, w_cmd),
              duration, sample)
        response = series["v"] if axis == "forward" else series["w"]
        segments.append({"axis": axis, "duration_s": duration,
                         **step_metrics(series["t"], response, setpoint), "series": series})
    return {"segments": segments}
