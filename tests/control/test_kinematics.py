"""Differential-drive kinematics: the wheels' travel from encoder ticks, and the wheel speeds."""

import numpy as np
from hypothesis import given, settings, strategies as st

from mbot_lab.config import PRESETS, RobotConfig
from mbot_lab.control.kinematics import body_velocity, measured_wheel_speeds, wheel_speeds, wheel_travel
from mbot_lab.messages import Encoders
from mbot_lab.odometry.odometry import wheel_distances

ticks = st.integers(-2**31, 2**31 - 1)
robots = st.one_of(
    st.sampled_from(sorted(PRESETS.values(), key=lambda r: r.name)),
    st.builds(RobotConfig, wheel_radius_left=st.floats(0.01, 0.2), wheel_radius_right=st.floats(0.01, 0.2),
              encoder_cpr=st.integers(1, 4096), gear_ratio=st.floats(1.0, 300.0),
              encoder_polarity_left=st.sampled_from([-1, 1]), encoder_polarity_right=st.sampled_from([-1, 1])))


@settings(deadline=None)
@given(robots, ticks, ticks)
def test_wheel_travel_is_the_reference_odometrys_wheel_distances(robot, left, right):
    # the simulated Pico's wheel loop used the odometry component's conversion: bit for bit the same
    assert wheel_travel(left, right, robot) == wheel_distances(left, right, robot)


@settings(deadline=None)
@given(robots, st.lists(st.tuples(ticks, ticks), min_size=1, max_size=20))
def test_wheel_travel_of_arrays_is_elementwise(robot, pairs):
    left, right = np.array(pairs).T
    got = wheel_travel(left, right, robot)
    want = wheel_distances(left, right, robot)
    assert all(isinstance(g, np.ndarray) for g in got)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    assert got[0].tolist() == [wheel_travel(a, b, robot)[0] for a, b in pairs]


def test_one_wheel_revolution_is_its_circumference_forward_whatever_the_polarity():
    robot = PRESETS["report"].replace(encoder_polarity_right=-1)
    left, right = wheel_travel(robot.ticks_per_wheel_rev, -robot.ticks_per_wheel_rev, robot)
    assert np.isclose(left, 2 * np.pi * robot.wheel_radius_left, rtol=1e-15)
    assert np.isclose(right, 2 * np.pi * robot.wheel_radius_right, rtol=1e-15)


def test_measured_wheel_speeds_are_the_travel_over_the_time_between_messages():
    robot = PRESETS["mbot-classic"]
    prev, enc = Encoders(1_000_000, 0, 0, 0, 0), Encoders(1_040_000, 100, -50, 100, -50)
    left, right = measured_wheel_speeds(prev, enc, robot)
    travel = wheel_travel(100, -50, robot)
    assert (left, right) == (travel[0] / 0.04, travel[1] / 0.04)
    assert measured_wheel_speeds(enc, enc, robot) is None


@given(st.floats(-1, 1), st.floats(-5, 5), st.floats(0.05, 0.5))
def test_body_velocity_inverts_wheel_speeds(v, w, b):
    back = body_velocity(*wheel_speeds(v, w, b), b)
    assert np.allclose(back, (v, w), atol=1e-12)
