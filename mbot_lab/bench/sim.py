"""Simulator speed: simulated seconds per wall second with the lidar on, the robot driving its
route with the motion controller (the stack's own load on the bus included): the experiment
`mbot_lab.experiments.drive_route`, timed.

    mbot-lab bench sim --json
"""

from __future__ import annotations

import argparse

from mbot_lab.commands._options import SEED, number, print_json

NAME = "sim"
HELP = "simulator real-time factor with the lidar on"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", default="convex", help="world (default: convex)")
    parser.add_argument("--duration", type=number(float, min=0, min_open=True), default=60.0, metavar="S",
                        help="simulated seconds per repeat (default 60)")
    parser.add_argument("--repeats", type=number(int, min=1), default=3,
                        help="repeats; the best is reported (default 3)")
    parser.add_argument("--seed", type=SEED, default=0)
    parser.add_argument("--no-lidar", action="store_true", help="without the lidar")
    parser.add_argument("--json", action="store_true", help="print JSON (always JSON)")


def run(args: argparse.Namespace) -> int:
    from mbot_lab.config import preset
    from mbot_lab.experiments.drive_route import drive_route
    from mbot_lab.sim.worlds import load_world

    world, robot = load_world(args.world), preset("mbot-classic")
    runs = [drive_route(world, args.seed, args.duration, still=not len(world.route), robot=robot,
                        lidar=not args.no_lidar) for _ in range(args.repeats)]
    walls = [r["wall_s"] for r in runs]
    best, last = min(walls), runs[-1]
    print_json({
        "world": world.name, "lidar": not args.no_lidar,
        "lidar_rate_hz": robot.lidar.rate_hz, "lidar_beams": robot.lidar.beams,
        "physics_hz": last["physics_steps"] / last["sim_time_s"], "sim_time_s": args.duration,
        "wall_s": round(best, 4), "wall_s_all": [round(w, 4) for w in walls],
        "realtime_factor": round(args.duration / best, 1),
        "steps_per_s": round(last["physics_steps"] / best), "messages": last["messages"],
    })
    return 0
