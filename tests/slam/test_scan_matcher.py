"""The correlative scan matcher recovers a scan's pose on a map from a wrong guess, and its
proposal hands the particle filter the matched motion."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mbot_lab.occupancy_grid import OccupancyGrid
from mbot_lab.slam.scan_matcher import (MatcherParams, ScanMatcher, ScanMatchingProposal, match_scan,
                                        prior_std)
from mbot_lab.slam import sensor_model

TRUE_POSE = np.array([0.7, -0.4, 0.3])


def _walls() -> np.ndarray:
    """Points every 2 cm on an irregular room: an L-shaped outline and a pillar."""
    corners = [(-4, -3), (5, -3), (5, 1), (2, 1), (2, 4), (-4, 4), (-4, -3)]
    pts = [np.linspace(a, b, int(np.hypot(*np.subtract(b, a)) / 0.02)) for a, b in zip(corners, corners[1:])]
    pillar = [(-1, 0), (-0.5, 0), (-0.5, 0.6), (-1, 0.6), (-1, 0)]
    pts += [np.linspace(a, b, 30) for a, b in zip(pillar, pillar[1:])]
    return np.concatenate(pts)


@pytest.fixture(scope="module")
def room():
    grid = OccupancyGrid.empty(12.0, 12.0, 0.05)
    walls = _walls()
    cx, cy = grid.world_to_cell(walls[:, 0], walls[:, 1])
    grid.cells[cy, cx] = 100
    matcher = ScanMatcher()
    matcher.update(grid)
    # the scan: every 25th wall cell (its centre: where the map says the wall is), seen from the
    # true pose
    seen = np.column_stack(grid.cell_to_world(cx[::25], cy[::25])) - TRUE_POSE[:2]
    c, s = np.cos(TRUE_POSE[2]), np.sin(TRUE_POSE[2])
    local = seen @ np.array([[c, -s], [s, c]])
    return grid, matcher, local


@settings(max_examples=15)
@given(dx=st.floats(-0.3, 0.3), dy=st.floats(-0.3, 0.3), dth=st.floats(-0.3, 0.3))
def test_the_pose_is_recovered_from_a_guess_inside_the_window(room, dx, dy, dth):
    _, matcher, local = room
    match = matcher.match(local, TRUE_POSE + (dx, dy, dth))
    assert match.matched
    assert np.hypot(*(match.pose[:2] - TRUE_POSE[:2])) < 0.02
    assert abs(match.pose[2] - TRUE_POSE[2]) < 0.005


def test_the_covariance_is_small_on_a_sharp_match_and_positive(room):
    _, matcher, local = room
    match = matcher.match(local, TRUE_POSE + (0.1, 0.1, 0.05))
    eig = np.linalg.eigvalsh(match.covariance)
    assert (eig > 0).all() and np.sqrt(eig[:2]).max() < 0.05


def test_too_few_endpoints_return_the_guess_unmatched(room):
    _, matcher, local = room
    guess = TRUE_POSE + 0.2
    match = matcher.match(local[:5], guess)
    assert not match.matched
    np.testing.assert_array_equal(match.pose, guess)
    assert not match_scan(None, local, guess).matched


def test_the_proposal_hands_the_filter_the_matched_step(room):
    """Odometry says the robot stood still; the scan says it is at TRUE_POSE: the filter gets a
    step from the previous estimate to the match, expressed on its own (matched) chain."""
    grid, matcher, local = room
    proposal = ScanMatchingProposal(MatcherParams())
    previous = TRUE_POSE + (0.2, -0.1, 0.1)
    odometry = np.array([10.0, 5.0, -1.0])
    before, after = proposal.step(odometry, odometry, previous, local, matcher.field)
    np.testing.assert_array_equal(before, odometry)  # the chain starts at the odometry
    from mbot_lab.slam.action_model import motion_deltas

    # the chain moved by previous⁻¹ ⊕ match: the same motion, in the chain's frame
    c, s = np.cos(previous[2]), np.sin(previous[2])
    d = proposal.last.pose[:2] - previous[:2]
    expected = (c * d[0] + s * d[1], -s * d[0] + c * d[1])
    c, s = np.cos(before[2]), np.sin(before[2])
    d = after[:2] - before[:2]
    np.testing.assert_allclose((c * d[0] + s * d[1], -s * d[0] + c * d[1]), expected, atol=1e-9)
    assert abs(motion_deltas(before, after)[1]) > 0.15


def test_in_a_corridor_the_motion_prior_keeps_the_odometry_along_it_and_the_scan_across_it():
    """Two long parallel walls: the scan fixes y and θ but says nothing about x. Without a prior
    the match may slide anywhere along the corridor; with it, x stays at the guess."""
    grid = OccupancyGrid.empty(30.0, 10.0, 0.05)
    xs = np.arange(-14.0, 14.0, 0.02)
    walls = []
    for y in (-1.0, 1.0):
        cx, cy = grid.world_to_cell(xs, np.full_like(xs, y))
        grid.cells[cy, cx] = 100
        walls.append(grid.cell_to_world(cx[0], cy[0])[1])  # where the map says the wall is
    matcher = ScanMatcher(MatcherParams())
    matcher.update(grid)
    seen = np.arange(-3.0, 3.0, 0.1)
    local = np.concatenate([np.column_stack((seen, np.full_like(seen, y))) for y in walls])
    guess = np.array([0.17, 0.12, 0.04])       # the truth is (0, 0, 0): x is unobservable
    with_prior = matcher.match(local, guess, prior_std(MatcherParams(), (0.5, 0.0, 0.0)))
    assert abs(with_prior.pose[0] - guess[0]) < 0.01
    assert abs(with_prior.pose[1]) < 0.01 and abs(with_prior.pose[2]) < 0.005
    free = matcher.match(local, guess)
    assert abs(free.pose[1]) < 0.01 and abs(free.pose[0] - guess[0]) > 0.05


def test_the_prior_widens_with_the_odometry_step_and_can_be_switched_off():
    params = MatcherParams()
    still, driven, turned = (prior_std(params, step) for step in
                             ((0, 0, 0), (0.3, 0.4, 0), (0, 0, -1.0)))
    assert still == (params.prior_xy, params.prior_theta)
    assert driven[0] == pytest.approx(params.prior_xy + 0.5 * params.prior_xy_per_m)
    assert turned[1] == pytest.approx(params.prior_theta + params.prior_theta_per_rad)
    assert prior_std(MatcherParams(motion_prior=False), (1, 0, 0)) is None


def test_a_turn_across_pi_widens_the_prior_by_the_turn():
    # Pose2D.relative_to leaves the heading difference unwrapped: +150° to −178° is −328° there,
    # a turn of +32°; the prior must be the +32° turn's, not a 328° turn's (which is flat)
    from mbot_lab.geometry import Pose2D

    params = MatcherParams()
    before, after = Pose2D(0.0, 0.0, math.radians(150.0)), Pose2D(0.1, 0.0, math.radians(-178.0))
    step = after.relative_to(before)
    assert step.theta == pytest.approx(math.radians(-328.0))
    assert prior_std(params, (step.x, step.y, step.theta)) == pytest.approx(
        prior_std(params, (step.x, step.y, math.radians(32.0))))


@pytest.mark.parametrize("dth", [0.8, -1.4])
def test_a_turn_beyond_the_window_is_found_by_the_wider_search(room, dth):
    """The guess is off by more than the angular window: the plain search ends on its edge or
    on a poor fit inside it, the wider one (run because of either) finds the pose."""
    _, matcher, local = room
    guess = TRUE_POSE + (0.1, -0.1, dth)
    narrow = matcher.match(local, guess)
    assert abs(narrow.pose[2] - TRUE_POSE[2]) > 0.3
    wide = ScanMatcher(MatcherParams(wide_linear_window=0.6, wide_angular_window=math.pi))
    wide.field = matcher.field
    match = wide.match(local, guess)
    assert np.hypot(*(match.pose[:2] - TRUE_POSE[:2])) < 0.02
    assert abs(match.pose[2] - TRUE_POSE[2]) < 0.005
