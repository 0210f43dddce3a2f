"""Benchmark the particle filter and the mapping update on a real W18 scan and map.

`mbot-lab bench slam --json` prints ``update_ms`` (particle count → median ms of one filter update:
resample + action + sensor + estimate, the report's Table IV extended), ``mapping_ms`` (median ms of
one mapping update incl. the moving-scan correction), ``max_particles_10hz`` (the largest count
whose whole SLAM update — filter + mapping + score-field rebuild — fits in 100 ms), and
``replay`` (a full-SLAM replay of the W18 drive-square log at 1000 particles: wall time and the
real-time factor).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mbot_lab import messages as m
from mbot_lab.commands._options import add_stack_options, number, print_json, registry_from_args
from mbot_lab.config import preset
from mbot_lab.paths import REPO as PROJECT_ROOT
from mbot_lab.slam.moving_scan import to_local
from mbot_lab.slam.occupancy_grid import OccupancyGrid
from mbot_lab.sources.replay import ReplaySource

NAME = "slam"
HELP = "particle filter, mapping and full-SLAM timings"

COUNTS = (100, 300, 500, 1000, 2000, 5000, 10000)
LOG = "tests/data/logs/sweep_drive_square_10mx10m_5cm.log"
MAP = "worlds/maps/sweep_drive_square_10mx10m_5cm.map"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=number(int, min=1), default=30, help="timed updates per count (default 30)")
    parser.add_argument("--json", action="store_true", help="print JSON (the default output)")
    parser.add_argument("--no-replay", action="store_true", help="skip the full-SLAM replay timing")
    add_stack_options(parser)


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm-up
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return float(np.median(samples) * 1e3)


def run(args: argparse.Namespace) -> int:
    registry = registry_from_args(args)
    robot = preset("botlab-w18")
    lidar = robot.lidar
    mapping = registry.load("slam.mapping")
    sensor = registry.load("slam.sensor_model")
    pf = registry.load("slam.particle_filter")
    action = registry.load("slam.action_model")
    resampling = registry.load("slam.resampling")
    source = ReplaySource(PROJECT_ROOT / LOG, channels=(m.LIDAR, m.ODOMETRY))
    scans = [msg for _, ch, msg in source.events if ch == m.LIDAR]
    odometry = [msg for _, ch, msg in source.events if ch == m.ODOMETRY]
    scan, prev = scans[70], scans[69]
    odo_times = np.array([o.utime for o in odometry])
    def odo_at(t):
        o = odometry[int(np.clip(np.searchsorted(odo_times, t), 0, len(odometry) - 1))]
        return np.array([o.x, o.y, o.theta])
    prev_odo, odo = odo_at(prev.utime), odo_at(scan.utime)
    grid = OccupancyGrid.read(PROJECT_ROOT / MAP)
    params = sensor.SensorParams()
    field = sensor.build_field(grid, params)

    def beams():
        return mapping.moving_scan(scan, prev_odo, prev.utime, odo, angle_sign=lidar.angle_sign,
                                   min_range=lidar.min_range, max_range=lidar.max_range)

    local = to_local(beams(), odo)[1]
    update_ms = {}
    rng = np.random.default_rng(0)
    for count in COUNTS:
        filt = pf.ParticleFilter(action, sensor, resampling, pf.FilterParams(particles=count), rng)
        filt.initialize_at(prev_odo, std=(0.05, 0.05, 0.05))
        update_ms[str(count)] = _median_ms(lambda: filt.update(prev_odo, odo, local, field),
                                           max(5, args.repeats if count <= 2000 else args.repeats // 3))
    work = grid.copy()

    def map_update():
        mapping.update_map(work, beams(), mapping.MappingParams())

    mapping_ms = _median_ms(map_update, args.repeats)
    field_ms = _median_ms(lambda: sensor.build_field(work, params), args.repeats)
    overhead = mapping_ms + field_ms
    # the largest count at 10 Hz: keep doubling past the table until the update (plus mapping and
    # the score-field rebuild) exceeds 100 ms, then interpolate between the last two measurements
    budget = 100.0 - overhead
    measured = [(float(c), update_ms[str(c)]) for c in COUNTS]
    count = COUNTS[-1]
    while measured[-1][1] <= budget and count < 400_000:
        count *= 2
        filt = pf.ParticleFilter(action, sensor, resampling, pf.FilterParams(particles=count), rng)
        filt.initialize_at(prev_odo, std=(0.05, 0.05, 0.05))
        measured.append((float(count), _median_ms(lambda: filt.update(prev_odo, odo, local, field), 5)))
    below = [(c, t) for c, t in measured if t <= budget]
    above = [(c, t) for c, t in measured if t > budget]
    if not below:
        max_particles = 0
    elif not above:
        max_particles = int(below[-1][0])
    else:
        (c0, t0), (c1, t1) = below[-1], above[0]
        max_particles = int(c0 + (c1 - c0) * (budget - t0) / max(t1 - t0, 1e-9)) if c1 > c0 else int(c0)
    result = {"update_ms": update_ms, "mapping_ms": mapping_ms, "score_field_ms": field_ms,
              "max_particles_10hz": max_particles, "beams": int(local.shape[0]),
              "extended_ms": {str(int(c)): t for c, t in measured[len(COUNTS):]}}
    if not args.no_replay:
        result["replay"] = _replay(robot, registry)
    print_json(result)
    return 0


def _replay(robot, registry) -> dict:
    from mbot_lab.bus import Bus
    from mbot_lab.slam.slam_node import SlamConfig, SlamNode

    source = ReplaySource(PROJECT_ROOT / LOG, exclude=(m.SLAM_MAP, m.SLAM_PARTICLES, m.SLAM_POSE))
    node = SlamNode(SlamConfig(mode="slam", particles=1000), robot=robot, registry=registry)
    bus = Bus()
    node.attach(bus)
    source.attach(bus)
    start = time.perf_counter()
    source.run()
    node.flush()
    wall = time.perf_counter() - start
    return {"log": LOG, "particles": 1000, "scans": node.scans, "wall_s": wall,
            "realtime_factor": source.duration_s / wall}
