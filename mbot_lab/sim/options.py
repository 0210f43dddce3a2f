"""Command-line options shared by the commands that run the simulator (sim, calibrate, step-test,
drive-square, bench sim)."""

from __future__ import annotations

import argparse

from mbot_lab.sim.noise import SimNoise

__all__ = ["add_sim_options", "noise_from_args", "sim_kwargs"]


def add_sim_options(parser: argparse.ArgumentParser, *, world: str = "convex", calibration: bool = True,
                    gyrodometry: bool = True) -> None:
    """--world, --seed, --no-noise, and --calibration / --gyrodometry for the commands whose runs
    they change (a command that would ignore one does not offer it)."""
    from mbot_lab.commands._options import SEED

    group = parser.add_argument_group("simulator")
    group.add_argument("--world", default=world,
                       help=f"world name (see worlds/README.md), .world or .map file (default: {world})")
    group.add_argument("--seed", type=SEED, default=0, help="seed of every random effect (default: 0)")
    if calibration:
        group.add_argument("--calibration", metavar="TOML", default=None,
                           help="motor calibration file for the wheel-speed controller "
                                "(from `mbot-lab calibrate`; default: the nominal model)")
    if gyrodometry:
        group.add_argument("--gyrodometry", action="store_true",
                           help="the simulated Pico integrates odometry with the gyro (Algorithm 1)")
    group.add_argument("--no-noise", action="store_true",
                       help="exact sensors and wheels (the motors stay mismatched)")


def noise_from_args(args: argparse.Namespace) -> SimNoise:
    return SimNoise.none() if getattr(args, "no_noise", False) else SimNoise()


def sim_kwargs(args: argparse.Namespace) -> dict:
    """Keyword arguments of SimSource from the options (robot and registry included; calibration
    and gyrodometry when the command offers them)."""
    from mbot_lab.commands._options import registry_from_args, robot_from_args

    kwargs = {"seed": args.seed, "robot": robot_from_args(args), "registry": registry_from_args(args),
              "noise": noise_from_args(args)}
    for key in ("calibration", "gyrodometry"):
        if hasattr(args, key):
            kwargs[key] = getattr(args, key)
    return kwargs
