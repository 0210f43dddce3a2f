"""Planning benchmark: MovingAI optimality and speed, and the planner side by side with known planners.

``mbot-lab bench planning [--movingai DIR] [--repeats N] [--student planning.astar] [--json]``
prints JSON with:

- ``movingai``: per map, the scenarios run, how many returned a path of the optimal length (within
  1e-3 of the .scen value), the worst error, and the median / max time of a plan. The planner is
  the registry's (``planning.astar``): a `Planner` per map on the map's blocked cells (1 m cells,
  no wall cost, no pruning), prepared once (`Planner.prepare`, the course's setMap) outside the
  timing, then ``plan`` per scenario; its cells are the path.
- ``peers``: the BotLab A* cases (robot radius 0.1 m applied as blocked cells, with the registry's
  obstacle distances) planned by the registry's `Planner` (no wall cost, no pruning: the shortest
  path, the peers' semantics) and by tcod's Pathfinder on a CustomGraph, networkx.astar_path and
  the plain heapq A* of the planner module when it has one (the reference's `a_star`), all with
  the same semantics (8-connected, octile, no corner cutting). Every planner gets its per-grid
  preparation done once before timing (the planner's `prepare`, tcod's graph, networkx's graph);
  those times are reported apart as ``setup_ms``, and ``cold_median_found_ms`` adds them to every
  query (a new map for every plan). Per planner: the median time over the cases with a path and
  over the cases without, per-grid medians, the failed-case times, and the ratios to ours. Peers
  that are not installed (``pip install mbot-lab[bench]``) are skipped.
- ``one_shot`` (when tcod is installed and the planner module has ``plan_cells`` and
  ``CellSearch``): the same found
  cases on the blocked cells, each ``plan_cells`` call on a fresh grid (its jumps set up per
  call) against tcod's graph set-up + search, and a prepared ``CellSearch`` against tcod's search
  alone: per-case medians of CPU time (the thread's: a shared machine's other work does not
  count), their medians over the cases, and the ratios (targets: one-shot ≤ tcod set-up + search,
  prepared ≤ 0.2 × tcod's search).
- ``components``: which code ran (the reference, or the student's with ``--student``).
"""

from __future__ import annotations

import argparse
import gc
import math
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from mbot_lab.commands._options import PLANNING, add_student_options, components, number, print_json, \
    registry_from_args
from mbot_lab.errors import MbotLabError
from mbot_lab.paths import ASTAR, MOVINGAI
from mbot_lab.experiments import timing
from mbot_lab.geometry import path_length

NAME = "planning"
HELP = "A* optimality (MovingAI) and speed against peers"
USES = PLANNING

SQRT2 = math.sqrt(2.0)
#: The 8 moves (Δrow, Δcol) of the grid the peers search: the straight ones, then the diagonals.
MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))
#: The planner's settings for the benchmark: the shortest path (no wall cost), cells only.
SHORTEST = dict(wall_weight=0.0, prune=False)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--movingai", metavar="DIR", default=str(MOVINGAI),
                        help="folder of MovingAI .map/.scen files (default: worlds/movingai)")
    parser.add_argument("--astar", metavar="DIR", default=str(ASTAR),
                        help="folder of the BotLab A* grids (default: worlds/astar)")
    parser.add_argument("--repeats", type=number(int, min=1), default=7,
                        help="timed runs per case for ours and tcod (slow peers run fewer)")
    parser.add_argument("--slow-repeats", type=number(int, min=1), default=1,
                        help="timed runs per case for networkx and the heapq A*")
    parser.add_argument("--no-peers", action="store_true", help="skip the peer comparison")
    parser.add_argument("--json", action="store_true", help="JSON output (the default; kept for symmetry)")
    add_student_options(parser, uses=USES)


def run(args: argparse.Namespace) -> int:
    registry = registry_from_args(args)
    out = {"movingai": movingai_benchmark(Path(args.movingai), registry=registry)}
    if not args.no_peers:
        out["peers"] = peer_benchmark(Path(args.astar), args.repeats, args.slow_repeats, registry=registry)
        one_shot = one_shot_benchmark(Path(args.astar), args.repeats, registry=registry)
        if one_shot is not None:
            out["one_shot"] = one_shot
    out["components"] = components(args, registry)
    print_json(out)
    return 0


def _octile(a, b) -> float:
    """The octile distance between cells a and b (row, col): max(|Δr|, |Δc|) + (√2 − 1)·min(|Δr|, |Δc|)."""
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)


class _Ours:
    """The registry's planner on one grid, prepared once: ``(start, goal)`` cells → its cell path
    (M, 2) (row, col), or None."""

    name = "ours"

    def __init__(self, astar, grid, distances: np.ndarray, robot_radius: float, registry):
        self.grid = grid
        params = replace(astar.PlannerParams(robot_radius=robot_radius), **SHORTEST)
        self.planner = astar.Planner(grid, params, distances=distances, components=registry)
        self.planner.prepare()   # the per-grid preparation (the course's setMap)

    def __call__(self, start, goal):
        # the cells' centres [m]: the planner plans between the cells that contain them
        result = self.planner.plan(self.grid.cell_to_world(start[1], start[0]),
                                   self.grid.cell_to_world(goal[1], goal[0]))
        return result.cells if result.ok else None


# -- MovingAI ------------------------------------------------------------------------------------


def movingai_benchmark(folder: Path, tolerance: float = 1e-3, registry=None) -> dict:
    from mbot_lab.components import REFERENCE
    from mbot_lab.planning.movingai import read_map, read_scenarios
    from mbot_lab.occupancy_grid import OccupancyGrid

    registry = registry or REFERENCE
    astar = registry.load("planning.astar")
    scen_files = sorted(folder.glob("*.scen"))
    if not scen_files:
        raise MbotLabError(f"{folder}: no MovingAI .scen files")
    maps = {}
    total = optimal = 0
    for scen in scen_files:
        scenarios = read_scenarios(scen)
        for name in sorted({s.map_name for s in scenarios}):
            blocked = read_map(folder / name)
            # 1 m cells; obstacle distances 0 on the map's blocked cells and ∞ elsewhere, so that
            # with a 0.5 m radius the planner blocks exactly the map's cells
            grid = OccupancyGrid(np.where(blocked, 100, -100).astype(np.int8), 0.0, 0.0, 1.0)
            ours = _Ours(astar, grid, np.where(blocked, 0.0, np.inf), 0.5, registry)   # outside the timing
            times, errors, failures = [], [], []
            for s in (s for s in scenarios if s.map_name == name):
                t0 = time.perf_counter()
                path = ours(s.start, s.goal)
                times.append(time.perf_counter() - t0)
                length = path_length(path) if path is not None else math.inf
                errors.append(abs(length - s.optimal))
                if not errors[-1] <= tolerance:
                    failures.append({"start": s.start, "goal": s.goal, "optimal": s.optimal,
                                     "found": length})
            n_ok = sum(e <= tolerance for e in errors)
            maps[name] = {"scenarios": len(times), "optimal": n_ok, "max_error": max(errors),
                          "median_us": statistics.median(times) * 1e6,
                          "max_us": max(times) * 1e6, "failures": failures[:10]}
            total += len(times)
            optimal += n_ok
    return {"scenarios": total, "optimal": optimal, "all_optimal": optimal == total,
            "tolerance": tolerance, "maps": maps}


# -- peers -----------------------------------------------------------------------------------------


def botlab_cell_cases(folder: Path, robot_radius: float = 0.1, registry=None):
    """Per BotLab grid: the grid, its obstacle distances (the registry's), the blocked cells
    (obstacle distance ≤ radius) and the cases as cells.

    A case whose start or goal lies outside the grid has no cell problem and is left out (the
    planner in metres answers it before any search).
    """
    from mbot_lab.components import REFERENCE
    from mbot_lab.planning.botlab_cases import GRIDS, grid_path, read_cases
    from mbot_lab.occupancy_grid import OccupancyGrid

    distance = (registry or REFERENCE).load("planning.obstacle_distance")
    out = []
    for name in GRIDS:
        grid = OccupancyGrid.read(grid_path(name, folder))
        distances = np.asarray(distance.obstacle_distances(grid), dtype=float)
        blocked = distances <= robot_radius
        cases = []
        for case in read_cases(name, folder):
            cells = []
            for x, y in (case.start, case.goal):
                cx, cy = grid.world_to_cell(x, y)
                cells.append((cy, cx) if grid.contains(cx, cy) else None)
            if None not in cells:
                cases.append((case.number, cells[0], cells[1], case.should_exist))
        out.append((name, grid, distances, blocked, cases))
    return out


class _Tcod:
    name = "tcod"
    CARDINAL, DIAGONAL = 2378, 3363  # 3363 / 2378 = √2 within 5e-8

    def __init__(self, blocked):
        import tcod.path

        self._tcod = tcod.path
        free = ~blocked
        cost = free.astype(np.int32)
        graph = tcod.path.CustomGraph(blocked.shape)
        for dr, dc in MOVES:
            if dr and dc:
                # no corner cutting: both side cells of a diagonal step must be free.
                cond = _shift(free, dr, 0) & _shift(free, 0, dc)
                graph.add_edge((dr, dc), self.DIAGONAL, cost=cost, condition=cond.astype(np.int8))
            else:
                graph.add_edge((dr, dc), self.CARDINAL, cost=cost)
        graph.set_heuristic(cardinal=self.CARDINAL, diagonal=self.DIAGONAL)
        self.graph = graph
        self.blocked = blocked

    def __call__(self, start, goal):
        if self.blocked[start] or self.blocked[goal]:
            return None
        pf = self._tcod.Pathfinder(self.graph)
        pf.add_root(start)
        path = pf.path_to(goal)
        # path_to runs from the root to the goal; with no path it is the goal alone.
        if len(path) == 0 or tuple(path[0]) != tuple(start) or tuple(path[-1]) != tuple(goal):
            return None
        return [tuple(p) for p in path.tolist()]


class _Networkx:
    name = "networkx"

    def __init__(self, blocked):
        import networkx as nx

        self._nx = nx
        rows, cols = blocked.shape
        graph = nx.Graph()
        free = np.argwhere(~blocked)
        graph.add_nodes_from(map(tuple, free.tolist()))
        for r, c in free.tolist():
            for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
                nr, nc = r + dr, c + dc
                if not (0 <= nr < rows and 0 <= nc < cols) or blocked[nr, nc]:
                    continue
                if dr and dc and (blocked[r, nc] or blocked[nr, c]):
                    continue
                graph.add_edge((r, c), (nr, nc), weight=SQRT2 if dr and dc else 1.0)
        self.graph = graph
        self.blocked = blocked

    def __call__(self, start, goal):
        if self.blocked[start] or self.blocked[goal]:
            return None

        try:
            return self._nx.astar_path(self.graph, start, goal, heuristic=_octile, weight="weight")
        except self._nx.NetworkXNoPath:
            return None


class _Heapq:
    """The planner module's plain heapq A*, ``a_star(blocked, start, goal)``."""

    name = "heapq"

    def __init__(self, blocked, a_star):
        self.blocked = blocked
        self.a_star = a_star

    def __call__(self, start, goal):
        return self.a_star(self.blocked, start, goal)


def _shift(a: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """out[r, c] = a[r + dr, c + dc], False outside."""
    out = np.zeros_like(a)
    rows, cols = a.shape
    out[max(0, -dr):rows - max(0, dr), max(0, -dc):cols - max(0, dc)] = \
        a[max(0, dr):rows - max(0, -dr) or None, max(0, dc):cols - max(0, -dc) or None]
    return out


def available_peers(astar=None) -> dict:
    """The peers this installation can run: {name: its constructor, taking the blocked cells}.
    heapq when the planner module `astar` (default the reference's) has the plain A* ``a_star``;
    tcod and networkx when they are installed."""
    if astar is None:
        from mbot_lab.components import REFERENCE

        astar = REFERENCE.load("planning.astar")
    peers = {}
    if callable(getattr(astar, "a_star", None)):
        peers["heapq"] = lambda blocked: _Heapq(blocked, astar.a_star)
    try:
        import tcod.path  # noqa: F401
        peers["tcod"] = _Tcod
    except ImportError:
        pass
    try:
        import networkx  # noqa: F401
        peers["networkx"] = _Networkx
    except ImportError:
        pass
    return peers


def one_shot_benchmark(folder: Path, repeats: int = 7, registry=None) -> dict | None:
    """``plan_cells`` on a fresh grid per call vs tcod's set-up + search, and a prepared
    `CellSearch` vs tcod's search, over the BotLab cases with a path (see the module docstring);
    None without tcod or without the planner module's ``plan_cells``."""
    from mbot_lab.components import REFERENCE

    astar = (registry or REFERENCE).load("planning.astar")
    plan_cells, CellSearch = getattr(astar, "plan_cells", None), getattr(astar, "CellSearch", None)
    if plan_cells is None or CellSearch is None or "tcod" not in available_peers(astar):
        return None

    def median_ms(fn) -> float:   # CPU time, as the grader's and the report's timings
        return timing.median_ms(fn, max(1, repeats))

    rows = []
    for grid, _, _, blocked, cases in botlab_cell_cases(folder, registry=registry):
        setup = median_ms(lambda: _Tcod(blocked))
        tcod = _Tcod(blocked)
        prepared = CellSearch(blocked)
        for number, s, g, _ in cases:
            if plan_cells(blocked, s, g) is None:
                continue
            prepared.path(s, g)   # its tables, once
            rows.append({"case": f"{grid}#{number}",
                         "plan_cells_ms": median_ms(lambda: plan_cells(blocked, s, g)),
                         "tcod_setup_search_ms": setup + median_ms(lambda: tcod(s, g)),
                         "prepared_ms": median_ms(lambda: prepared.path(s, g)),
                         "tcod_search_ms": median_ms(lambda: tcod(s, g))})
    if not rows:
        return None
    med = {key: statistics.median(r[key] for r in rows)
           for key in ("plan_cells_ms", "tcod_setup_search_ms", "prepared_ms", "tcod_search_ms")}
    return {"cases": len(rows), **{f"median_{k}": v for k, v in med.items()},
            "one_shot_over_tcod": med["plan_cells_ms"] / med["tcod_setup_search_ms"],
            "prepared_over_tcod_search": med["prepared_ms"] / med["tcod_search_ms"],
            "targets": {"one_shot_at_most_tcod": med["plan_cells_ms"] <= med["tcod_setup_search_ms"],
                        "prepared_at_most_0.2x_tcod": med["prepared_ms"] <= 0.2 * med["tcod_search_ms"]},
            "per_case": rows}


def peer_benchmark(folder: Path, repeats: int = 7, slow_repeats: int = 1, registry=None) -> dict:
    from mbot_lab.components import REFERENCE

    registry = registry or REFERENCE
    astar = registry.load("planning.astar")
    peers = available_peers(astar)
    names = ["ours"] + [n for n in ("tcod", "networkx", "heapq") if n in peers]
    missing = [n for n in ("tcod", "networkx", "heapq") if n not in peers]
    times = {n: {} for n in names}       # name -> {(grid, case): median seconds}
    setup = {n: {} for n in names}
    lengths = {n: {} for n in names}
    exists = {}
    free_ends = set()
    for grid, occupancy, distances, blocked, cases in botlab_cell_cases(folder, registry=registry):
        runner = None
        for name in names:
            runner = None
            gc.collect()   # freeing the previous peer's graph (networkx: ~1 s) is not this one's setup
            t0 = time.perf_counter()
            runner = (_Ours(astar, occupancy, distances, 0.1, registry) if name == "ours"
                      else peers[name](blocked))
            setup[name][grid] = (time.perf_counter() - t0) * 1e3
            n_rep = repeats if name in ("ours", "tcod") else slow_repeats
            for number, s, g, should in cases:
                samples = []
                for _ in range(max(1, n_rep)):
                    t0 = time.perf_counter()
                    path = runner(s, g)
                    samples.append(time.perf_counter() - t0)
                key = (grid, number)
                times[name][key] = statistics.median(samples)
                lengths[name][key] = path_length(path) if path is not None else None
                exists[key] = should
                if not (blocked[s] or blocked[g]):
                    free_ends.add(key)
    found = {k for k, v in lengths["ours"].items() if v is not None}
    failed = set(lengths["ours"]) - found
    # failed cases that need a search (start and goal free): the ones the report's Table VII is about.
    searched = {k for k in failed if k in free_ends}
    table = {}
    for name in names:
        ok_t = [times[name][k] for k in sorted(found)]
        fail_t = [times[name][k] for k in sorted(failed)]
        per_grid = {}
        for grid in dict.fromkeys(k[0] for k in times[name]):
            vals = [times[name][k] for k in times[name] if k[0] == grid and k in found]
            if vals:
                per_grid[grid] = statistics.median(vals) * 1e3
        mismatch = max((abs(lengths[name][k] - lengths["ours"][k]) if lengths[name][k] is not None
                        and lengths["ours"][k] is not None else
                        (0.0 if lengths[name][k] is lengths["ours"][k] else math.inf))
                       for k in lengths["ours"])
        # "cold": as if every query came with a new map, so paying the per-grid preparation too.
        cold = [setup[name][k[0]] + times[name][k] * 1e3 for k in sorted(found)]
        table[name] = {
            "median_found_ms": statistics.median(ok_t) * 1e3 if ok_t else None,
            "cold_median_found_ms": statistics.median(cold) if cold else None,
            "median_failed_ms": statistics.median(fail_t) * 1e3 if fail_t else None,
            "median_all_ms": statistics.median(ok_t + fail_t) * 1e3,
            "per_grid_median_found_ms": per_grid,
            "failed_ms": {f"{k[0]}#{k[1]}": times[name][k] * 1e3 for k in sorted(failed)},
            "failed_searched_ms": {f"{k[0]}#{k[1]}": times[name][k] * 1e3 for k in sorted(searched)},
            "setup_ms": setup[name],
            "max_length_difference_to_ours": mismatch,
        }
    ours = table["ours"]
    ratios = {}
    for name in names[1:]:
        peer = table[name]
        ratios[name] = {
            "ours_over_peer_found": ours["median_found_ms"] / peer["median_found_ms"],
            "peer_over_ours_found": peer["median_found_ms"] / ours["median_found_ms"],
            "ours_over_peer_found_cold": ours["cold_median_found_ms"] / peer["cold_median_found_ms"],
            "ours_over_peer_failed_searched_max": max(
                (times["ours"][k] / times[name][k] for k in searched), default=None),
            "ours_over_peer_failed_all_max": max(
                ours["failed_ms"][k] / peer["failed_ms"][k] for k in ours["failed_ms"]),
        }
    correct = all(v is not None for k, v in lengths["ours"].items() if exists[k]) and \
        all(v is None for k, v in lengths["ours"].items() if not exists[k])
    targets = {}
    if "tcod" in ratios:
        targets["found_at_most_1.5x_tcod"] = ratios["tcod"]["ours_over_peer_found"] <= 1.5
        targets["failed_no_slower_than_tcod"] = ratios["tcod"]["ours_over_peer_failed_searched_max"] <= 1.0
    for name in ("networkx", "heapq"):
        if name in ratios:
            targets[f"found_2x_faster_than_{name}"] = ratios[name]["peer_over_ours_found"] >= 2.0
    return {"cases": len(found) + len(failed), "found": len(found), "failed": len(failed),
            "ours_matches_should_exist": correct, "repeats": repeats, "slow_repeats": slow_repeats,
            "skipped_peers": missing, "planners": table, "ratios": ratios, "targets": targets}
