"""ReplaySource: utime order, pacing (seek, advance_to, progress), remapping, bogus utimes."""

import json
import subprocess
import sys

import numpy as np
import pytest

from mbot_lab import messages as m
from mbot_lab.bus import Bus
from mbot_lab.errors import LogFormatError
from mbot_lab.logs import codec
from mbot_lab.logs.eventlog import LogWriter
from mbot_lab.paths import CONVEX_LOG, DRIVE_SQUARE_LOG
from mbot_lab.geometry import Pose2D
from mbot_lab.sources import Source
from mbot_lab.sources.replay import ReplaySource


def _record(bus):
    seen = []
    bus.subscribe_all(lambda channel, msg: seen.append((channel, msg)))
    return seen


def test_publishes_in_message_utime_order_not_log_order(tmp_path):
    path = tmp_path / "t.log"
    with LogWriter(path) as log:
        # logged late: the second event is stamped earlier by its own clock
        log.write(m.ODOMETRY, 1000, codec.encode(m.ODOMETRY, Pose2D(1, 0, 0, 500)))
        log.write(m.ODOMETRY, 1001, codec.encode(m.ODOMETRY, Pose2D(2, 0, 0, 300)))
        log.write(m.TRUE_POSE, 1002, codec.encode(m.TRUE_POSE, Pose2D(3, 0, 0, 400)))
        log.write("UNKNOWN_CHANNEL", 1003, b"12345678")
    source = ReplaySource(path, remap={m.TRUE_POSE: "TRUTH"})
    assert isinstance(source, Source)
    bus = Bus()
    seen = _record(bus)
    source.attach(bus)
    while source.step():
        pass
    assert [(c, p.utime) for c, p in seen] == [(m.ODOMETRY, 300), ("TRUTH", 400), (m.ODOMETRY, 500)]
    assert source.progress == 1.0 and not source.step()


def test_empty_of_known_messages_is_a_clear_error(tmp_path):
    path = tmp_path / "t.log"
    with LogWriter(path) as log:
        log.write("UNKNOWN_CHANNEL", 1, b"12345678")
    with pytest.raises(LogFormatError, match="no messages of a known type"):
        ReplaySource(path)


def test_seek_advance_and_progress_on_a_course_log():
    source = ReplaySource(DRIVE_SQUARE_LOG)
    bus = Bus()
    seen = _record(bus)
    source.attach(bus)
    assert 24.0 < source.duration_s < 26.0              # the staff's garbage utimes are fixed up
    middle = source.start_utime + int(source.duration_s * 0.5e6)
    source.seek(middle)
    assert seen == [] and abs(source.progress - 0.5) < 0.01
    count = source.advance_to(middle + 1_000_000)
    assert count == len(seen) > 100
    sensors = [msg.utime for c, msg in seen if c in (m.LIDAR, m.ODOMETRY, m.TRUE_POSE, m.MBOT_IMU)]
    assert sensors and all(middle <= u <= middle + 1_000_000 for u in sensors)
    utimes = [msg.utime for c, msg in seen if c in (m.LIDAR, m.ODOMETRY, m.TRUE_POSE)]
    assert utimes == sorted(utimes)
    source.seek(source.start_utime)
    assert source.progress == 0.0 and source.next_utime == source.start_utime
    lidar = sum(1 for _, c, _ in source.events if c == m.LIDAR)
    assert lidar == 125


@pytest.mark.reference
def test_replay_command_json(tmp_path):
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "mbot_lab.cli", "replay", str(CONVEX_LOG), "--mode",
                             "slam", "--particles", "200", "--json", "--out", str(out)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["preset"] == "botlab-w18" and data["scans"] > 120
    assert set(data["rmse"]["raw"]) == {"x", "y", "position", "theta"}
    assert set(data["rmse"]["aligned"]) == {"x", "y", "position", "theta"}
    assert {"time_offset_s", "wall_s", "realtime_factor"} <= set(data)
    assert data["realtime_factor"] > 1.0
    assert (out / "poses.csv").exists() and (out / "map.map").exists()
    channels = {e[1] for e in ReplaySource(out / "slam.log").events}
    assert channels == {m.SLAM_POSE, m.SLAM_MAP, m.SLAM_PARTICLES}
    poses = np.loadtxt(out / "poses.csv", delimiter=",", skiprows=1)
    assert poses.shape == (data["scans"], 4)


def test_localization_without_a_map_is_a_sentence():
    result = subprocess.run([sys.executable, "-m", "mbot_lab.cli", "replay", str(CONVEX_LOG), "--mode",
                             "localization"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "needs --map" in result.stderr
