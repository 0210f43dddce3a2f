"""Planning benchmark: MovingAI optimality and speed, and `plan_cells` side by side with known planners.

``mbot-lab bench planning [--movingai DIR] [--repeats N] [--json]`` prints JSON with:

- ``movingai``: per map, the scenarios run, how many returned a path of the optimal length (within
  1e-3 of the .scen value), the worst error, and the median / max time of `plan_cells`'s search
  (`mbot_lab.planning.jps.CellSearch`, its per-grid index prepared once per map).
- ``peers``: the BotLab A* cases (robot radius 0.1 m applied as blocked cells) planned by
  `plan_cells` and by tcod's Pathfinder on a CustomGraph, networkx.astar_path and the plain heapq A*
  of the reference (`mbot_lab.planning.astar.a_star`),
  all with the same semantics (8-connected, octile, no corner cutting). Every planner gets its
  per-grid preparation done once before timing (our precomputed index, tcod's graph, networkx's
  graph); those times are reported apart as ``setup_ms``, and ``cold_median_found_ms`` adds them to
  every query (a new map for every plan). Per planner: the median time over the
  cases with a path and over the cases without, per-grid medians, the failed-case times, and the
  ratios to ours. Peers that are not installed (``pip install mbot-lab[bench]``) are skipped.
"""

from __future__ import annotations

import argparse
import gc
import math
import statistics
import time
from pathlib import Path

import numpy as np

from mbot_lab.commands._options import number, print_json
from mbot_lab.errors import MbotLabError
from mbot_lab.paths import ASTAR, MOVINGAI
from mbot_lab.planning.astar import a_star
from mbot_lab.planning.grid_graph import MOVES, SQRT2, octile_distance

NAME = "planning"
HELP = "A* optimality (MovingAI) and speed against peers"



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


def run(args: argparse.Namespace) -> int:
    out = {"movingai": movingai_benchmark(Path(args.movingai))}
    if not args.no_peers:
        out["peers"] = peer_benchmark(Path(args.astar), args.repeats, args.slow_repeats)
    print_json(out)
    return 0


# -- MovingAI ------------------------------------------------------------------------------------


def movingai_benchmark(folder: Path, tolerance: float = 1e-3) -> dict:
    from mbot_lab.planning.astar import path_length
    from mbot_lab.planning.jps import CellSearch
    from mbot_lab.planning.movingai import read_map, read_scenarios

    scen_files = sorted(folder.glob("*.scen"))
    if not scen_files:
        raise MbotLabError(f"{folder}: no MovingAI .scen files")
    maps = {}
    total = optimal = 0
    for scen in scen_files:
        scenarios = read_scenarios(scen)
        for name in sorted({s.map_name for s in scenarios}):
            search = CellSearch(read_map(folder / name))   # the per-grid index, outside the timing
            search.tables
            times, errors, failures = [], [], []
            for s in (s for s in scenarios if s.map_name == name):
                t0 = time.perf_counter()
                path = search.path(s.start, s.goal)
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


def botlab_cell_cases(folder: Path, robot_radius: float = 0.1):
    """Per BotLab grid: the blocked cells (obstacle distance ≤ radius) and the cases as cells.

    A case whose start or goal lies outside the grid has no cell problem and is left out (the
    planner in metres answers it before any search).
    """
    from mbot_lab.planning.botlab_cases import GRIDS, grid_path, read_cases
    from mbot_lab.planning.obstacle_distance import obstacle_distances
    from mbot_lab.slam.occupancy_grid import OccupancyGrid

    out = []
    for name in GRIDS:
        grid = OccupancyGrid.read(grid_path(name, folder))
        blocked = obstacle_distances(grid) <= robot_radius
        cases = []
        for case in read_cases(name, folder):
            cells = []
            for x, y in (case.start, case.goal):
                cx, cy = grid.world_to_cell(x, y)
                cells.append((cy, cx) if grid.contains(cx, cy) else None)
            if None not in cells:
                cases.append((case.number, cells[0], cells[1], case.should_exist))
        out.append((name, blocked, cases))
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
            return self._nx.astar_path(self.graph, start, goal, heuristic=octile_distance,
                                       weight="weight")
        except self._nx.NetworkXNoPath:
            return None


class _Heapq:
    name = "heapq"

    def __init__(self, blocked):
        self.blocked = blocked

    def __call__(self, start, goal):
        return a_star(self.blocked, start, goal)


class _Ours:
    name = "ours"

    def __init__(self, blocked):
        from mbot_lab.planning.jps import CellSearch

        self.search = CellSearch(blocked)   # the per-grid index: components and jump tables
        self.search.tables

    def __call__(self, start, goal):
        return self.search.path(start, goal)


def _shift(a: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """out[r, c] = a[r + dr, c + dc], False outside."""
    out = np.zeros_like(a)
    rows, cols = a.shape
    out[max(0, -dr):rows - max(0, dr), max(0, -dc):cols - max(0, dc)] = \
        a[max(0, dr):rows - max(0, -dr) or None, max(0, dc):cols - max(0, -dc) or None]
    return out


def available_peers() -> dict:
    peers = {"heapq": _Heapq}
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


def peer_benchmark(folder: Path, repeats: int = 7, slow_repeats: int = 1) -> dict:
    from mbot_lab.planning.astar import path_length

    peers = available_peers()
    names = ["ours"] + [n for n in ("tcod", "networkx", "heapq") if n in peers]
    missing = [n for n in ("tcod", "networkx") if n not in peers]
    times = {n: {} for n in names}       # name -> {(grid, case): median seconds}
    setup = {n: {} for n in names}
    lengths = {n: {} for n in names}
    exists = {}
    free_ends = set()
    for grid, blocked, cases in botlab_cell_cases(folder):
        runner = None
        for name in names:
            runner = None
            gc.collect()   # freeing the previous peer's graph (networkx: ~1 s) is not this one's setup
            t0 = time.perf_counter()
            runner = _Ours(blocked) if name == "ours" else peers[name](blocked)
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
