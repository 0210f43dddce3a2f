"""The BotLab A* test (`astar_test`): every case of the six grids, planned, checked and timed.

``run_tests`` plans each case `repeats` times with the registry's planner and checks the last
result against the case (a path exactly when one should exist) and the rules of
`mbot_lab.planning.path_check`, measured with the reference planner on the same grid (never the
planner's own distances or costs). Timings go to the report's two tables (Tables VI and VII:
successful and failed attempts, min/mean/max/median/std µs per grid); the map's preparation
(the course's ``setMap``) is timed apart.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from mbot_lab.errors import MbotLabError
from mbot_lab.paths import ASTAR

__all__ = ["run_tests", "format_report"]


def run_tests(grids=None, *, repeats: int = 5, folder: Path = ASTAR, robot_radius: float = 0.1,
              wall_weight: float | None = None, registry=None, keep_paths: bool = False) -> dict:
    """Run the cases; returns {"passed", "total", "cases", "successful", "failed", "setup_ms"}.
    With `keep_paths` each case also holds its "path" ((N, 3) poses, empty when none was found)."""
    from dataclasses import replace

    from mbot_lab.components import REFERENCE
    from mbot_lab.planning import astar as reference_astar
    from mbot_lab.planning.botlab_cases import GRIDS, grid_path, read_cases
    from mbot_lab.planning.path_check import path_problem
    from mbot_lab.slam.occupancy_grid import OccupancyGrid

    registry = registry or REFERENCE
    astar = registry.load("planning.astar")
    folder = Path(folder)
    available = GRIDS if folder == Path(ASTAR) else tuple(sorted(
        p.stem for p in folder.glob("*.map") if (folder / f"{p.stem}_poses.txt").exists()))
    grids = list(grids or available)
    unknown = [g for g in grids if g not in available]
    if unknown:
        raise MbotLabError(f"unknown grid {unknown[0]!r}; grids: {', '.join(available)}")
    if repeats < 1:
        raise MbotLabError("--repeats must be at least 1")
    params = astar.PlannerParams(robot_radius=robot_radius)
    if wall_weight is not None:
        params = replace(params, wall_weight=wall_weight)
    cases_out, ok_times, fail_times, setup = [], {}, {}, {}
    for name in grids:
        grid = OccupancyGrid.read(grid_path(name, folder))
        cases = read_cases(name, folder)
        # the rules are measured with the reference planner, never with the planner's own
        checker = reference_astar.Planner(grid, params)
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
            problem = path_problem(result, checker, case.start, case.goal) if found else None
            passed = found == case.should_exist and problem is None
            (ok_times if found else fail_times).setdefault(name, []).extend(samples)
            cases_out.append({
                "grid": name, "case": case.number, "start": list(case.start),
                "goal": list(case.goal), "should_exist": case.should_exist, "found": found,
                "reason": result.reason, "problem": problem, "passed": passed,
                "poses": int(len(result.poses)) if found else 0,
                "length_m": _length(result.poses) if found else None,
                "median_us": statistics.median(samples) * 1e6,
            })
            if keep_paths:
                cases_out[-1]["path"] = result.poses if found else result.poses[:0]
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
                     f"  {what}{'' if not c['problem'] else ': the path ' + c['problem']}")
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
