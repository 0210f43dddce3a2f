"""Run the BotLab A* test (`astar_test`): the six grids and their `*_poses.txt` cases.

A case passes when the planner finds a path exactly when the case says one exists, and every pose
of the path, and every point between consecutive poses, keeps the robot radius (0.1 m) from
obstacles. Each case is planned --repeats times; the report's two timing tables (successful and
failed attempts: min, mean, max, median, std in µs per grid) are printed. The map's preparation
(obstacle distances, cost graph: the course's setMap) is timed apart.

Examples:
    mbot-lab plan-test
    mbot-lab plan-test maze narrow --repeats 20 --json
    mbot-lab plan-test --student planning.astar
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from mbot_lab.commands._options import add_stack_options, print_json, registry_from_args
from mbot_lab.errors import MbotLabError
from mbot_lab.paths import ASTAR

NAME = "plan-test"
HELP = "the BotLab A* test cases and their timing tables"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("grids", nargs="*", metavar="GRID",
                        help="grids to run (empty filled narrow wide convex maze; default all)")
    parser.add_argument("--repeats", type=int, default=5, help="plans per case (default 5)")
    parser.add_argument("--dir", default=str(ASTAR), help="folder of the grids (default worlds/astar)")
    parser.add_argument("--robot-radius", type=float, default=0.1, help="robot radius [m] (0.1)")
    parser.add_argument("--wall-weight", type=float, default=None,
                        help="weight of the wall cost term (default: the planner's; 0 = shortest)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_stack_options(parser)


def run(args: argparse.Namespace) -> int:
    report = run_tests(args.grids or None, repeats=args.repeats, folder=Path(args.dir),
                       robot_radius=args.robot_radius, wall_weight=args.wall_weight,
                       registry=registry_from_args(args))
    if args.json:
        print_json(report)
    else:
        print(format_report(report))
    return 0 if report["passed"] == report["total"] else 1


def run_tests(grids=None, *, repeats: int = 5, folder: Path = ASTAR, robot_radius: float = 0.1,
              wall_weight: float | None = None, registry=None) -> dict:
    """Run the cases; returns {"passed", "total", "cases", "successful", "failed", "setup_ms"}."""
    from dataclasses import replace

    from mbot_lab.components import REFERENCE
    from mbot_lab.planning.astar import path_is_safe
    from mbot_lab.planning.botlab_cases import GRIDS, grid_path, read_cases
    from mbot_lab.planning.obstacle_distance import obstacle_distances
    from mbot_lab.slam.occupancy_grid import OccupancyGrid

    registry = registry or REFERENCE
    astar = registry.load("planning.astar")
    grids = list(grids or GRIDS)
    unknown = [g for g in grids if g not in GRIDS]
    if unknown:
        raise MbotLabError(f"unknown grid {unknown[0]!r}; grids: {', '.join(GRIDS)}")
    if repeats < 1:
        raise MbotLabError("--repeats must be at least 1")
    params = astar.PlannerParams(robot_radius=robot_radius)
    if wall_weight is not None:
        params = replace(params, wall_weight=wall_weight)
    cases_out, ok_times, fail_times, setup = [], {}, {}, {}
    for name in grids:
        grid = OccupancyGrid.read(grid_path(name, folder))
        cases = read_cases(name, folder)
        true_distances = obstacle_distances(grid)  # the check never trusts the planner's own
        t0 = time.perf_counter()
        planner = astar.Planner(grid, params, registry=registry)
        if hasattr(planner, "prepare"):
            planner.prepare()
        setup[name] = (time.perf_counter() - t0) * 1e3
        for case in cases:
            samples, result = [], None
            for _ in range(repeats):
                t0 = time.perf_counter()
                result = planner.plan(case.start, case.goal)
                samples.append(time.perf_counter() - t0)
            found = bool(result.ok)
            safe = found and path_is_safe(result.poses, grid, true_distances, robot_radius)
            passed = (found == case.should_exist) and (safe or not found)
            (ok_times if found else fail_times).setdefault(name, []).extend(samples)
            cases_out.append({
                "grid": name, "case": case.number, "start": list(case.start),
                "goal": list(case.goal), "should_exist": case.should_exist, "found": found,
                "reason": result.reason, "safe": safe if found else None, "passed": passed,
                "poses": int(len(result.poses)) if found else 0,
                "length_m": _length(result.poses) if found else None,
                "median_us": statistics.median(samples) * 1e6,
            })
    return {"passed": sum(c["passed"] for c in cases_out), "total": len(cases_out),
            "robot_radius": robot_radius, "repeats": repeats, "wall_weight": params.wall_weight,
            "successful": _table(ok_times, grids), "failed": _table(fail_times, grids),
            "setup_ms": setup, "cases": cases_out}


def _length(poses) -> float:
    import numpy as np

    return float(np.hypot(*np.diff(poses[:, :2], axis=0).T).sum())


def _table(times: dict, grids) -> dict:
    out = {}
    for name in grids:
        t = [s * 1e6 for s in times.get(name, [])]
        out[name] = None if not t else {
            "attempts": len(t), "min": min(t), "mean": statistics.fmean(t), "max": max(t),
            "median": statistics.median(t), "std": statistics.pstdev(t)}
    return out


def format_report(report: dict) -> str:
    lines = []
    for c in report["cases"]:
        mark = "PASS" if c["passed"] else "FAIL"
        what = (f"path of {c['poses']} poses, {c['length_m']:.2f} m" if c["found"]
                else f"no path ({c['reason']})")
        lines.append(f"{mark} {c['grid']:>6} #{c['case']}  expect {'path' if c['should_exist'] else 'none':4}"
                     f"  {what}{'' if c['safe'] in (None, True) else ', UNSAFE'}")
    for title, key in (("Successful planning attempts", "successful"),
                       ("Failed planning attempts", "failed")):
        lines += ["", f"{title} (µs)",
                  f"{'grid':>8} {'n':>4} {'min':>10} {'mean':>10} {'max':>10} {'median':>10} {'std':>10}"]
        for name, row in report[key].items():
            if row is None:
                lines.append(f"{name:>8} {0:>4} {'-':>10} {'-':>10} {'-':>10} {'-':>10} {'-':>10}")
            else:
                lines.append(f"{name:>8} {row['attempts']:>4} {row['min']:>10.1f} {row['mean']:>10.1f} "
                             f"{row['max']:>10.1f} {row['median']:>10.1f} {row['std']:>10.1f}")
    lines += ["", "map preparation (ms): " + ", ".join(f"{k} {v:.1f}" for k, v in report["setup_ms"].items()),
              f"{report['passed']}/{report['total']} cases passed"]
    return "\n".join(lines)
