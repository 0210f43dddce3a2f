"""Odometry (eqs. 1–7): properties with hypothesis, and a golden run on the W18 drive-square log."""

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from mbot_lab.config import preset
from mbot_lab.geometry import wrap_angle
from mbot_lab.logs.codec import decode
from mbot_lab.logs.eventlog import read_events
from mbot_lab.messages import Encoders
from mbot_lab.odometry.odometry import Odometry, odometry_step, wheel_distances
from mbot_lab.paths import DRIVE_SQUARE_LOG

B = 0.1557
distances = st.floats(-0.5, 0.5, allow_nan=False)
poses = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-math.pi, math.pi))


@given(poses, distances)
def test_equal_arcs_drive_straight_without_turning(pose, ds):
    out = odometry_step(pose, ds, ds, B)
    assert out[2] == pytest.approx(wrap_angle(pose[2]), abs=1e-12)
    assert out[0] - pose[0] == pytest.approx(ds * math.cos(pose[2]), abs=1e-12)
    assert out[1] - pose[1] == pytest.approx(ds * math.sin(pose[2]), abs=1e-12)


@given(poses, distances)
def test_opposite_arcs_rotate_in_place(pose, ds):
    out = odometry_step(pose, -ds, ds, B)
    assert out[:2] == pytest.approx(np.asarray(pose[:2]), abs=1e-12)
    assert wrap_angle(out[2] - pose[2] - 2 * ds / B) == pytest.approx(0.0, abs=1e-9)


def exact_arc(pose, ds_left, ds_right, b):
    """The exact end of a constant-curvature motion (the limit of infinitely many sub-steps)."""
    x, y, theta = pose
    dtheta, dd = (ds_right - ds_left) / b, (ds_right + ds_left) / 2
    if abs(dtheta) < 1e-9:
        return np.array([x + dd * math.cos(theta), y + dd * math.sin(theta), theta])
    r = dd / dtheta
    return np.array([x + r * (math.sin(theta + dtheta) - math.sin(theta)),
                     y - r * (math.cos(theta + dtheta) - math.cos(theta)), theta + dtheta])


@given(poses, st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_splitting_a_motion_converges(pose, ds_left, ds_right):
    """k equal sub-steps of one constant-curvature motion approach the exact arc as k grows."""
    def split(k):
        p = np.asarray(pose, float)
        for _ in range(k):
            p = odometry_step(p, ds_left / k, ds_right / k, B)
        return p
    exact = exact_arc(pose, ds_left, ds_right, B)
    errors = [np.abs(split(k)[:2] - exact[:2]).max() for k in (1, 8, 64)]
    assert errors[2] <= errors[1] + 1e-12 <= errors[0] + 2e-12
    assert errors[2] < 2e-5
    assert wrap_angle(split(64)[2] - exact[2]) == pytest.approx(0.0, abs=1e-9)


@given(poses, distances, distances)
def test_mirroring_left_and_right_mirrors_the_pose(pose, ds_left, ds_right):
    x, y, theta = pose
    out = odometry_step((x, y, theta), ds_left, ds_right, B)
    mirrored = odometry_step((x, -y, -theta), ds_right, ds_left, B)
    assert mirrored[0] == pytest.approx(out[0], abs=1e-9)
    assert mirrored[1] == pytest.approx(-out[1], abs=1e-9)
    assert wrap_angle(mirrored[2] + out[2]) == pytest.approx(0.0, abs=1e-9)


def test_wheel_distances_use_radius_ticks_and_polarity():
    robot = preset("report")
    left, right = wheel_distances(1560, 1560, robot)          # one wheel turn: 20 CPR × 78
    assert left == pytest.approx(2 * math.pi * 0.04185)
    assert right == pytest.approx(2 * math.pi * 0.041925)
    flipped = robot.replace(encoder_polarity_right=-1)
    assert wheel_distances(0, -1560, flipped)[1] == pytest.approx(right)
    arrays = wheel_distances(np.array([0, 1560]), np.array([1560, 0]), robot)
    assert arrays[0].shape == (2,) and arrays[0][1] == pytest.approx(left)


def test_odometry_integrates_tick_totals_from_the_first_message():
    robot = preset("mbot-classic")
    odo = Odometry(robot)
    ticks_per_m = robot.ticks_per_meter()
    first = odo.update(Encoders(0, 1000, 1000, 1000, 1000))       # only the reference
    assert first.x == 0.0 and first.utime == 0
    pose = odo.update(Encoders(40_000, 1000 + int(ticks_per_m), 1000 + int(ticks_per_m), 0, 0))
    assert pose.x == pytest.approx(1.0, abs=1e-3) and pose.utime == 40_000
    odo.reset()
    assert odo.pose.x == 0.0


def _log_channels():
    encoders, odometry = [], {}
    for event in read_events(DRIVE_SQUARE_LOG):
        if event.channel == "MBOT_ENCODERS":
            encoders.append(decode(event.channel, event.data))
        elif event.channel == "ODOMETRY":
            message = decode(event.channel, event.data)
            odometry[message.utime] = message
    return encoders, odometry


def test_golden_w18_drive_square_log():
    """Our odometry on the log's MBOT_ENCODERS against the log's own ODOMETRY, by utime.

    Distances agree to float32 precision with the `botlab-w18` preset. The log's headings imply a
    wheelbase of 0.21 m in the staff code (0.15 m in the preset): with it, every pose matches to
    < 2 µm and < 2 µrad over the whole 24.8 s square.
    """
    encoders, logged = _log_channels()
    robot = preset("botlab-w18")
    matched = [e for e in encoders if e.utime in logged]
    assert len(matched) == len(encoders) == 620

    odo = Odometry(robot)
    ours = [odo.update(e) for e in matched]
    step_ours = np.hypot(np.diff([p.x for p in ours]), np.diff([p.y for p in ours]))
    theirs = [logged[e.utime] for e in matched]
    step_theirs = np.hypot(np.diff([p.x for p in theirs]), np.diff([p.y for p in theirs]))
    assert step_ours.sum() > 4.0                                   # the robot drove the square
    assert np.abs(step_ours - step_theirs).max() < 1e-6

    odo = Odometry(robot.replace(wheelbase=0.21))
    ours = [odo.update(e) for e in matched]
    position = max(p.distance_to(q) for p, q in zip(ours, theirs))
    heading = max(abs(wrap_angle(p.theta - q.theta)) for p, q in zip(ours, theirs))
    assert position < 2e-6
    assert heading < 2e-6
