"""The CARMEN importer: the raw odometry rebuilt from re-anchored ODOM lines, the datasets'
figures, malformed lines reported by number, and the `mbot-lab import` command."""

import gzip
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mbot_lab import messages as m
from mbot_lab.cli import main
from mbot_lab.errors import LogFormatError
from mbot_lab.geometry import Pose2D
from mbot_lab.logs.carmen import beam_angles, monotonic_utimes, read_carmen
from mbot_lab.paths import DATASETS
from mbot_lab.sources.replay import load_events


def _flaser(ranges, pose, t):
    x, y, th = pose
    return (f"FLASER {len(ranges)} {' '.join(map(str, ranges))} {x} {y} {th} {x} {y} {th} "
            f"{t} host {t}\n")


def _odom(pose, t):
    return f"ODOM {pose[0]} {pose[1]} {pose[2]} 0 0 0 {t} host {t}\n"


def test_raw_odometry_is_rebuilt_from_re_anchored_lines(tmp_path):
    # wheel motion: 1 m straight, then a quarter turn; the corrected poses disagree with it
    corrected = [(0.0, 0.0, 0.0), (1.2, 0.1, 0.05)]
    text = _odom((0, 0, 0), 0.0) + _odom((1.0, 0, 0), 1.0) + _flaser([1.0] * 4, corrected[0], 1.1)
    # after scan 0 (the log anchors at C_0 = origin here, odometry said (1, 0, 0))
    text += _odom(corrected[0], 1.2) + _odom((1.0, 0.0, 0.0), 2.0) + _flaser([2.0] * 4, corrected[1], 2.1)
    text += _odom(corrected[1], 2.2)
    turn = Pose2D(*corrected[1]).compose(Pose2D(0.0, 0.0, math.pi / 2))
    text += _odom((turn.x, turn.y, turn.theta), 3.0)
    path = tmp_path / "small.log"
    path.write_text("# comment\nPARAM robot_front_laser_max 50.0 nohost 0\n" + text)
    log = read_carmen(path)
    raw = np.array([p.as_array() for p in log.odometry])
    # before the first scan the lines are raw; each later line = R_k ⊕ C_k⁻¹ ⊕ ODOM
    np.testing.assert_allclose(raw, [[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0], [2, 0, 0],
                                     [2, 0, math.pi / 2]], atol=1e-12)
    assert [p.utime for p in log.truth] == [1_100_000, 2_100_000]
    assert log.max_range == 50.0 and log.malformed == []
    np.testing.assert_allclose(log.scans[0].thetas, beam_angles(4))
    assert log.scans[0].thetas[0] < 0 < log.scans[0].thetas[-1]  # right to left


def test_the_logs_neff_is_carried_onto_log_neff_at_its_scan(tmp_path):
    from mbot_lab.logs.carmen import write_lcm

    text = (_odom((0, 0, 0), 0.0) + _flaser([1.0] * 4, (0, 0, 0), 1.0) + "NEFF 15\n"
            + _odom((0.5, 0, 0), 1.5) + _flaser([1.0] * 4, (0.5, 0, 0), 2.0) + "NEFF 7.25\n" + "NEFF x\n")
    path = tmp_path / "neff.log"
    path.write_text(text)
    log = read_carmen(path)
    assert log.neff == {0: 15.0, 1: 7.25} and [n for n, _ in log.malformed] == [7]
    write_lcm(log, tmp_path / "neff.lcm")
    events = [(u, msg.effective_size) for u, ch, msg in load_events(tmp_path / "neff.lcm")
              if ch == m.LOG_NEFF]
    assert events == [(log.scans[0].utime, 15.0), (log.scans[1].utime, 7.25)]


def test_malformed_lines_are_counted_with_their_numbers(tmp_path):
    text = (_odom((0, 0, 0), 0.0) + "ODOM 1 2\n" + _flaser([1.0] * 3, (0, 0, 0), 1.0)
            + "FLASER 3 1 2 x 0 0 0 0 0 0 1.5 host 1.5\n" + "FLASER 9 1 2\n" + _odom((0, 0, 0), -2.0))
    path = tmp_path / "bad.log.gz"
    with gzip.open(path, "wt") as f:
        f.write(text)
    log = read_carmen(path)
    assert [n for n, _ in log.malformed] == [2, 4, 5, 6]
    assert len(log.scans) == 1


def test_a_file_without_scans_is_one_sentence(tmp_path, capsys):
    path = tmp_path / "empty.log"
    path.write_text("# nothing\nPARAM a b\n")
    with pytest.raises(LogFormatError, match="no FLASER scans"):
        read_carmen(path)
    assert main(["import", "carmen", str(path), str(tmp_path / "out.log")]) == 2
    assert "no FLASER scans" in capsys.readouterr().err
    assert main(["import", "carmen", str(tmp_path / "missing.log"), str(tmp_path / "o.log")]) == 2
    assert "no such CARMEN log" in capsys.readouterr().err


def test_import_freiburg_writes_the_course_layout(tmp_path, capsys):
    out = tmp_path / "fr101.log"
    assert main(["import", "carmen", str(DATASETS["freiburg-101"]), str(out)]) == 0
    text = capsys.readouterr().out
    assert "292 scans of 360 beams" in text
    assert "skipped 1 malformed line(s): 5311" in text  # the ODOM line with a negative timestamp
    events = load_events(out)
    channels = [c for _, c, _ in events]
    assert channels.count(m.LIDAR) == 292 and channels.count(m.TRUE_POSE) == 292
    description = next(msg for _, c, msg in events if c == m.SENSOR_DESCRIPTION)
    assert description.preset == "radish-sick" and description.max_range == pytest.approx(80.99)
    assert description.field_of_view == pytest.approx(math.pi * 359 / 360)


@pytest.mark.parametrize("name, scans, dead_reckoning", [("intel", 910, 24.0), ("freiburg-101", 292, 8.56)])
def test_dead_reckoning_of_the_datasets(name, scans, dead_reckoning):
    """The rebuilt odometry, aligned to the corrected poses at the scans (SE(2), no time shift)."""
    from mbot_lab.metrics import interpolate_trajectory, score_trajectory

    log = read_carmen(DATASETS[name])
    odometry = np.array([(p.utime, *p.as_array()) for p in log.odometry])
    truth = np.array([(p.utime, *p.as_array()) for p in log.truth])
    at_scans = np.column_stack((truth[:, 0], interpolate_trajectory(odometry, truth[:, 0])[0]))
    score = score_trajectory(at_scans, truth, max_offset_s=0.0)
    assert len(log.scans) == scans
    assert score.aligned.position == pytest.approx(dead_reckoning, abs=0.05)


def test_a_bad_sensor_description_is_one_sentence(tmp_path, capsys):
    from mbot_lab.lcmtypes.mbot_lab_msgs import sensor_description_t
    from mbot_lab.logs.eventlog import LogWriter

    desc = sensor_description_t()
    desc.preset, desc.lidar_model, desc.origin = "radish-sick", "sick-lms", "test"
    desc.min_range, desc.max_range, desc.rate_hz, desc.angle_sign = 0.0, -5.0, 20.0, 1
    path = tmp_path / "bad.log"
    with LogWriter(path) as writer:
        writer.write(m.SENSOR_DESCRIPTION, 0, desc.encode())
        from mbot_lab.logs import codec
        n = 3
        scan = m.LidarScan(1, np.ones(n), beam_angles(n), np.ones(n, dtype=np.int64), np.zeros(n))
        writer.write(m.LIDAR, 1, codec.encode(m.LIDAR, scan))
    assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert "SENSOR_DESCRIPTION" in err and "max_range" in err and "Traceback" not in err


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 10_000), min_size=1, max_size=60))
def test_repaired_stamps_increase_and_an_ordered_file_keeps_its_own(stamps):
    out, retimed = monotonic_utimes(stamps)
    assert (np.diff(out) >= 1).all() and 0 <= retimed < len(stamps)
    ordered = np.cumsum(np.array(stamps) + 1)
    np.testing.assert_array_equal(monotonic_utimes(ordered)[0], ordered)


def test_one_stamp_out_of_order_is_re_timed_between_its_neighbours_and_zeros_are_missing():
    stamps = np.array([10, 20, 95, 30, 40, 0, 50, 50, 60])
    out, retimed = monotonic_utimes(stamps, missing=stamps == 0)
    np.testing.assert_array_equal(out, [10, 20, 25, 30, 40, 45, 50, 51, 60])
    assert retimed == 1


def test_intel_scans_keep_the_files_order_of_odometry(tmp_path, capsys):
    """Intel's scan 294 is stamped 0.89 s after the odometry lines that follow it in the file (a
    half-radian turn): re-timed, its odometry is the ODOM line before it, as in the file."""
    log = read_carmen(DATASETS["intel"])
    scans = np.array([s.utime for s in log.scans])
    odometry = np.array([p.utime for p in log.odometry])
    assert (np.diff(scans) > 0).all() and (np.diff(odometry) > 0).all()
    assert 800 < log.retimed < 1000 and log.missing == 863
    with gzip.open(DATASETS["intel"], "rt") as lines:
        kinds = [line[0] for line in lines if line.startswith(("ODOM", "FLASER"))]
    odometry_before = kinds[:[i for i, k in enumerate(kinds) if k == "F"][294]].count("O")
    assert np.searchsorted(odometry, scans[294]) == odometry_before  # the file's ODOM lines before it
    assert [p.utime for p in log.truth] == scans.tolist()
    assert main(["import", "carmen", str(DATASETS["intel"]), str(tmp_path / "intel.log")]) == 0
    assert "re-timed" in capsys.readouterr().out


def _coarse_stamped(tmp_path, scans=30):
    """A CARMEN log whose stamps were written to 6 significant digits (as Belgioioso's are)."""
    text = ""
    for k in range(scans):
        pose = (0.1 * k, 0.0, 0.0)
        text += _odom(pose, "1.01893e+09") + _flaser([2.0 + 0.01 * (i % 7) for i in range(181)], pose,
                                                      "1.01893e+09")
    path = tmp_path / "coarse.log"
    path.write_text(text)
    return path


def test_stamps_that_are_not_a_clock_are_said_so(tmp_path, capsys):
    log = read_carmen(_coarse_stamped(tmp_path))
    assert not log.timed and log.duration_s < 1e-3 * len(log.scans)
    assert read_carmen(DATASETS["freiburg-101"]).timed
    assert main(["import", "carmen", str(tmp_path / "coarse.log"), str(tmp_path / "coarse.lcm")]) == 0
    assert "its stamps are not a clock" in capsys.readouterr().out


def test_the_bench_gives_an_untimed_log_no_real_time_factor(tmp_path, capsys):
    import json

    _coarse_stamped(tmp_path, scans=8)
    assert main(["bench", "slam-datasets", "--folder", str(tmp_path), "--seeds", "0", "--particles", "50",
                 "--out", str(tmp_path / "maps")]) == 0
    report = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    dataset = report["datasets"]["coarse"]
    assert dataset["runs"][0]["realtime_factor"] is None
    assert dataset["summary"]["realtime_factor"] == {"median": None, "worst": None}
    assert dataset["summary"]["slam_aligned_rmse_m"]["median"] is not None


def test_a_replay_of_an_untimed_log_says_so_instead_of_a_real_time_factor(tmp_path, capsys):
    import json

    _coarse_stamped(tmp_path, scans=8)
    assert main(["import", "carmen", str(tmp_path / "coarse.log"), str(tmp_path / "coarse.lcm")]) == 0
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "coarse.lcm"), "--particles", "50", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["realtime_factor"] is None
    assert main(["replay", str(tmp_path / "coarse.lcm"), "--particles", "50"]) == 0
    assert "its stamps are not a clock" in capsys.readouterr().out
