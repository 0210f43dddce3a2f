"""Exploration benchmark on the simulator: the full stack explores a world and returns home.

``mbot-lab bench exploration [--world small-dungeon large-dungeon] [--seeds 0 1 2]
[--time-limit S] [--mode slam|mapping]`` runs `mbot_lab.experiments.exploration.run_exploration` for
every world and seed and prints JSON: each run's explored_fraction, mapped_free_fraction,
return_error_m, sim_time_s, wall_s, distance_m and final state, and per world whether every run
met the targets (≥ 95 % explored, back within 0.05 m of the start). ``--mode mapping`` uses the
true pose instead of the particle filter (exploration and control alone).
"""

from __future__ import annotations

import argparse

from mbot_lab.commands._options import (EXPLORATION, PARTICLES, PICO, SEED, SLAM, add_student_options,
                                        components, number, print_json, registry_from_args)

NAME = "exploration"
HELP = "exploration on the simulator: coverage, return error"
USES = tuple(dict.fromkeys(PICO + ("control.motion",) + SLAM + EXPLORATION))  # the full stack

TARGET_FRACTION = 0.95
TARGET_RETURN_M = 0.05


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", nargs="+", default=["small-dungeon"], help="worlds to explore")
    parser.add_argument("--seeds", nargs="+", type=SEED, default=[0], help="simulator seeds")
    parser.add_argument("--time-limit", type=number(float, min=0, min_open=True), default=6000.0, metavar="S",
                        help="simulated seconds per run (default 6000; large-dungeon needs 3700–5300)")
    parser.add_argument("--mode", choices=("slam", "mapping"), default="slam",
                        help="slam: the particle filter's pose; mapping: the true pose")
    parser.add_argument("--particles", type=PARTICLES, default=300)
    parser.add_argument("--json", action="store_true", help="JSON output (the default)")
    add_student_options(parser, uses=USES)


def run(args: argparse.Namespace) -> int:
    from mbot_lab.experiments.exploration import run_exploration

    registry = registry_from_args(args)
    runs, worlds = [], {}
    for world in args.world:
        for seed in args.seeds:
            r = run_exploration(world, seed, args.time_limit, registry=registry,
                                particles=args.particles, mode=args.mode)
            r["met_targets"] = (r["explored_fraction"] >= TARGET_FRACTION
                                and r["return_error_m"] <= TARGET_RETURN_M
                                and r["state"] == "completed")
            runs.append(r)
        mine = [r for r in runs if r["world"] == world]
        worlds[world] = {"runs": len(mine), "met_targets": sum(r["met_targets"] for r in mine),
                         "min_explored_fraction": min(r["explored_fraction"] for r in mine),
                         "max_return_error_m": max(r["return_error_m"] for r in mine)}
    print_json({"mode": args.mode, "time_limit_s": args.time_limit,
                "targets": {"explored_fraction": TARGET_FRACTION, "return_error_m": TARGET_RETURN_M},
                "worlds": worlds, "runs": runs, "components": components(args, registry)})
    return 0
