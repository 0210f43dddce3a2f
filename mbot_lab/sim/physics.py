"""The pymunk world: static wall boxes and the MBot as a dynamic disc driven by its wheels.

Every fixed step Δt the wheels' ground speeds v_L, v_R set the body's velocity in its own frame

    v = (v_L + v_R)/2 along the heading,    ω = (v_R − v_L)/b_true

and pymunk integrates and resolves contacts with the walls. Against a wall the contact cancels the
motion into it, so the body stops while the wheels (and the encoders, which count wheel rotation,
not body motion) keep turning — as on the real robot. pymunk moves the bodies before it resolves
contacts, so a body driven into a wall overlaps it by about v·Δt each step; the collision bias is
set to remove 90 % of an overlap per step (pymunk's default removes ~3 % per 5 ms step, which
would let the robot sink ~5 cm into a wall), keeping the overlap at a few millimetres.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from mbot_lab.geometry import Pose2D
from mbot_lab.sim.worlds import World

__all__ = ["Physics", "ROBOT_CATEGORY"]

ROBOT_CATEGORY = 0b10
WALL_CATEGORY = 0b01


class Physics:
    """The pymunk space of one world with one robot.

    Args:
        world: the walls.
        start: the robot's initial pose.
        robot_radius: [m] of the robot's disc.
        mass: [kg].
        dt: [s] the fixed step (sets how fast overlaps with walls are resolved).
    """

    def __init__(self, world: World, start: Pose2D, robot_radius: float = 0.1, mass: float = 1.5,
                 dt: float = 0.005):
        self.space = pymunk.Space()
        self.space.iterations = 10
        self.space.collision_slop = 0.0005                 # [m] allowed overlap
        self.space.collision_bias = 0.1 ** (1.0 / dt)      # overlap left after 1 s: 10 % per step
        static = self.space.static_body
        for x0, y0, x1, y1 in world.rectangles():
            shape = pymunk.Poly(static, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
            shape.friction = 0.3
            shape.filter = pymunk.ShapeFilter(categories=WALL_CATEGORY)
            self.space.add(shape)
        self.body = pymunk.Body(mass, pymunk.moment_for_circle(mass, 0.0, robot_radius))
        self.body.position = (start.x, start.y)
        self.body.angle = start.theta
        self.shape = pymunk.Circle(self.body, robot_radius)
        self.shape.friction = 0.3
        self.shape.filter = pymunk.ShapeFilter(categories=ROBOT_CATEGORY)
        self.space.add(self.body, self.shape)
        self.ray_filter = pymunk.ShapeFilter(mask=pymunk.ShapeFilter.ALL_MASKS() ^ ROBOT_CATEGORY)
        """Segment queries with this filter see the walls and never the robot's own disc."""
        self._info = _FAST[0].new("cpSegmentQueryInfo *") if _FAST is not None else None

    def step(self, v: float, w: float, dt: float) -> None:
        """Drive the body at forward speed v [m/s] and turn rate w [rad/s] for dt [s]."""
        body = self.body
        angle = body.angle
        body.velocity = (v * math.cos(angle), v * math.sin(angle))
        body.angular_velocity = w
        self.space.step(dt)

    @property
    def pose(self) -> tuple[float, float, float]:
        """(x, y, θ) with θ unwrapped (continuous), for interpolation."""
        x, y = self.body.position
        return x, y, self.body.angle

    @property
    def twist(self) -> tuple[float, float]:
        """(forward speed [m/s], turn rate [rad/s]) of the body after the last step."""
        vx, vy = self.body.velocity
        angle = self.body.angle
        return vx * math.cos(angle) + vy * math.sin(angle), self.body.angular_velocity

    def teleport(self, pose: Pose2D) -> None:
        self.body.position = (pose.x, pose.y)
        self.body.angle = pose.theta
        self.body.velocity = (0.0, 0.0)
        self.body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(self.body)

    def cast(self, origins: np.ndarray, directions: np.ndarray, max_range: float) -> np.ndarray:
        """Distance [m] to the first wall along each ray, np.inf where none within max_range.

        origins: (N, 2) [m]; directions: (N,) [rad] in the world frame. One pymunk segment query
        per ray (`Space.segment_query_first` semantics, the robot's disc filtered out); the loop
        calls Chipmunk's cpSpaceSegmentQueryFirst directly with one reused result buffer, which
        is 2–3× cheaper than the Python wrapper's per-call objects. `cast_public` is the same
        through pymunk's public API (and the fallback if pymunk's internals change).
        """
        if _FAST is None:
            return self.cast_public(origins, directions, max_range)
        ffi, lib = _FAST
        ends = origins + max_range * np.stack([np.cos(directions), np.sin(directions)], axis=1)
        space, flt, info, null = self.space._space, self.ray_filter, self._info, ffi.NULL
        query = lib.cpSpaceSegmentQueryFirst
        out = np.full(len(origins), np.inf)
        for i, (start, end) in enumerate(zip(origins.tolist(), ends.tolist())):
            if query(space, start, end, 0.0, flt, info) != null:
                out[i] = info.alpha * max_range
        return out

    def cast_public(self, origins: np.ndarray, directions: np.ndarray, max_range: float) -> np.ndarray:
        """`cast` through pymunk's public `Space.segment_query_first`."""
        ends = origins + max_range * np.stack([np.cos(directions), np.sin(directions)], axis=1)
        query = self.space.segment_query_first
        flt = self.ray_filter
        out = np.full(len(origins), np.inf)
        for i, (start, end) in enumerate(zip(origins.tolist(), ends.tolist())):
            hit = query(start, end, 0.0, flt)
            if hit is not None:
                out[i] = hit.alpha * max_range
        return out


def _fast_query():
    """pymunk's cffi handles for cpSpaceSegmentQueryFirst, or None if this pymunk lacks them."""
    try:
        from pymunk._chipmunk_cffi import ffi, lib

        lib.cpSpaceSegmentQueryFirst  # noqa: B018 (probe)
        return ffi, lib
    except (ImportError, AttributeError):
        return None


_FAST = _fast_query()
