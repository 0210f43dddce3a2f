"""Run the simulated MBot headless: drive the world's route (or stand still) for a while and
optionally record every channel — TRUE_POSE included — to an LCM log that `mbot-lab log info`
and `mbot-lab replay` read.

    mbot-lab sim --world obstacles --seed 0 --duration 120 --record obstacles.log
"""

from __future__ import annotations

import argparse
import time

from mbot_lab.bus import Bus
from mbot_lab.commands._options import add_stack_options, print_json
from mbot_lab.errors import MbotLabError

NAME = "sim"
HELP = "run the simulated MBot headless (drive the world's route, record an LCM log)"


def configure(parser: argparse.ArgumentParser) -> None:
    from mbot_lab.sim.options import add_sim_options

    add_sim_options(parser)
    parser.add_argument("--duration", type=float, default=30.0, metavar="S",
                        help="simulated seconds (default: 30)")
    parser.add_argument("--record", metavar="LOG", help="write every channel to this LCM log")
    parser.add_argument("--drive", choices=("route", "still"), default=None,
                        help="follow the world's route with the motion controller on odometry "
                             "(default when the world has one), or stand still")
    parser.add_argument("--no-lidar", action="store_true", help="switch the lidar off")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    add_stack_options(parser)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from mbot_lab.control.motion_node import MotionControllerNode
    from mbot_lab.sim.recorder import Recorder
    from mbot_lab.sim.routes import route_path, to_start_frame
    from mbot_lab.sim.options import sim_kwargs
    from mbot_lab.sources.sim import SimSource

    if args.duration <= 0:
        raise MbotLabError(f"--duration must be positive, got {args.duration}")
    sim = SimSource(args.world, lidar=not args.no_lidar, **sim_kwargs(args))
    bus = Bus()
    sim.attach(bus)
    drive = args.drive or ("route" if len(sim.world.route) else "still")
    if drive == "route" and not len(sim.world.route):
        raise MbotLabError(f"world {sim.world.name!r} has no route to drive (use --drive still)")
    recorder = Recorder(bus, args.record, lambda: sim.utime, sim.robot.gyro_units) \
        if args.record else None
    node = lap = None
    if drive == "route":
        node = MotionControllerNode(bus, registry=sim.registry)
        lap = to_start_frame(route_path(sim.world.route), sim.start_pose)
        node.follow(lap)
    end = int(round(args.duration * 1e6))
    laps = 0
    start = time.perf_counter()
    try:
        while sim.utime < end and sim.step():
            if node is not None and node.done:
                laps += 1
                node.follow(lap)
    finally:
        if recorder is not None:
            recorder.close()
        sim.close()
    wall = time.perf_counter() - start
    truth = sim.true_pose
    summary = {
        "world": sim.world.name, "seed": sim.seed, "drive": drive, "lidar": not args.no_lidar,
        "sim_time_s": sim.utime * 1e-6, "wall_s": round(wall, 3),
        "realtime_factor": round(sim.utime * 1e-6 / wall, 1) if wall > 0 else None,
        "laps": laps,
        "true_pose": {"x": truth.x, "y": truth.y, "theta": truth.theta},
        "odometry_drift_m": sim.odometry_pose.distance_to(truth),
        "messages": dict(sorted(bus.counts.items())),
        "record": args.record, "events": recorder.count if recorder else 0,
    }
    if args.json:
        print_json(summary)
    else:
        print(f"sim:{summary['world']} seed {summary['seed']}: {summary['sim_time_s']:.1f} s simulated "
              f"in {wall:.2f} s ({summary['realtime_factor']}x), drive={drive}, laps={laps}")
        print(f"  true pose ({truth.x:.3f}, {truth.y:.3f}, {truth.theta:.3f}), odometry drift "
              f"{summary['odometry_drift_m'] * 1000:.1f} mm")
        if recorder:
            print(f"  wrote {recorder.count} events to {args.record}")
    return 0
