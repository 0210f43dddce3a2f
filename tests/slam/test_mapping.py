"""Mapping: Bresenham rays, the log-odds update, the moving-scan correction, and the golden map."""

import numpy as np
from hypothesis import given, settings, strategies as st

from mbot_lab.messages import LidarScan
from mbot_lab.metrics import compare_maps
from mbot_lab.paths import CONVEX_LOG, MAPS
from mbot_lab.slam.mapping import MappingParams, bresenham_rays, plain_update_map, update_map
from mbot_lab.slam.moving_scan import MovingScan, moving_scan, plain_moving_scan
from mbot_lab.occupancy_grid import OccupancyGrid

coords = st.integers(-40, 40)


@given(coords, coords, coords, coords)
def test_bresenham_cells_are_the_line_without_its_endpoint(x0, y0, x1, y1):
    ray, cx, cy = bresenham_rays([x0], [y0], [x1], [y1])
    n = max(abs(x1 - x0), abs(y1 - y0))
    assert len(cx) == n and np.all(ray == 0)
    if n == 0:
        return
    assert (cx[0], cy[0]) == (x0, y0)
    path = np.column_stack((np.append(cx, x1), np.append(cy, y1)))
    steps = np.abs(np.diff(path, axis=0))
    assert steps.max() == 1 and np.all(steps.max(axis=1) == 1)  # 8-connected, one step at a time
    assert not np.any((cx == x1) & (cy == y1))
    # every cell is within half a cell of the ideal line along the minor axis
    k = np.arange(n)
    assert np.all(np.abs(cx - (x0 + k * (x1 - x0) / n)) <= 0.5)
    assert np.all(np.abs(cy - (y0 + k * (y1 - y0) / n)) <= 0.5)


def test_bresenham_many_rays_at_once_match_one_by_one():
    rng = np.random.default_rng(3)
    ends = rng.integers(-30, 30, size=(50, 4))
    ray, cx, cy = bresenham_rays(*ends.T)
    for i, (x0, y0, x1, y1) in enumerate(ends):
        _, ox, oy = bresenham_rays([x0], [y0], [x1], [y1])
        assert np.array_equal(cx[ray == i], ox) and np.array_equal(cy[ray == i], oy)


def _beams(origin, ends, hit):
    ends = np.asarray(ends, dtype=float)
    origins = np.tile([origin[0], origin[1], 0.0], (len(ends), 1))
    return MovingScan(1, origins, np.hypot(*(ends - origins[:, :2]).T), ends, np.asarray(hit))


def test_a_hit_decrements_the_ray_and_increments_the_endpoint():
    grid = OccupancyGrid.empty(2.0, 2.0, 0.1)  # origin (-1, -1), 20 x 20 cells
    update_map(grid, _beams((0.05, 0.05), [(0.55, 0.05)], [True]), MappingParams(hit=3, miss=1))
    row = grid.cells[10]
    assert row[10:15].tolist() == [-1] * 5        # cells x = 10..14 along the ray
    assert row[15] == 3                             # the endpoint cell
    assert np.count_nonzero(grid.cells) == 6        # nothing else touched


def test_a_max_range_ray_leaves_its_endpoint_alone_and_updates_accumulate_with_clamping():
    grid = OccupancyGrid.empty(2.0, 2.0, 0.1)
    update_map(grid, _beams((0.05, 0.05), [(0.55, 0.05)], [False]), MappingParams(hit=3, miss=1))
    assert grid.cells[10, 15] == 0 and grid.cells[10, 10:15].tolist() == [-1] * 5
    for _ in range(100):
        update_map(grid, _beams((0.05, 0.05), [(0.55, 0.05), (0.55, 0.05)], [True, True]),
                   MappingParams(hit=3, miss=1))
    assert grid.cells[10, 15] == 127 and grid.cells[10, 12] == -127


def test_rays_leaving_the_grid_are_cut_at_its_border():
    grid = OccupancyGrid.empty(1.0, 1.0, 0.1)
    update_map(grid, _beams((0.05, 0.05), [(3.0, 0.05)], [True]), MappingParams())
    assert grid.cells[5, 5:].tolist() == [-1] * 5 and grid.cells.min() == -1


def _scan(ranges, thetas, utime=1_000_000):
    ranges = np.asarray(ranges, dtype=float)
    return LidarScan(utime, ranges, np.asarray(thetas, dtype=float),
                     np.full(len(ranges), utime, dtype=np.int64) + np.arange(len(ranges)),
                     np.zeros(len(ranges)))


def test_moving_scan_spreads_degenerate_beam_times_over_the_revolution():
    scan = _scan([1.0] * 4, [0.0] * 4)
    beams = moving_scan(scan, (0.0, 0.0, 0.0), 800_000, (0.4, 0.0, 0.0), angle_sign=1)
    # beams at 1/4, 2/4, 3/4, 4/4 of the revolution from (0,0) to (0.4, 0)
    assert np.allclose(beams.origins[:, 0], [0.1, 0.2, 0.3, 0.4])
    assert np.allclose(beams.endpoints[:, 0], beams.origins[:, 0] + 1.0)


def test_moving_scan_angle_sign_min_and_max_range():
    scan = _scan([0.05, 1.0, 20.0], [0.0, np.pi / 2, np.pi / 2])
    plus = moving_scan(scan, (0, 0, 0), 800_000, (0, 0, 0), angle_sign=1, min_range=0.1, max_range=8.0)
    minus = moving_scan(scan, (0, 0, 0), 800_000, (0, 0, 0), angle_sign=-1, min_range=0.1, max_range=8.0)
    assert len(plus) == 2                               # the 5 cm beam is dropped
    assert plus.hit.tolist() == [True, False]           # 20 m is beyond max range: a miss
    assert np.allclose(plus.endpoints[0], (0, 1)) and np.allclose(minus.endpoints[0], (0, -1))
    assert np.allclose(plus.endpoints[1], (0, 8.0))


def test_mapping_mode_reproduces_the_convex_arena_walls():
    from mbot_lab.bus import Bus
    from mbot_lab.config import preset
    from mbot_lab.nodes.slam_node import SlamConfig, SlamNode
    from mbot_lab.sources.replay import ReplaySource

    source = ReplaySource(CONVEX_LOG, channels=("LIDAR", "SLAM_POSE"))
    node = SlamNode(SlamConfig(mode="mapping"), robot=preset("botlab-w18"))
    bus = Bus()
    node.attach(bus)
    source.attach(bus)
    source.run()
    node.flush()
    score = compare_maps(node.grid, OccupancyGrid.read(MAPS / "sweep_convex_10mx10m_5cm.map"))
    assert score.precision >= 0.9 and score.recall >= 0.9
    assert score.free_agreement >= 0.9


@given(st.integers(0, 2**32 - 1), st.integers(1, 400), st.sampled_from([(3, 1), (127, 127), (0, 5)]))
def test_the_update_is_each_cells_summed_change_clamped_once(seed, beams, hit_miss):
    # the plain statement of the update: per cell, j·hit − k·miss over the scan, then one clamp
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid.empty(3.0, 2.0, 0.05)
    grid.cells[:] = rng.integers(-128, 128, grid.cells.shape)
    before = grid.cells.astype(np.int64)
    origin = rng.uniform(-1.4, 1.4, 2)
    ends = origin + rng.uniform(-2.5, 2.5, (beams, 2))        # some beyond the grid
    hit = rng.random(beams) < 0.7
    params = MappingParams(*hit_miss)
    scan = _beams(origin, ends, hit)
    update_map(grid, scan, params)
    change = np.zeros(before.size, dtype=np.int64)
    touched = np.zeros(before.size, dtype=bool)
    ox, oy = grid.world_to_cell(scan.origins[:, 0], scan.origins[:, 1])
    ex, ey = grid.world_to_cell(scan.endpoints[:, 0], scan.endpoints[:, 1])
    _, cx, cy = bresenham_rays(ox, oy, ex, ey)
    for x, y, d in [(x, y, -params.miss) for x, y in zip(cx, cy)] + \
            [(x, y, params.hit) for x, y in zip(ex[hit], ey[hit])]:
        if 0 <= x < grid.width and 0 <= y < grid.height:
            change[y * grid.width + x] += d
            touched[y * grid.width + x] = True
    expected = np.where(touched, np.clip(before.reshape(-1) + change, -127, 127), before.reshape(-1))
    assert np.array_equal(grid.cells.reshape(-1), expected)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 400), st.sampled_from([(3, 1), (127, 127), (0, 5), (5, 0)]),
       st.sampled_from([0.3, 1.5, 4.0, 60.0]), st.booleans())
def test_the_fast_update_is_the_plain_update_cell_for_cell(seed, beams, hit_miss, reach, moving):
    # update_map (the scan's box, packed counts, one table read) against plain_update_map
    # (bresenham_rays, np.add.at, clamp): origins inside and outside the map, rays of no length,
    # rays leaving the map and far beyond it, cells at -128 and 127, saturating steps
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid.empty(3.0, 2.0, 0.05)
    grid.cells[:] = rng.choice([-128, -127, -1, 0, 1, 126, 127], grid.cells.shape) if rng.random() < 0.5 \
        else rng.integers(-128, 128, grid.cells.shape)
    origin = rng.uniform(-1.8, 1.8, 2) * np.array([1.0, 0.7])
    origins = np.tile([origin[0], origin[1], 0.0], (beams, 1))
    if moving:     # each beam from its own pose along a short drive
        origins[:, :2] += np.linspace(0.0, 1.0, beams)[:, None] * rng.uniform(-0.3, 0.3, 2)
    ends = origins[:, :2] + rng.uniform(-reach, reach, (beams, 2)) * (rng.random((beams, 1)) < 0.9)
    scan = MovingScan(1, origins, np.hypot(*(ends - origins[:, :2]).T), ends, rng.random(beams) < 0.7)
    params = MappingParams(*hit_miss)
    fast, plain = grid.copy(), grid.copy()
    for _ in range(2):    # the second scan meets the sums of the first
        update_map(fast, scan, params)
        plain_update_map(plain, scan, params)
        assert np.array_equal(fast.cells, plain.cells)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 300), st.booleans(), st.sampled_from([1, -1]),
       st.sampled_from([None, 0.0, 2.0e5, 1.3e5]), st.sampled_from([-300_000, -200_000, -90_000, 0, 50_000]),
       st.booleans())
def test_the_fast_moving_scan_is_the_plain_one_bit_for_bit(seed, n, real_times, angle_sign, period_us, prev_gap,
                                                           dirty):
    # moving_scan against plain_moving_scan (beam_times, interpolate_pose): the same arrays with
    # the same layout, for degenerate and real beam times, dropped and clipped ranges, a previous
    # scan before, at or after this one, and headings across ±π
    rng = np.random.default_rng(seed)
    utime = 1_512_764_649_604_918 + int(rng.integers(0, 10**6))
    ranges = rng.uniform(0.0, 10.0, n)
    if dirty and n:
        ranges[rng.random(n) < 0.1] = rng.choice([np.nan, np.inf, -np.inf, 0.05, 8.19, 20.0])
    thetas = np.sort(rng.uniform(-np.pi, np.pi, n))
    times = utime - (np.linspace(200_000, 0, n) if real_times else np.arange(n)[::-1]).astype(np.int64)
    scan = LidarScan(utime, ranges, thetas, times, np.zeros(n))
    pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.choice([3.1, -3.1, 0.3])])
    prev_pose = pose - np.array([0.1, -0.05, rng.choice([-0.2, 0.2, 6.2])])
    kw = dict(angle_sign=angle_sign, min_range=0.1, max_range=8.19, period_us=period_us)
    fast = moving_scan(scan, prev_pose, utime + prev_gap, pose, **kw)
    plain = plain_moving_scan(scan, prev_pose, utime + prev_gap, pose, **kw)
    assert fast.utime == plain.utime
    for name in ("origins", "ranges", "endpoints", "hit"):
        a, b = getattr(fast, name), getattr(plain, name)
        assert a.dtype == b.dtype and a.shape == b.shape and a.strides == b.strides
        assert np.array_equal(a, b), name
