"""Run the simulated MBot headless: drive the world's route (or stand still) for a while and
optionally record every channel — TRUE_POSE included — to an LCM log that `mbot-lab log info`
and `mbot-lab replay` read.

    mbot-lab sim --world obstacles --seed 0 --duration 120 --record obstacles.log
    mbot-lab sim --world small-dungeon --task explore --seed 0 --json

`--task explore` runs the full stack (SLAM, exploration, A*, motion controller) until exploration
ends or the time limit (`--duration`, default 6000 s: large-dungeon takes 3700–5300 s).
Both are experiments: `mbot_lab.experiments.drive_route` and `mbot_lab.experiments.exploration`.
"""

from __future__ import annotations

import argparse
import dataclasses

from mbot_lab.commands._options import (EXPLORATION, PICO, SLAM, add_sim_options, add_stack_options,
                                        components, field_number, number, print_components, print_json,
                                        registry_from_args, sim_kwargs)
from mbot_lab.config import LidarConfig
from mbot_lab.errors import MbotLabError

NAME = "sim"
HELP = "run the simulator headless, record an LCM log"
USES = PICO + ("control.motion",)
EXPLORE_USES = tuple(dict.fromkeys(USES + SLAM + EXPLORATION))  # --task explore: the full stack
EXPLORE_IGNORES = ("record", "drive", "no_lidar", "lidar_rate", "world_odometry", "calibration",
                   "gyrodometry", "no_noise", "preset", "robot_config")


def configure(parser: argparse.ArgumentParser) -> None:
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
    add_stack_options(parser, uses=USES)


def run(args: argparse.Namespace) -> int:
    from mbot_lab.experiments.drive_route import drive_route
    from mbot_lab.sim.worlds import load_world

    if args.task == "explore":
        return _explore(args)
    kwargs = sim_kwargs(args)
    if args.lidar_rate is not None:
        robot = kwargs["robot"]
        kwargs["robot"] = robot.replace(lidar=dataclasses.replace(robot.lidar, rate_hz=args.lidar_rate))
    world = load_world(args.world)
    drive = args.drive or ("route" if len(world.route) else "still")
    if drive == "route" and not len(world.route):
        raise MbotLabError(f"world {world.name!r} has no route to drive (use --drive still)")
    result = drive_route(world, duration_s=30.0 if args.duration is None else args.duration,
                         still=drive == "still", lidar=not args.no_lidar, record=args.record,
                         world_odometry=args.world_odometry, **kwargs)
    wall = result["wall_s"]
    summary = {key: result[key] for key in ("world", "seed", "drive", "lidar", "sim_time_s")}
    summary.update(wall_s=round(wall, 3),
                   realtime_factor=round(result["sim_time_s"] / wall, 1) if wall > 0 else None,
                   **{key: result[key] for key in ("laps", "true_pose", "odometry_drift_m", "messages")},
                   record=args.record, events=result["events"],
                   components=components(args, kwargs["registry"]))
    if args.json:
        print_json(summary)
    else:
        print_components(args, kwargs["registry"])
        truth = summary["true_pose"]
        print(f"sim:{summary['world']} seed {summary['seed']}: {summary['sim_time_s']:.1f} s simulated "
              f"in {wall:.2f} s ({summary['realtime_factor']}x), drive={drive}, laps={summary['laps']}")
        print(f"  true pose ({truth['x']:.3f}, {truth['y']:.3f}, {truth['theta']:.3f}), odometry drift "
              f"{summary['odometry_drift_m'] * 1000:.1f} mm")
        if args.record:
            print(f"  wrote {summary['events']} events to {args.record}")
    return 0


def _explore(args: argparse.Namespace) -> int:
    from mbot_lab.experiments.exploration import run_exploration

    limit = 6000.0 if args.duration is None else args.duration
    ignored = [f"--{dest.replace('_', '-')}" for dest in EXPLORE_IGNORES if getattr(args, dest, None)]
    if ignored:
        raise MbotLabError(f"--task explore runs the simulator's default robot and takes no "
                           f"{', '.join(ignored)}")
    registry = registry_from_args(args, uses=EXPLORE_USES)
    result = run_exploration(args.world, seed=args.seed, time_limit_s=limit, registry=registry)
    if args.json:
        print_json({**result, "components": components(args, registry)})
    else:
        print_components(args, registry)
        print(f"explore {result['world']} seed {result['seed']}: explored "
              f"{result['explored_fraction'] * 100:.1f} %, return error "
              f"{result['return_error_m'] * 100:.1f} cm, {result['sim_time_s']:.0f} s simulated "
              f"in {result['wall_s']:.0f} s, {result['distance_m']:.1f} m driven")
    return 0
