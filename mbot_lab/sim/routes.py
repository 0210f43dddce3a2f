"""Driving the simulated robot along waypoints with the RTR motion controller (`control.motion`).

The motion controller runs on ODOMETRY, whose frame is the robot's start pose (the Pico's
odometry starts at the origin, as on the real robot); routes given in the world frame are moved
into it through the start pose. These helpers are what `mbot-lab drive-square` and
`mbot-lab sim --route` use, and what a SLAM or planning test uses to record a drive:

    >>> result = drive_route("obstacles", seed=0, duration_s=2.0, lidar=False)
    >>> result["sim_time_s"]
    2.0
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mbot_lab.bus import Bus
from mbot_lab.components import Registry
from mbot_lab.config import RobotConfig
from mbot_lab.control.motion_node import MotionControllerNode
from mbot_lab.geometry import Pose2D, relative_poses, wrap_angle
from mbot_lab.messages import ODOMETRY, TRUE_POSE
from mbot_lab.sim.noise import SimNoise
from mbot_lab.sim.recorder import Recorder

__all__ = ["square_path", "route_path", "to_start_frame", "drive_path", "drive_square",
           "drive_route", "TravelMeter"]


class TravelMeter:
    """The distance the robot really drove [m]: the length of the TRUE_POSE path on `bus`."""

    def __init__(self, bus, start: Pose2D | None = None):
        self.distance_m = 0.0
        self._last = start
        bus.subscribe(TRUE_POSE, self._on_truth)

    def _on_truth(self, pose: Pose2D) -> None:
        if self._last is not None:
            self.distance_m += self._last.distance_to(pose)
        self._last = pose


def square_path(size: float = 1.0, loops: int = 1) -> np.ndarray:
    """Corners of a counter-clockwise square from the origin along +x, (4·loops, 3) [x, y, θ];
    each corner's θ is the heading of the next side, the last one is back at (0, 0, 0)."""
    corners = np.array([[size, 0.0, math.pi / 2], [size, size, math.pi],
                        [0.0, size, -math.pi / 2], [0.0, 0.0, 0.0]])
    return np.tile(corners, (loops, 1))


def route_path(points, final_heading: float | None = None) -> np.ndarray:
    """Waypoints (N, 2) → (N, 3) with each θ the heading towards the next point (so the final
    rotation at a waypoint is the first rotation of the next leg); the last keeps its leg's
    heading unless `final_heading` is given."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    headings = np.zeros(len(points))
    if len(points) > 1:
        legs = np.diff(points, axis=0)
        headings[:-1] = np.arctan2(legs[:, 1], legs[:, 0])
        headings[-1] = headings[-2] if final_heading is None else final_heading
    return np.column_stack([points, headings])


def to_start_frame(poses, start: Pose2D) -> np.ndarray:
    """World-frame (N, 3) poses → the frame of `start` (the odometry frame)."""
    local = relative_poses(poses, start.as_array())
    local[:, 2] = wrap_angle(local[:, 2])
    return local


def drive_path(sim, bus: Bus, node: MotionControllerNode, poses, timeout_s: float,
               settle_s: float = 0.5) -> bool:
    """Send `poses` (odometry frame) to the node and step until it is done (True) or the timeout."""
    node.follow(poses)
    end = sim.utime + int(timeout_s * 1e6)
    while not node.done:
        if sim.utime >= end or not sim.step():
            return False
    sim.run(settle_s)
    return True


def _make_sim(world, seed, robot, registry, noise, lidar, world_odometry=False, **pico):
    from mbot_lab.sources.sim import SimSource

    sim = SimSource(world, seed=seed, robot=robot, registry=registry, noise=noise, lidar=lidar,
                    world_odometry=world_odometry, **pico)
    bus = Bus()
    sim.attach(bus)
    node = MotionControllerNode(bus, registry=sim.registry, pose_channel=ODOMETRY)
    return sim, bus, node


def drive_square(world="square", seed: int = 0, size: float = 1.0, loops: int = 4, *,
                 robot: RobotConfig | None = None, registry: Registry | None = None,
                 noise: SimNoise | None = None, lidar: bool = False,
                 record: str | Path | None = None, calibration=None,
                 gyrodometry: bool = False) -> dict:
    """Drive `loops` squares of side `size` on odometry; score the end against the truth.
    `calibration` (a Calibration or its file) and `gyrodometry` go to the simulated Pico (SimSource).

    Returns a dict with final_error {position_m, heading_rad} (true end pose vs the start pose),
    odometry_drift_m and odometry_heading_drift_rad (odometry vs truth at the end),
    completed, sim_time_s and distance_m (true path length).
    """
    sim, bus, node = _make_sim(world, seed, robot, registry, noise, lidar, calibration=calibration,
                               gyrodometry=gyrodometry)
    recorder = Recorder(bus, record, lambda: sim.utime, sim.robot.gyro_units) if record else None
    travelled = TravelMeter(bus, sim.true_pose)
    try:
        completed = drive_path(sim, bus, node, square_path(size, loops),
                               timeout_s=40.0 * loops * max(size, 0.25) + 20.0)
    finally:
        if recorder:
            recorder.close()
    truth, start = sim.true_pose, sim.start_pose
    odometry = sim.odometry_pose
    return {
        "world": sim.world.name, "seed": seed, "size_m": size, "loops": loops,
        "gyrodometry": gyrodometry, "calibration": None if calibration is None else str(calibration),
        "completed": completed,
        "final_error": {"position_m": truth.distance_to(start),
                        "heading_rad": abs(wrap_angle(truth.theta - start.theta))},
        "odometry_drift_m": odometry.distance_to(truth),
        "odometry_heading_drift_rad": abs(wrap_angle(odometry.theta - truth.theta)),
        "sim_time_s": sim.utime * 1e-6,
        "distance_m": travelled.distance_m,
    }


def drive_route(world="obstacles", seed: int = 0, duration_s: float = 120.0, *, route=None,
                robot: RobotConfig | None = None, registry: Registry | None = None,
                noise: SimNoise | None = None, lidar: bool = True,
                record: str | Path | None = None, world_odometry: bool = False) -> dict:
    """Drive a world's route (or `route`, (N, 2) world-frame waypoints) over and over for
    `duration_s` of simulated time, optionally recording every channel to an LCM log.
    `world_odometry` puts ODOMETRY in the world frame (see SimSource).

    Returns sim_time_s, laps (completed passes over the route), distance_m and the final
    odometry drift (m) against the truth.
    """
    sim, bus, node = _make_sim(world, seed, robot, registry, noise, lidar, world_odometry)
    points = np.asarray(sim.world.route if route is None else route, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        from mbot_lab.errors import MbotLabError
        raise MbotLabError(f"world {sim.world.name!r} has no route; give one (x y; x y; ...)")
    lap = to_start_frame(route_path(points), sim.odometry_origin)
    recorder = Recorder(bus, record, lambda: sim.utime, sim.robot.gyro_units) if record else None
    travelled = TravelMeter(bus, sim.true_pose)
    end = int(round(duration_s * 1e6))
    laps = 0
    try:
        node.follow(lap)
        while sim.utime < end and sim.step():
            if node.done:
                laps += 1
                node.follow(lap)
    finally:
        if recorder:
            recorder.close()
    return {"world": sim.world.name, "seed": seed, "sim_time_s": sim.utime * 1e-6, "laps": laps,
            "waypoint": node.controller.index, "distance_m": travelled.distance_m,
            "odometry_drift_m": sim.odometry_pose.distance_to(sim.true_pose),
            "messages": dict(bus.counts)}
