"""When a scan's pose is estimated and over which revolution its beams are spread."""

import numpy as np

from mbot_lab.config import LidarConfig
from mbot_lab.messages import LidarScan
from mbot_lab.slam.moving_scan import ScanTiming
from mbot_lab.slam.pose_buffer import PoseBuffer

LIDAR = LidarConfig(rate_hz=5.0, latency_s=0.1, min_range=0.1, max_range=8.0)


def _scan(utime, times):
    n = len(times)
    return LidarScan(utime, np.ones(n), np.zeros(n), np.asarray(times, dtype=np.int64), np.zeros(n))


def test_degenerate_beam_times_lose_the_stamping_latency_and_real_ones_end_the_revolution():
    timing = ScanTiming(LIDAR)
    stamped = timing.scan_time(_scan(1_000_000, [1_000_000, 1_000_001, 1_000_002]))
    assert stamped.utime == 900_000 and stamped.times.tolist() == [900_000, 900_001, 900_002]
    real = timing.scan_time(_scan(1_000_000, [800_000, 900_000, 990_000]))
    assert real.utime == 990_000
    assert ScanTiming(LIDAR, latency=False).scan_time(_scan(5, [5, 5])).utime == 5


def test_an_implausible_gap_spreads_the_beams_over_one_revolution_on_the_way_from_the_last_scan():
    timing = ScanTiming(LIDAR)
    scan = _scan(10_000_000, [10_000_000] * 4)
    lost = timing.beams(scan, 1_000_000, (0.0, 0.0, 0.0), (0.4, 0.0, 0.0))   # 9 s: scans were lost
    # the beams span the last 0.2 s (one revolution), on the line from the previous pose 9 s ago:
    # the robot moved 0.4 m in 9 s, so 0.4 · 0.2 / 9 m during the revolution (a key-frame log's
    # half metre between scans must not smear one scan over it)
    step = 0.4 * 0.2 / 9 / 4
    assert np.allclose(lost.origins[:, 0], [0.4 - 3 * step, 0.4 - 2 * step, 0.4 - step, 0.4])


def test_the_first_scan_moves_with_the_odometry_during_its_revolution():
    timing = ScanTiming(LIDAR)
    odometry = PoseBuffer()
    odometry.add(0, (0.0, 0.0, 0.0))
    odometry.add(1_000_000, (1.0, 0.0, 0.0))            # 1 m/s along x
    scan = _scan(1_000_000, [1_000_000] * 4)
    beams = timing.first_beams(scan, odometry, (1.0, 0.0, 0.0), (5.0, 5.0, np.pi / 2))
    # the estimate faces +y: the 0.2 m the odometry moved during the revolution is along +y
    assert np.allclose(beams.origins[:, :2], [[5.0, 4.85], [5.0, 4.9], [5.0, 4.95], [5.0, 5.0]])


def test_beams_beyond_the_usable_range_clear_free_space_up_to_it_and_hit_nothing():
    lidar = LidarConfig(rate_hz=5.0, min_range=0.1, max_range=80.0, usable_range=30.0)
    scan = LidarScan(0, np.array([5.0, 45.0, 81.9]), np.zeros(3), np.zeros(3, dtype=np.int64), np.zeros(3))
    beams = ScanTiming(lidar).beams(scan, None, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert beams.hit.tolist() == [True, False, False]
    assert beams.ranges.tolist() == [5.0, 30.0, 30.0]
    assert LidarConfig(max_range=8.0).clear_range == 8.0  # no usable range: the maximum


def test_a_scan_stamped_within_half_a_revolution_of_the_last_is_not_smeared_over_the_turn_between():
    """Intel's logger stamps some key frames 10 ms apart with a half-radian turn between them:
    that turn did not happen during this scan, so its beams all leave from its own pose."""
    timing = ScanTiming(LIDAR)
    scan = _scan(1_010_000, [1_010_000] * 4)
    beams = timing.beams(scan, 1_000_000, (0.0, 0.0, 0.0), (0.1, 0.0, 0.5))
    assert np.allclose(beams.origins[:, :2], [0.1, 0.0]) and np.allclose(beams.origins[:, 2] - scan.thetas, 0.5)
    regular = timing.beams(_scan(1_200_000, [1_200_000] * 4), 1_000_000, (0.0, 0.0, 0.0), (0.1, 0.0, 0.5))
    assert np.ptp(regular.origins[:, 0]) > 0.05   # one revolution apart: spread over the motion
