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


def test_an_implausible_gap_to_the_previous_scan_spreads_the_beams_over_one_revolution():
    timing = ScanTiming(LIDAR)
    scan = _scan(10_000_000, [10_000_000] * 4)
    lost = timing.beams(scan, 1_000_000, (0.0, 0.0, 0.0), (0.4, 0.0, 0.0))   # 9 s: scans were lost
    # the beams move over the last 0.2 s (one revolution) from the previous pose to this one
    assert np.allclose(lost.origins[:, 0], [0.1, 0.2, 0.3, 0.4])


def test_the_first_scan_moves_with_the_odometry_during_its_revolution():
    timing = ScanTiming(LIDAR)
    odometry = PoseBuffer()
    odometry.add(0, (0.0, 0.0, 0.0))
    odometry.add(1_000_000, (1.0, 0.0, 0.0))            # 1 m/s along x
    scan = _scan(1_000_000, [1_000_000] * 4)
    beams = timing.first_beams(scan, odometry, (1.0, 0.0, 0.0), (5.0, 5.0, np.pi / 2))
    # the estimate faces +y: the 0.2 m the odometry moved during the revolution is along +y
    assert np.allclose(beams.origins[:, :2], [[5.0, 4.85], [5.0, 4.9], [5.0, 4.95], [5.0, 5.0]])
