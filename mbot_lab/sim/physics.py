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

__all__ = ["Physics", "ROBOT_CATEGORY", "cast_boxes"]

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
        self.boxes = world.rectangles()
        """The walls, (K, 4) [x0, y0, x1, y1]: pymunk's static shapes and the lidar's targets."""
        for x0, y0, x1, y1 in self.boxes:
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
        self._read_pose()
        self.ray_filter = pymunk.ShapeFilter(mask=pymunk.ShapeFilter.ALL_MASKS() ^ ROBOT_CATEGORY)
        """Segment queries with this filter see the walls and never the robot's own disc."""

    def step(self, v: float, w: float, dt: float) -> None:
        """Drive the body at forward speed v [m/s] and turn rate w [rad/s] for dt [s]."""
        body = self.body
        angle = self._pose[2]
        body.velocity = (v * math.cos(angle), v * math.sin(angle))
        body.angular_velocity = w
        self.space.step(dt)
        self._read_pose()

    @property
    def pose(self) -> tuple[float, float, float]:
        """(x, y, θ) with θ unwrapped (continuous), for interpolation."""
        return self._pose

    def _read_pose(self) -> None:
        # the body moves only in `step` and `teleport`: read it there, once (the simulator reads
        # the pose at every step for the lidar's history and at 100 Hz for the true pose)
        x, y = self.body.position
        self._pose = (x, y, self.body.angle)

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
        self._read_pose()

    def cast(self, origins: np.ndarray, directions: np.ndarray, max_range: float) -> np.ndarray:
        """Distance [m] to the first wall along each ray, np.inf where none within max_range.

        origins: (N, 2) [m]; directions: (N,) [rad] in the world frame. The walls are the
        world's axis-aligned boxes, so each ray meets each box by the slab test
        (`cast_boxes`), vectorised over rays and boxes; `cast_public` is the same through
        pymunk's `Space.segment_query_first`, the plain version it is proven equal to.
        """
        return cast_boxes(self.boxes, origins, directions, max_range)

    def cast_public(self, origins: np.ndarray, directions: np.ndarray, max_range: float) -> np.ndarray:
        """`cast` through pymunk's public `Space.segment_query_first` (the robot's disc filtered out)."""
        ends = origins + max_range * np.stack([np.cos(directions), np.sin(directions)], axis=1)
        query = self.space.segment_query_first
        flt = self.ray_filter
        out = np.full(len(origins), np.inf)
        for i, (start, end) in enumerate(zip(origins.tolist(), ends.tolist())):
            hit = query(start, end, 0.0, flt)
            if hit is not None:
                out[i] = hit.alpha * max_range
        return out


NEAREST_BOXES = 16   # boxes in the first batch of `cast_boxes`; each further batch is twice as large


def cast_boxes(boxes: np.ndarray, origins: np.ndarray, directions: np.ndarray,
               max_range: float) -> np.ndarray:
    """Distance [m] along each ray o + t·(cos φ, sin φ) to the first box it enters, np.inf if none
    within max_range; a ray that starts inside a box meets it at 0 (as pymunk's query).

    Slab test: per axis the ray is between the box's planes for t ∈ [t₀ˣ, t₁ˣ] (t = (x_b − o_x)/cos φ),
    it is inside the box for t ∈ [max(t₀ˣ, t₀ʸ), min(t₁ˣ, t₁ʸ)], and meets it at the lower end of
    that interval's part with t ≥ 0. Boxes are tested nearest first, in batches: a ray whose hit is nearer than every
    box left (less the origins' spread, a lidar's revolution moves them a few centimetres) is done,
    so a scan costs about the boxes around the robot, not the world's.

    boxes: (K, 4) [x0, y0, x1, y1]; origins: (N, 2); directions: (N,) [rad].
    """
    best = np.full(len(origins), np.inf)
    if not len(boxes) or not len(origins):
        return best
    centre = origins.mean(axis=0)
    spread = float(np.sqrt(((origins - centre) ** 2).sum(axis=1).max()))
    gap = np.maximum(np.maximum(boxes[:, :2] - centre, centre - boxes[:, 2:]), 0.0)
    near = np.hypot(gap[:, 0], gap[:, 1])
    order = np.argsort(near, kind="stable")
    order = order[near[order] <= max_range + spread]
    boxes, near = boxes[order], near[order]
    with np.errstate(divide="ignore"):
        inv_cos, inv_sin = 1.0 / np.cos(directions), 1.0 / np.sin(directions)
    rays = np.arange(len(origins))
    start, size = 0, NEAREST_BOXES
    while start < len(boxes) and rays.size:
        batch = boxes[start:start + size]
        x, y = origins[rays, 0, None], origins[rays, 1, None]
        cx, cy = inv_cos[rays, None], inv_sin[rays, None]
        with np.errstate(invalid="ignore"):    # 0·∞ for a ray along a box's face: not a hit
            tx0, tx1 = (batch[:, 0] - x) * cx, (batch[:, 2] - x) * cx
            ty0, ty1 = (batch[:, 1] - y) * cy, (batch[:, 3] - y) * cy
            enter = np.maximum(np.maximum(np.minimum(tx0, tx1), np.minimum(ty0, ty1)), 0.0)
            leave = np.minimum(np.maximum(tx0, tx1), np.maximum(ty0, ty1))
            hit = (enter <= leave) & (enter <= max_range)
        best[rays] = np.minimum(best[rays], np.where(hit, enter, np.inf).min(axis=1))
        start, size = start + len(batch), 2 * size
        if start < len(boxes):
            rays = rays[best[rays] > near[start] - spread]
    return best
