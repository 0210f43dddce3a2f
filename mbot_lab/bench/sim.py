"""Simulator speed: simulated seconds per wall second with the lidar on, the robot driving its
route with the motion controller (the stack's own load on the bus included).

    mbot-lab bench sim --json
"""

from __future__ import annotations

import argparse
import time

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
    from mbot_lab.bus import Bus
    from mbot_lab.control.motion_node import MotionControllerNode
    from mbot_lab.sim.routes import route_path, to_start_frame
    from mbot_lab.sources.sim import SimSource

    walls = []
    for _ in range(args.repeats):
        sim = SimSource(args.world, seed=args.seed, lidar=not args.no_lidar)
        bus = Bus()
        sim.attach(bus)
        node = MotionControllerNode(bus)
        lap = to_start_frame(route_path(sim.world.route), sim.odometry_origin) if len(sim.world.route) else None
        if lap is not None:
            node.follow(lap)
        end = int(round(args.duration * 1e6))
        start = time.perf_counter()
        while sim.utime < end:
            sim.step()
            if lap is not None and node.done:
                node.follow(lap)
        walls.append(time.perf_counter() - start)
    best = min(walls)
    steps = int(round(args.duration * 1e6)) // sim._dt_us
    print_json({
        "world": sim.world.name, "lidar": not args.no_lidar,
        "lidar_rate_hz": sim.robot.lidar.rate_hz, "lidar_beams": sim.robot.lidar.beams,
        "physics_hz": 1e6 / sim._dt_us, "sim_time_s": args.duration,
        "wall_s": round(best, 4), "wall_s_all": [round(w, 4) for w in walls],
        "realtime_factor": round(args.duration / best, 1),
        "steps_per_s": round(steps / best), "messages": dict(sorted(bus.counts.items())),
    })
    return 0
