"""Exploration on the simulator: the full stack (SLAM, exploration, A*, motion controller) until
exploration ends or a time limit, scored as the course scores it.

``run_exploration(world, seed)`` returns ``explored_fraction`` (of the world's free area a robot
of this radius can reach from the start, the part the SLAM map has observed: log-odds ≠ 0),
``mapped_free_fraction`` (the part it shows free: the cells at a wall's face that the map marks
occupied count against it), ``return_error_m``
(true distance from the start pose at the end; the course's rule is 0.05 m), ``sim_time_s``,
``wall_s``, ``distance_m`` (driven, from TRUE_POSE), the explorer's final state and reason.

SLAM runs on the simulator's settings: the sensor model of `mbot_lab.stack.sim_sensor_params`
(the likelihood field, read bilinearly) on `World.unknown_map` (offset half a cell from the
worlds' wall lattice). Both are why the return error holds with the particle filter's pose, not only with
the true one (see their docstrings for the figures).
"""

from __future__ import annotations

import math
import time

import numpy as np

from mbot_lab.components import REFERENCE
from mbot_lab.experiments._sim import open_sim
from mbot_lab.sim.routes import TravelMeter
from mbot_lab.stack import Stack, sim_sensor_params

__all__ = ["run_exploration"]


def run_exploration(world: str = "small-dungeon", seed: int = 0, time_limit_s: float = 900.0,
                    registry=None, particles: int = 300, mode: str = "slam",
                    meters_per_cell: float = 0.05, progress=None, keep_map: bool = False) -> dict:
    """Run one exploration; `progress(summary)` is called about every simulated 30 s. With
    `keep_map` the result also holds "map", the SLAM map at the end (for the report's figure)."""
    registry = registry or REFERENCE
    sim, bus = open_sim(world, seed=seed, registry=registry)
    start = sim.start_pose
    stack = Stack(bus, sim.robot, registry, mode=mode, particles=particles, seed=seed,
                  start=(start.x, start.y, start.theta), grid=sim.world.unknown_map(meters_per_cell),
                  sensor=sim_sensor_params())
    driven = TravelMeter(bus)
    events = []
    stack.on_event = lambda text, level="info": events.append((sim.utime, level, text))
    stack.start_exploration()
    end = int(time_limit_s * 1e6)
    t0 = time.perf_counter()
    next_report = 30_000_000
    while sim.utime < end and sim.step():
        stack.tick(sim.utime)
        if stack.explorer is not None and stack.explorer.done:
            # let the robot settle (the controller's last command), then stop
            settle = sim.utime + 500_000
            while sim.utime < settle and sim.step():
                stack.tick(sim.utime)
            break
        if progress is not None and sim.utime >= next_report:
            next_report += 30_000_000
            progress(_summary(sim, stack, driven, t0, world, seed, events))
    out = _summary(sim, stack, driven, t0, world, seed, events)
    if keep_map:
        out["map"] = stack.latest_map
    sim.close()
    return out


def _summary(sim, stack, driven, t0, world, seed, events) -> dict:
    truth = sim.true_pose
    start = sim.start_pose
    grid = stack.latest_map
    explored = mapped_free = 0.0
    if grid is not None:
        reachable = sim.world.reachable(start, sim.robot.robot_radius, meters_per_cell=grid.meters_per_cell)
        world_grid = sim.world.occupancy_grid(grid.meters_per_cell)
        rows, cols = np.nonzero(reachable)
        x, y = world_grid.cell_to_world(cols, rows)
        cx, cy = grid.world_to_cell(x, y)
        inside = grid.contains(cx, cy)
        values = np.zeros(len(rows), dtype=np.int8)
        values[inside] = grid.cells[cy[inside], cx[inside]]
        explored = float((values != 0).mean()) if len(values) else 0.0
        mapped_free = float((values < 0).mean()) if len(values) else 0.0
    status = stack.explorer.status if stack.explorer is not None else None
    return {
        "world": world, "seed": seed,
        "explored_fraction": explored,
        "mapped_free_fraction": mapped_free,
        "return_error_m": math.hypot(truth.x - start.x, truth.y - start.y),
        "sim_time_s": sim.utime * 1e-6,
        "wall_s": time.perf_counter() - t0,
        "distance_m": driven.distance_m,
        "state": getattr(status, "state", None),
        "reason": getattr(status, "reason", None),
        "plans": getattr(status, "plans", None),
        "slam_pose_error_m": (None if stack.pose is None else
                              math.hypot(stack.pose.x - truth.x, stack.pose.y - truth.y)),
        "events": [e[2] for e in events if e[1] != "info"][:10],
    }
