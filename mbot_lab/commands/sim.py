"""Run the simulated MBot headless: drive the world's route (or stand still) for a while and
optionally record every channel — TRUE_POSE included — to an LCM log that `mbot-lab log info`
and `mbot-lab replay` read.

    mbot-lab sim --world obstacles --seed 0 --duration 120 --record obstacles.log
    mbot-lab sim --world small-dungeon --task explore --seed 0 --json

`--task explore` runs the full stack (SLAM, exploration, A*, motion controller) until exploration
ends or the time limit (`--duration`, default 6000 s: large-dungeon takes 3700–5300 s): `mbot_lab.planning.explore_sim`.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from mbot_lab.bus import Bus
from mbot_lab.commands._options import add_stack_options, field_number, number, print_json
from mbot_lab.config import LidarConfig
from mbot_lab.errors import MbotLabError

NAME = "sim"
HELP = "run the simulator headless, record an LCM log"
EXPLORE_IGNORES = ("record", "drive", "no_lidar", "lidar_rate", "world_odometry", "calibration",
                   "gyrodometry", "no_noise", "preset", "robot_config")


def configure(parser: argparse.ArgumentParser) -> None:
    from mbot_lab.sim.options import add_sim_options

    add_sim_options(parser)
    parser.add_argument("--task", choices=("drive", "explore"), default="drive",
                        help="drive: the route or stand still (default); explore: the full stack "
                             "explores and returns home")
    parser.add_argument("--duration", type=number(float, min=0, min_open=True), default=None, metavar="S",
                        help="simulated seconds (default: 30; explore: the time limit, 6000)")
    parser.add_argument("--record", metavar="LOG", help="write every channel to this LCM log")
    parser.add_argument("--drive", choices=("route", "still"), default=None,
                        help="follow the world's route with the motion controller on odometry "
                             "(default when the world has one), or stand still")
    parser.add_argument("--no-lidar", action="store_true", help="switch the lidar off")
    parser.add_argument("--lidar-rate", type=field_number(LidarConfig, "rate_hz"), metavar="HZ",
                        default=None, help="lidar revolutions per second (RPLidar A1: 5.5 default, "
                        "up to 10)")
    parser.add_argument("--world-odometry", action="store_true",
                        help="start ODOMETRY at the start pose (world frame) instead of the origin")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    add_stack_options(parser)


def run(args: argparse.Namespace) -> int:
    from mbot_lab.control.motion_node import MotionControllerNode
    from mbot_lab.sim.options import sim_kwargs
    from mbot_lab.sim.recorder import Recorder
    from mbot_lab.sim.routes import route_path, to_start_frame
    from mbot_lab.sources.sim import SimSource

    if args.task == "explore":
        return _explore(args)
    args.duration = 30.0 if args.duration is None else args.duration
    kwargs = sim_kwargs(args)
    if args.lidar_rate is not None:
        robot = kwargs["robot"]
        kwargs["robot"] = robot.replace(lidar=dataclasses.replace(robot.lidar, rate_hz=args.lidar_rate))
    sim = SimSource(args.world, lidar=not args.no_lidar, world_odometry=args.world_odometry, **kwargs)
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
        lap = to_start_frame(route_path(sim.world.route), sim.odometry_origin)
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


def _explore(args: argparse.Namespace) -> int:
    from mbot_lab.commands._options import registry_from_args
    from mbot_lab.planning.explore_sim import run_exploration

    limit = 6000.0 if args.duration is None else args.duration
    ignored = [f"--{dest.replace('_', '-')}" for dest in EXPLORE_IGNORES if getattr(args, dest, None)]
    if ignored:
        raise MbotLabError(f"--task explore runs the simulator's default robot and takes no "
                           f"{', '.join(ignored)}")
    result = run_exploration(args.world, seed=args.seed, time_limit_s=limit,
                             registry=registry_from_args(args))
    if args.json:
        print_json(result)
    else:
        print(f"explore {result['world']} seed {result['seed']}: explored "
              f"{result['explored_fraction'] * 100:.1f} %, return error "
              f"{result['return_error_m'] * 100:.1f} cm, {result['sim_time_s']:.0f} s simulated "
              f"in {result['wall_s']:.0f} s, {result['distance_m']:.1f} m driven")
    return 0
