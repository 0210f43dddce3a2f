import numpy as np
import pytest

from mbot_lab.paths import MAPS
from mbot_lab.sim.worlds import WorldError, list_worlds, load_world, parse_world

REQUIRED = {"square", "convex", "maze", "obstacles", "small-dungeon", "large-dungeon"}


def test_the_issue_worlds_ship_and_load():
    assert REQUIRED <= set(list_worlds())
    areas = {}
    for name in REQUIRED:
        world = load_world(name)
        assert not world.is_wall(world.start.x, world.start.y)
        assert world.clearance(world.start.x, world.start.y) > 0.1
        areas[name] = world.reachable().sum() * world.cell ** 2
    assert areas["square"] == pytest.approx(9.0, abs=0.2)
    assert areas["large-dungeon"] > 2.5 * areas["small-dungeon"]


def test_routes_keep_clear_of_the_walls():
    for name in list_worlds():
        world = load_world(name)
        if not len(world.route):
            continue
        points = np.vstack([[world.start.x, world.start.y], world.route])
        for a, b in zip(points[:-1], points[1:]):
            for t in np.linspace(0, 1, 25):
                x, y = a + (b - a) * t
                assert world.clearance(x, y) >= 0.14, (name, x, y)


def test_text_grid_rows_are_drawn_top_down():
    world = parse_world("cell: 0.5\norigin: 0 0\nstart: 0.75 0.75\ngrid:\n####\n#..#\n#.##\n####\n")
    assert world.occupied.shape == (4, 4)
    assert world.is_wall(1.25, 0.75)            # row "#.##" is the second from the bottom
    assert not world.is_wall(1.25, 1.25)
    rects = world.rectangles()
    covered = sum((r[2] - r[0]) * (r[3] - r[1]) for r in rects)
    assert covered == pytest.approx(world.occupied.sum() * 0.25)
    grid = world.occupancy_grid(0.25)
    assert grid.cells.shape == (8, 8) and grid.occupied.sum() == world.occupied.sum() * 4


def test_bad_world_files_are_sentences(tmp_path):
    with pytest.raises(WorldError, match="unknown world 'nowhere'"):
        load_world("nowhere")
    with pytest.raises(WorldError, match="unknown grid characters"):
        parse_world("grid:\n#x#\n")
    with pytest.raises(WorldError, match="in a wall"):
        parse_world("start: 0.05 0.05\ngrid:\n##\n##\n")
    with pytest.raises(WorldError, match="no 'grid:'"):
        parse_world("cell: 0.1\n")
    with pytest.raises(WorldError, match="'start' must be 'x y \\[theta\\]' in finite numbers"):
        parse_world("start: nan 0.5\ngrid:\n...\n")
    with pytest.raises(WorldError, match="'route' must be .* in finite numbers"):
        parse_world("route: 0 0; inf 1\ngrid:\n...\n")
    for header in ("cell: 0", "cell: -0.1", "cell: nan", "origin: 0 inf", "origin: 1"):
        with pytest.raises(WorldError, match="'cell' must be a number > 0"):
            parse_world(header + "\ngrid:\n...\n")


def test_a_course_map_loads_as_a_world():
    world = load_world(MAPS / "obstacle_slam_10mx10m_5cm.map")
    assert world.cell == 0.05 and world.occupied.shape == (200, 200)
    grid = world.occupancy_grid()
    assert np.array_equal(grid.occupied, world.occupied)
    convex = load_world("convex")
    assert convex.occupied.sum() > 200 and convex.source.name == "convex.world"
