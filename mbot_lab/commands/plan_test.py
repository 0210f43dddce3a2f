"""Run the BotLab A* test (`astar_test`): the six grids and their `*_poses.txt` cases.

A case passes when the planner finds a path exactly when the case says one exists, and the path
keeps the rules of `mbot_lab.planning.path_check`: it starts at the start and ends at the goal,
stays in free space (the robot radius, 0.1 m, from obstacles), its cells are a connected path
without cut corners, and it costs the optimum (a case whose optimum is not known is not held to
it, and says so). Each case is planned --repeats times; the report's
two timing tables (successful and failed attempts: min, mean, max, median, std in µs per grid) are
printed. The map's preparation (obstacle distances, cost graph: the course's setMap) is timed
apart. The experiment is `mbot_lab.experiments.plan_test`.

Examples:
    mbot-lab plan-test
    mbot-lab plan-test maze narrow --repeats 20 --json
    mbot-lab plan-test --student planning.astar
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mbot_lab.commands._options import (PLANNING, add_stack_options, components, number, print_components,
                                        print_json, registry_from_args)
from mbot_lab.experiments.plan_test import format_report, run_tests
from mbot_lab.paths import ASTAR

NAME = "plan-test"
HELP = "the BotLab A* test cases and their timing tables"
USES = PLANNING


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("grids", nargs="*", metavar="GRID",
                        help="grids to run (empty filled narrow wide convex maze; default all)")
    parser.add_argument("--repeats", type=number(int, min=1), default=5, help="plans per case (default 5)")
    parser.add_argument("--dir", default=str(ASTAR), help="folder of the grids (default worlds/astar)")
    parser.add_argument("--robot-radius", type=number(float, min=0), default=0.1,
                        help="robot radius [m] (0.1)")
    parser.add_argument("--wall-weight", type=number(float, min=0), default=None,
                        help="weight of the wall cost term (default: the planner's; 0 = shortest)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_stack_options(parser, uses=USES)


def run(args: argparse.Namespace) -> int:
    registry = registry_from_args(args)
    report = run_tests(args.grids or None, repeats=args.repeats, folder=Path(args.dir),
                       robot_radius=args.robot_radius, wall_weight=args.wall_weight,
                       registry=registry)
    if args.json:
        print_json({**report, "components": components(args, registry)})
    else:
        print_components(args, registry)
        print(format_report(report))
    return 0 if report["passed"] == report["total"] else 1
