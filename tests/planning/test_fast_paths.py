"""The planner's fast paths find paths exactly as cheap as the plain A* (`astar.a_star`).

Jump Point Search (`planning.jps`, by its tables and by its scans) for the distance cost and
scipy's Dijkstra on the sparse grid graph (`planning.grid_graph`) for the wall cost, on every
BotLab A* case (worlds/astar) and every MovingAI scenario (worlds/movingai), and the tables the
search reads are the plain ones on random grids.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbot_lab.paths import MOVINGAI
from mbot_lab.planning.astar import OK, Planner, PlannerParams, a_star
from mbot_lab.planning.botlab_cases import GRIDS, grid_path, read_cases
from mbot_lab.planning.jps import CellSearch
from mbot_lab.planning.movingai import read_map, read_scenarios
from mbot_lab.geometry import path_length
from mbot_lab.occupancy_grid import OccupancyGrid

UNPRUNED = PlannerParams(prune=False)


def _botlab_cases(name):
    grid = OccupancyGrid.read(grid_path(name))
    planner = Planner(grid, UNPRUNED)
    for case in read_cases(name):
        reason, s, g = planner.check(case.start, case.goal)
        if s is not None and g is not None:
            yield planner, case, reason, s, g


def _movingai_grids():
    for scen in sorted(MOVINGAI.glob("*.scen")):
        scenarios = read_scenarios(scen)
        blocked = read_map(MOVINGAI / scenarios[0].map_name)
        # the map as an occupancy grid whose obstacles are the blocked cells (radius 0: nothing else)
        grid = OccupancyGrid(np.where(blocked, 100, -100).astype(np.int8), 0.0, 0.0, 0.05)
        yield blocked, Planner(grid, PlannerParams(robot_radius=0.0, prune=False)), scenarios


def _metres(planner, cell):
    x, y = planner.grid.cell_to_world(cell[1], cell[0])
    return float(x), float(y)


def _assert_same_cost(planner, fast, plain):
    assert (fast is None) == (plain is None)
    if plain is not None:
        assert math.isclose(planner.cost_of(np.asarray(fast)), planner.cost_of(np.asarray(plain)),
                            rel_tol=0.0, abs_tol=1e-9)


@pytest.mark.parametrize("name", GRIDS)
def test_jump_point_search_is_as_short_as_a_star_on_the_botlab_cases(name):
    checked = 0
    for planner, case, reason, s, g in _botlab_cases(name):
        fast, plain = CellSearch(planner.blocked).path(s, g), a_star(planner.blocked, s, g)
        assert (plain is not None) == (reason == OK) == case.should_exist
        assert CellSearch(planner.blocked, components=False, tables=False).path(s, g) == fast
        if plain is not None:
            assert abs(path_length(fast) - path_length(plain)) <= 1e-9
            checked += 1
    assert checked == sum(c.should_exist for c in read_cases(name))


@pytest.mark.parametrize("name", GRIDS)
def test_the_wall_cost_dijkstra_is_as_cheap_as_a_star_on_the_botlab_cases(name):
    for planner, case, reason, s, g in _botlab_cases(name):
        result = planner.plan(case.start, case.goal)
        plain = a_star(planner.blocked, s, g, planner.cell_cost)
        _assert_same_cost(planner, result.cells if result.ok else None, plain)
        if plain is not None:
            assert math.isclose(result.cost, planner.cost_of(np.asarray(plain)), abs_tol=1e-9)


def test_both_fast_paths_are_as_cheap_as_a_star_on_the_movingai_scenarios():
    checked = 0
    for blocked, planner, scenarios in _movingai_grids():
        assert np.array_equal(planner.blocked, blocked)
        search = CellSearch(blocked).prepare()
        scans = CellSearch(blocked, components=False, tables=False)   # plan_cells' search
        for sc in scenarios:
            plain = a_star(blocked, sc.start, sc.goal)
            path = search.path(sc.start, sc.goal)
            assert abs(path_length(path) - path_length(plain)) <= 1e-9
            assert scans.path(sc.start, sc.goal) == path
            assert abs(path_length(plain) - sc.optimal) <= 1e-3
            result = planner.plan(_metres(planner, sc.start), _metres(planner, sc.goal))
            weighted = a_star(blocked, sc.start, sc.goal, planner.cell_cost)
            assert result.ok
            _assert_same_cost(planner, result.cells, weighted)
            checked += 1
    assert checked == 591


def _random_padded(seed, rows, cols, density):
    rng = np.random.default_rng(seed)
    padded = np.ones((rows + 2, cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = rng.random((rows, cols)) < density
    return padded


GRIDS_DRAWN = (st.integers(0, 2**32 - 1), st.integers(1, 40), st.integers(1, 40),
               st.sampled_from([0.0, 0.1, 0.3, 0.6]))


@given(*GRIDS_DRAWN)
@settings(max_examples=60, deadline=None)
def test_the_jump_tables_and_the_scans_are_the_running_minimum_tables(seed, rows, cols, density):
    # jump_table (by doubling) equals plain_jump_table (a running minimum) inside the padding, in
    # every straight direction, and so do JumpTables' and JumpEvents' stops on every free cell
    from mbot_lab.planning.jps import JumpEvents, JumpTables, jump_table, plain_jump_table

    padded = _random_padded(seed, rows, cols, density)
    tables, scans = JumpTables(padded[1:-1, 1:-1]), JumpEvents(padded[1:-1, 1:-1])
    free = np.flatnonzero(~padded)
    for direction in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        fast, plain = jump_table(padded, *direction), plain_jump_table(padded, *direction)
        assert fast.dtype == np.int16 and fast.flags.c_contiguous
        assert np.array_equal(fast[1:-1, 1:-1], plain[1:-1, 1:-1])
        expected = plain.ravel()[free].tolist()
        assert [tables.stop[direction][c] for c in free] == expected
        assert [scans.stop[direction][c] for c in free] == expected


@given(*GRIDS_DRAWN)
@settings(max_examples=60, deadline=None)
def test_the_diagonal_tables_are_the_walked_tables(seed, rows, cols, density):
    # diagonal_table (by doubling) equals plain_diagonal_table (a walk) on every free cell
    from mbot_lab.planning.jps import diagonal_table, plain_diagonal_table

    padded = _random_padded(seed, rows, cols, density)
    for direction in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        fast, plain = diagonal_table(padded, *direction), plain_diagonal_table(padded, *direction)
        assert fast.dtype == np.int16
        assert np.array_equal(fast[~padded], plain[~padded])


def test_lines_longer_than_int16_holds_take_int32_tables():
    from mbot_lab.planning.jps import jump_table, plain_jump_table

    padded = _random_padded(7, 2, 8200, 0.0)
    padded[1, 8000] = True
    for direction in ((0, 1), (0, -1)):
        fast = jump_table(padded, *direction)
        assert fast.dtype == np.int32
        assert np.array_equal(fast[1:-1, 1:-1], plain_jump_table(padded, *direction)[1:-1, 1:-1])


@given(*GRIDS_DRAWN, st.integers(0, 2**32 - 1))
@settings(max_examples=80, deadline=None)
def test_tables_and_scans_find_the_same_path_as_short_as_a_star(seed, rows, cols, density, ends):
    padded = _random_padded(seed, rows, cols, density)
    blocked = padded[1:-1, 1:-1]
    rng = np.random.default_rng(ends)
    tables = CellSearch(blocked).prepare()
    scans = CellSearch(blocked, components=False, tables=False)
    for _ in range(5):
        start = (int(rng.integers(rows)), int(rng.integers(cols)))
        goal = (int(rng.integers(rows)), int(rng.integers(cols)))
        plain = a_star(blocked, start, goal)
        by_tables, by_scans = tables.path(start, goal), scans.path(start, goal)
        assert by_tables == by_scans
        assert (by_tables is None) == (plain is None)
        if plain is not None:
            assert abs(path_length(by_tables) - path_length(plain)) <= 1e-9


def test_a_planner_scans_until_it_is_prepared():
    from mbot_lab.planning.jps import JumpEvents, JumpTables

    grid = OccupancyGrid.read(grid_path("maze"))
    planner = Planner(grid, PlannerParams(wall_weight=0.0, prune=False))
    case = next(c for c in read_cases("maze") if c.should_exist)
    before = planner.plan(case.start, case.goal)
    assert isinstance(planner.search.tables, JumpEvents)
    assert isinstance(planner.prepare().search.tables, JumpTables)
    after = planner.plan(case.start, case.goal)
    assert before.ok and np.array_equal(before.cells, after.cells)


def test_a_one_shot_plan_without_components_answers_no_path_by_searching():
    from mbot_lab.planning.astar import plan_cells

    blocked = np.zeros((20, 20), dtype=bool)
    blocked[:, 10] = True                             # two halves
    assert plan_cells(blocked, (3, 3), (15, 15)) is None
    assert CellSearch(blocked, components=False).labels is None
    assert len(plan_cells(blocked, (3, 3), (15, 8))) == 13
