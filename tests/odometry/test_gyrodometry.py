"""Gyrodometry (Algorithm 1): properties, and the fusion switching to the gyro on a slip."""

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from mbot_lab.config import preset
from mbot_lab.geometry import wrap_angle
from mbot_lab.messages import Encoders, Imu
from mbot_lab.odometry.gyrodometry import Gyrodometry, fuse_heading, gyrodometry_step
from mbot_lab.odometry.odometry import odometry_step

B = 0.1557
T = 0.005


def exact_arc(pose, ds_left, ds_right, b):
    """The exact end of a constant-curvature motion (the limit of infinitely many sub-steps)."""
    x, y, theta = pose
    dtheta, dd = (ds_right - ds_left) / b, (ds_right + ds_left) / 2
    if abs(dtheta) < 1e-9:
        return np.array([x + dd * math.cos(theta), y + dd * math.sin(theta), theta])
    r = dd / dtheta
    return np.array([x + r * (math.sin(theta + dtheta) - math.sin(theta)),
                     y - r * (math.cos(theta + dtheta) - math.cos(theta)), theta + dtheta])

distances = st.floats(-0.3, 0.3, allow_nan=False)
poses = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-math.pi, math.pi))
small = st.floats(-T * 0.9, T * 0.9)


@given(poses, distances, small)
def test_equal_ticks_and_a_quiet_gyro_drive_straight(pose, ds, gyro):
    out = gyrodometry_step(pose, ds, ds, gyro, B, T)
    assert out[2] == pytest.approx(wrap_angle(pose[2]), abs=1e-12)
    assert math.hypot(out[0] - pose[0], out[1] - pose[1]) == pytest.approx(abs(ds), abs=1e-12)


@given(poses, distances, small)
def test_opposite_ticks_rotate_in_place(pose, ds, gyro_error):
    turn = 2 * ds / B
    out = gyrodometry_step(pose, -ds, ds, turn + gyro_error, B, T)
    assert out[:2] == pytest.approx(np.asarray(pose[:2]), abs=1e-12)
    assert wrap_angle(out[2] - pose[2] - turn) == pytest.approx(0.0, abs=1e-9)


@given(poses, distances, distances, small)
def test_agreeing_gyro_gives_plain_odometry(pose, ds_left, ds_right, gyro_error):
    gyro = (ds_right - ds_left) / B + gyro_error
    assert gyrodometry_step(pose, ds_left, ds_right, gyro, B, T) == \
        pytest.approx(odometry_step(pose, ds_left, ds_right, B), abs=1e-12)


@given(st.floats(-1, 1), st.floats(-1, 1))
def test_fusion_takes_the_gyro_only_beyond_the_threshold(odo, gyro):
    fused = fuse_heading(odo, gyro, T)
    assert fused == (gyro if abs(gyro - odo) > T else odo)


@given(poses, st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.5, 0.5))
def test_splitting_a_slipping_motion_converges(pose, ds_left, ds_right, gyro):
    def split(k):
        p = np.asarray(pose, float)
        for _ in range(k):
            p = gyrodometry_step(p, ds_left / k, ds_right / k, gyro / k, B, threshold=0.0)
        return p
    # With the gyro in charge the heading follows it; the limit is the arc of curvature gyro/Δd.
    dd = (ds_left + ds_right) / 2
    exact = exact_arc(pose, dd - gyro * B / 2, dd + gyro * B / 2, B)
    coarse, fine = split(8), split(64)
    assert np.abs(fine[:2] - exact[:2]).max() <= np.abs(coarse[:2] - exact[:2]).max() + 1e-12
    assert np.abs(fine[:2] - exact[:2]).max() < 2e-5
    assert wrap_angle(fine[2] - exact[2]) == pytest.approx(0.0, abs=1e-9)


@given(poses, distances, distances, st.floats(-0.5, 0.5))
def test_mirror_symmetry(pose, ds_left, ds_right, gyro):
    x, y, theta = pose
    out = gyrodometry_step((x, y, theta), ds_left, ds_right, gyro, B, T)
    mirrored = gyrodometry_step((x, -y, -theta), ds_right, ds_left, -gyro, B, T)
    assert mirrored[0] == pytest.approx(out[0], abs=1e-9)
    assert mirrored[1] == pytest.approx(-out[1], abs=1e-9)
    assert wrap_angle(mirrored[2] + out[2]) == pytest.approx(0.0, abs=1e-9)


def test_a_slipping_wheel_is_overruled_by_the_gyro():
    """The right wheel spins 2 cm on the spot (slip): the encoders say turn, the gyro says no."""
    robot = preset("mbot-classic")
    ticks = int(0.02 * robot.ticks_per_meter())
    gyro = Gyrodometry(robot)
    gyro.update(Encoders(0, 0, 0, 0, 0))
    for k, utime in enumerate((0, 20_000, 40_000)):
        gyro.add_imu(Imu(utime, np.zeros(3), np.zeros(3)))
    pose = gyro.update(Encoders(40_000, 0, ticks, 0, ticks))
    assert gyro.gyro_used == 1
    assert pose.theta == pytest.approx(0.0, abs=1e-12)
    assert pose.x == pytest.approx(0.01, abs=1e-4)
