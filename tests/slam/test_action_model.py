"""The odometry action model (eqs. 8–11)."""

import numpy as np
from hypothesis import assume, given, strategies as st

from mbot_lab.geometry import relative_poses, wrap_angle
from mbot_lab.slam.action_model import ActionParams, motion_deltas, robot_moved, sample_action

NOISELESS = ActionParams(k1=0.0, k2=0.0, min_rotation_std=0.0, min_translation_std=0.0)
poses = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-np.pi, np.pi))


@given(poses, poses, poses)
def test_noiseless_motion_moves_each_particle_by_the_odometry_delta_in_its_own_frame(p0, p1, particle):
    # Below the thresholds the model deliberately does nothing (it moves only when the robot moved).
    assume(np.hypot(p1[0] - p0[0], p1[1] - p0[1]) > 1e-3)
    rng = np.random.default_rng(0)
    out = sample_action(np.array([particle]), p0, p1, rng, NOISELESS)[0]
    expected = relative_poses(p1, p0)[0]         # the odometry delta in p0's frame
    got = relative_poses(out, particle)[0]
    assert np.allclose(got[:2], expected[:2], atol=1e-6)
    assert abs(wrap_angle(got[2] - expected[2])) < 1e-6


def test_a_turn_in_place_turns_every_particle_in_place():
    particles = np.array([[1.0, 2.0, 0.3], [-1.0, 0.5, -2.0]])
    out = sample_action(particles, (0.2, 0.1, 0.0), (0.2, 0.1, 0.5), np.random.default_rng(0), NOISELESS)
    np.testing.assert_allclose(out[:, :2], particles[:, :2], atol=1e-12)
    np.testing.assert_allclose(wrap_angle(out[:, 2] - particles[:, 2]), 0.5, atol=1e-12)


def test_no_motion_means_no_noise():
    rng = np.random.default_rng(1)
    particles = rng.normal(size=(100, 3))
    out = sample_action(particles, (1, 2, 0.3), (1, 2, 0.3), rng, ActionParams())
    assert np.array_equal(out, particles) and out is not particles
    assert not robot_moved((1, 2, 0.3), (1, 2, 0.3))


def test_driving_backwards_is_a_negative_translation():
    alpha, ds, rot2 = motion_deltas((0, 0, 0), (-0.5, 0, 0))
    assert ds == -0.5 and abs(alpha) < 1e-12 and abs(rot2) < 1e-12


def test_noise_grows_with_the_motion_and_is_seeded():
    particles = np.zeros((20000, 3))
    a = sample_action(particles, (0, 0, 0), (1.0, 0, 0), np.random.default_rng(5), ActionParams(k1=0.05, k2=0.1))
    b = sample_action(particles, (0, 0, 0), (1.0, 0, 0), np.random.default_rng(5), ActionParams(k1=0.05, k2=0.1))
    assert np.array_equal(a, b)
    assert abs(a[:, 0].mean() - 1.0) < 0.01
    assert 0.09 < a[:, 0].std() < 0.11                  # k2 · Δs = 0.1 m
    short = sample_action(particles, (0, 0, 0), (0.1, 0, 0), np.random.default_rng(5), ActionParams(k1=0.05, k2=0.1))
    assert short[:, 0].std() < 0.2 * a[:, 0].std()
