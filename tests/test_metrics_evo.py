"""The project's trajectory figures against evo's (the `eval` extra), on the W18 drive-square log.

The log's own SLAM (SLAM_POSE) is scored against its motion capture (TRUE_POSE, read at the SLAM's
times) both ways; the trajectories reach evo through the TUM files `mbot_lab.metrics.to_tum`
writes, so the export is checked too. Skipped when evo is not installed.
"""

import numpy as np
import pytest

from mbot_lab.metrics import interpolate_trajectory, relative_pose_error, score_trajectory, to_tum
from mbot_lab.paths import DRIVE_SQUARE_LOG
from mbot_lab.sources.replay import load_events

evo = pytest.importorskip("evo")
from evo.core import metrics, sync  # noqa: E402
from evo.tools import file_interface  # noqa: E402


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    events = load_events(DRIVE_SQUARE_LOG, channels=("SLAM_POSE", "TRUE_POSE"))
    rows = {ch: np.array([(u, p.x, p.y, p.theta) for u, c, p in events if c == ch])
            for ch in ("SLAM_POSE", "TRUE_POSE")}
    estimate, truth = rows["SLAM_POSE"], rows["TRUE_POSE"]
    reference, inside = interpolate_trajectory(truth, estimate[:, 0])
    estimate = estimate[inside]
    reference = np.column_stack((estimate[:, 0], reference))
    folder = tmp_path_factory.mktemp("tum")
    (folder / "est.tum").write_text(to_tum(estimate))
    (folder / "ref.tum").write_text(to_tum(reference))
    est = file_interface.read_tum_trajectory_file(str(folder / "est.tum"))
    ref = file_interface.read_tum_trajectory_file(str(folder / "ref.tum"))
    ref, est = sync.associate_trajectories(ref, est, max_diff=1e-4)
    return estimate, reference, est, ref


def test_tum_export_round_trips_through_evo(pair):
    estimate, _, est, _ = pair
    assert est.num_poses == estimate.shape[0]
    np.testing.assert_allclose(est.positions_xyz[:, :2], estimate[:, 1:3], atol=1e-6)
    yaw = np.arctan2(est.orientations_quat_wxyz[:, 3], est.orientations_quat_wxyz[:, 0]) * 2
    np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - estimate[:, 3]))), 0.0, atol=1e-6)


def test_aligned_ate_equals_evo(pair):
    estimate, reference, est, ref = pair
    ours = score_trajectory(estimate, reference, max_offset_s=0.0).aligned.position
    est = est.__class__(poses_se3=est.poses_se3, timestamps=est.timestamps)
    est.align(ref, correct_scale=False)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    theirs = ape.get_statistic(metrics.StatisticsType.rmse)
    assert 0.01 < ours < 0.2  # a real error, not a degenerate zero
    assert ours == pytest.approx(theirs, rel=1e-5)


@pytest.mark.parametrize("distance", [0.5, 1.0, 2.0])
def test_relative_pose_error_equals_evo(pair, distance):
    estimate, reference, est, ref = pair
    (ours,) = relative_pose_error(estimate, reference, (distance,))
    for relation, value in ((metrics.PoseRelation.translation_part, ours.translation_rmse),
                            (metrics.PoseRelation.rotation_angle_rad, ours.rotation_rmse)):
        rpe = metrics.RPE(relation, delta=distance, delta_unit=metrics.Unit.meters,
                          rel_delta_tol=0.1, all_pairs=True, pairs_from_reference=True)
        rpe.process_data((ref, est))
        assert len(rpe.error) == ours.pairs
        assert value == pytest.approx(rpe.get_statistic(metrics.StatisticsType.rmse), rel=1e-5)
    assert ours.translation_rmse > 0.0 and ours.rotation_rmse > 0.0
