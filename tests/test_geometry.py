"""Angles and poses."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mbot_lab.geometry import Pose2D, wrap_angle

angles = st.floats(-100, 100, allow_nan=False)


@given(angles)
def test_wrap_angle_lands_in_the_half_open_interval(theta):
    wrapped = wrap_angle(theta)
    assert -math.pi < wrapped <= math.pi
    assert math.isclose(math.cos(wrapped), math.cos(theta), abs_tol=1e-9)
    assert math.isclose(math.sin(wrapped), math.sin(theta), abs_tol=1e-9)


def test_wrap_angle_keeps_pi_and_maps_minus_pi_to_pi():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    np.testing.assert_allclose(wrap_angle(np.array([0.0, 3 * math.pi, -0.5])), [0.0, math.pi, -0.5])


@given(angles, st.floats(-5, 5), st.floats(-5, 5))
def test_compose_moves_in_the_pose_frame(theta, dx, dy):
    pose = Pose2D(1.0, 2.0, theta)
    moved = pose.compose(Pose2D(dx, dy, 0.0))
    assert math.isclose(moved.distance_to(pose), math.hypot(dx, dy), abs_tol=1e-9)
    forward = pose.compose(Pose2D(1.0, 0.0, 0.0))
    heading = math.atan2(forward.y - pose.y, forward.x - pose.x)
    assert abs(wrap_angle(heading - theta)) < 1e-6


@given(angles, angles, st.floats(-5, 5), st.floats(-5, 5))
def test_relative_to_inverts_compose(theta, turn, dx, dy):
    origin = Pose2D(1.0, -2.0, wrap_angle(theta))
    delta = Pose2D(dx, dy, wrap_angle(turn))
    recovered = origin.compose(delta).relative_to(origin)
    assert math.isclose(recovered.x, dx, abs_tol=1e-9) and math.isclose(recovered.y, dy, abs_tol=1e-9)
    assert abs(wrap_angle(recovered.theta - delta.theta)) < 1e-9


def test_relative_to_sees_a_pose_ahead_on_the_origins_x_axis():
    origin = Pose2D(1.0, 1.0, math.pi / 2)
    ahead = Pose2D(1.0, 3.0, -math.pi)
    seen = ahead.relative_to(origin)
    assert (round(seen.x, 12), round(seen.y, 12)) == (2.0, 0.0)
    assert seen.theta == -1.5 * math.pi and wrap_angle(seen.theta) == math.pi / 2   # unwrapped


def test_wrap_angle_of_a_scalar_is_the_array_version_number_for_number():
    rng = np.random.default_rng(4)
    thetas = np.concatenate([rng.normal(0.0, 20.0, 2000),
                             [np.pi, -np.pi, 0.0, -0.0, 3 * np.pi, -3 * np.pi, 2 * np.pi, 1e-300]])
    from_array = wrap_angle(thetas)
    from_scalars = np.array([wrap_angle(float(t)) for t in thetas])
    assert np.array_equal(from_scalars, from_array)
    assert np.array_equal(np.signbit(from_scalars), np.signbit(from_array))
    assert wrap_angle(3) == wrap_angle(np.array(3.0)) and isinstance(wrap_angle(3), float)


@given(st.floats(-50, 50), st.floats(-50, 50), angles, st.floats(-50, 50), st.floats(-50, 50), angles)
def test_relative_to_is_relative_poses_bit_for_bit(x, y, theta, x0, y0, theta0):
    # the simulator's closed loop turns a last bit into a different run: the scalar path and the
    # array path must give the same numbers
    from mbot_lab.geometry import relative_poses

    seen = Pose2D(x, y, theta).relative_to(Pose2D(x0, y0, theta0))
    rows = relative_poses(np.array([x, y, theta]), np.array([x0, y0, theta0]))[0]
    assert (seen.x, seen.y, seen.theta) == tuple(rows.tolist())
