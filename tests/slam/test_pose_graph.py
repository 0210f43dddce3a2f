"""The pose graph closed over a building log's key frames: its errors and solver, and what it does
to a filter trajectory — nothing where the filter held, and a snap taken out where it did not."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mbot_lab.geometry import Pose2D, relative_poses, wrap_angle
from mbot_lab.metrics import align_se2
from mbot_lab.slam.pose_graph import Edges, GraphParams, close_loops, edge_errors, optimize

poses_st = st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-3.1, 3.1)),
                    min_size=2, max_size=8).map(np.array)


@settings(max_examples=50, deadline=None)
@given(poses=poses_st, motion=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-3.1, 3.1)))
def test_an_edge_measured_at_the_poses_has_no_error_and_errors_do_not_see_a_rigid_motion(poses, motion):
    k = len(poses)
    i, j = np.arange(k - 1), np.arange(1, k)
    edges = Edges.between(i, j, relative_poses(poses[j], poses[i]), (0.05, 0.02))
    np.testing.assert_allclose(edge_errors(poses, edges), 0.0, atol=1e-9)
    off = Edges(i, j, edges.z + (0.1, -0.05, 0.02), edges.sigma)
    moved = np.array([Pose2D.from_array(motion).compose(Pose2D.from_array(p)).as_array() for p in poses])
    a, b = edge_errors(poses, off), edge_errors(moved, off)
    np.testing.assert_allclose(a, b, atol=1e-8)
    assert np.abs(a).max() > 0.01


def _square_walk(k: int = 40) -> np.ndarray:
    """Poses around a 4 m square, a quarter turn at each corner."""
    poses, pose = [], Pose2D(0.0, 0.0, 0.0)
    for n in range(k):
        poses.append(pose.as_array())
        turn = np.pi / 2 if n % 10 == 9 else 0.0
        pose = pose.compose(Pose2D(0.4, 0.0, turn))
    return np.array(poses)


def test_gauss_newton_finds_the_poses_that_chain_and_loop_edges_measure():
    truth = _square_walk()
    edges = Edges.steps(truth, (0.05, 0.02)) + Edges.between([0, 5], [39, 35], [
        relative_poses(truth[39], truth[0])[0], relative_poses(truth[35], truth[5])[0]], (0.05, 0.02))
    rng = np.random.default_rng(3)
    start = truth + rng.normal(0.0, [0.2, 0.2, 0.05], truth.shape)
    start[0] = truth[0]
    for robust in (True, False):
        found = optimize(start, edges, robust=robust)
        np.testing.assert_allclose(found[:, :2], truth[:, :2], atol=1e-6)
        np.testing.assert_allclose(wrap_angle(found[:, 2] - truth[:, 2]), 0.0, atol=1e-6)


# -- a corridor ring around a block, seen by a lidar ------------------------------------------------

def _segments(corners, step=0.02):
    return [np.linspace(a, b, max(2, int(np.hypot(*np.subtract(b, a)) / step))) for a, b in zip(corners, corners[1:])]


def _world() -> np.ndarray:
    """Wall points of a ring corridor 1.6 m wide around a 5 × 3 m block, with notches (doors)
    so that a position along it can be told."""
    outer = [(-1.6, -1.6), (6.6, -1.6), (6.6, 4.6), (-1.6, 4.6), (-1.6, -1.6)]
    inner = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.3), (1.4, 0.3), (1.4, 0.0), (5.0, 0.0), (5.0, 1.2), (4.7, 1.2),
             (4.7, 1.6), (5.0, 1.6), (5.0, 3.0), (3.0, 3.0), (3.0, 2.7), (2.5, 2.7), (2.5, 3.0), (0.0, 3.0),
             (0.0, 2.0), (0.3, 2.0), (0.3, 1.5), (0.0, 1.5), (0.0, 0.0)]
    boxes = [[(2.0, -1.6), (2.0, -1.2), (2.6, -1.2), (2.6, -1.6)], [(6.6, 2.0), (6.2, 2.0), (6.2, 2.8), (6.6, 2.8)],
             [(-1.6, 3.0), (-1.2, 3.0), (-1.2, 3.8), (-1.6, 3.8)]]
    return np.concatenate(_segments(outer) + _segments(inner) + [p for b in boxes for p in _segments(b)])


def _scan(world: np.ndarray, pose: np.ndarray, beams: int = 180, max_range: float = 8.0) -> np.ndarray:
    """The endpoints in the robot frame of a lidar at `pose`: per beam, the nearest wall point."""
    local = relative_poses(np.column_stack((world, np.zeros(len(world)))), pose)[:, :2]
    r = np.hypot(local[:, 0], local[:, 1])
    bins = np.floor((np.arctan2(local[:, 1], local[:, 0]) + np.pi) / (2 * np.pi) * beams).astype(int) % beams
    keep = r < max_range
    order = np.lexsort((r[keep], bins[keep]))
    b, points = bins[keep][order], local[keep][order]
    first = np.r_[True, b[1:] != b[:-1]]
    return points[first]


def _ring_walk() -> np.ndarray:
    """Key frames every 0.4 m, one and a half times around the ring's centre line."""
    corners = [(-0.8, -0.8), (5.8, -0.8), (5.8, 3.8), (-0.8, 3.8), (-0.8, -0.8)]
    line = np.concatenate(_segments(corners, step=0.01))
    length = np.r_[0.0, np.cumsum(np.hypot(*np.diff(line, axis=0).T))]
    s = np.arange(0.0, 1.5 * length[-1], 0.4)
    idx = np.searchsorted(length, s % length[-1]).clip(1, len(line) - 1)
    xy = line[idx]
    ahead = line[(idx + 30) % len(line)]
    theta = np.arctan2(ahead[:, 1] - xy[:, 1], ahead[:, 0] - xy[:, 0])
    return np.column_stack((xy, theta))


@pytest.fixture(scope="module")
def ring():
    world = _world()
    truth = _ring_walk()
    scans = [_scan(world, p) for p in truth]
    rng = np.random.default_rng(0)
    # the odometry: the true steps with a few cm and a degree or two of error each
    steps = relative_poses(truth[1:], truth[:-1]) + rng.normal(0.0, [0.03, 0.01, 0.02], (len(truth) - 1, 3))
    odometry = [truth[0]]
    for step in steps:
        odometry.append(Pose2D.from_array(odometry[-1]).compose(Pose2D.from_array(step)).as_array())
    return truth, np.array(odometry), scans


def test_a_filter_trajectory_that_held_comes_back_unchanged(ring):
    truth, odometry, scans = ring
    closed = close_loops(truth, odometry, scans)
    assert len(closed.loops) > 5 and closed.replaced_steps == 0
    np.testing.assert_allclose(closed.poses, truth, atol=1e-6)


def test_a_snap_is_taken_out_and_its_correction_spread_over_the_steps_before_it(ring):
    truth, odometry, scans = ring
    # the filter drifts 0.5 m along the corridor over 12 key frames, then snaps back onto the map
    estimates = truth.copy()
    start, snap = 58, 70
    drift = np.linspace(0.0, 0.5, snap - start + 1)[:, None] * np.array([np.cos(truth[start, 2]),
                                                                           np.sin(truth[start, 2])])
    estimates[start:snap + 1, :2] += drift
    estimates[snap, :2] = truth[snap, :2]
    closed = close_loops(estimates, odometry, scans)
    def aligned_errors(poses):
        rotation, translation, _ = align_se2(poses, truth)
        return np.hypot(*(poses[:, :2] @ rotation.T + translation - truth[:, :2]).T)

    before, after = aligned_errors(estimates), aligned_errors(closed.poses)
    assert closed.replaced_steps >= 1

    def step_errors(poses):
        return np.hypot(*(relative_poses(poses[1:], poses[:-1]) - relative_poses(truth[1:], truth[:-1]))[:, :2].T)

    # the snap's step is the chain's now: no step is more than a few cm off the true one
    assert step_errors(estimates)[snap - 1] > 0.4 and step_errors(closed.poses).max() < 0.1
    # the 0.46 m the filter corrected in one step is shared by the steps of the loop around it
    # (0.42 m → 0.16 m at worst, after the best alignment)
    assert after.max() < 0.5 * before.max()
    assert np.sqrt((after ** 2).mean()) < 0.8 * np.sqrt((before ** 2).mean())


def test_fewer_than_two_key_frames_are_their_own_graph():
    closed = close_loops(np.zeros((1, 3)), np.zeros((1, 3)), [np.zeros((0, 2))], GraphParams())
    assert closed.poses.shape == (1, 3) and len(closed.loops) == 0
