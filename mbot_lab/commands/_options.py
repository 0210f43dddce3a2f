"""What the commands share: the declared range of every numeric option (`number`), the options of
every command that runs the stack (robot description and student components) or the simulator
(`add_sim_options`, `sim_kwargs`), and strict JSON output (`print_json`)."""

from __future__ import annotations

import argparse
import json
import math
import sys

from mbot_lab.components import Registry
from mbot_lab.config import PRESETS, RobotConfig, field_range, load_robot_config
from mbot_lab.ranges import Range
from mbot_lab.sim.noise import SimNoise


class Number:
    """An argparse ``type=`` that reads a number and checks it against its declared `Range`; out of
    range, argparse reports "--particles must be an integer ≥ 1 (got 0)" (see `mbot_lab.cli.Parser`).
    """

    def __init__(self, range_: Range) -> None:
        self.range = range_
        self.__name__ = range_.kind.__name__  # argparse names the type in its own messages

    def __call__(self, text: str):
        try:
            return self.range.parse(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    def __repr__(self) -> str:
        return f"number({self.range.describe()})"


def number(kind: type = float, **bounds) -> Number:
    """The ``type=`` of a numeric option: ``number(int, min=1)``, ``number(float, min=0,
    min_open=True)``, ``number(float, min=0.125, max=64)`` (keywords of `mbot_lab.ranges.Range`)."""
    return Number(Range(kind, **bounds))


def field_number(config_class, name: str) -> Number:
    """The ``type=`` of an option that overrides a config field: the field's own declared range."""
    return Number(field_range(config_class, name))


SEED = number(int, min=0)
"""Every command's --seed: numpy's SeedSequence takes any integer ≥ 0."""
PARTICLES = number(int, min=1)


def add_stack_options(parser: argparse.ArgumentParser, *, default_preset: str | None = None) -> None:
    group = parser.add_argument_group("robot and components")
    group.add_argument("--preset", choices=sorted(PRESETS), default=default_preset,
                       help="robot description preset (default: mbot-classic)")
    group.add_argument("--robot-config", metavar="TOML", help="robot description file")
    group.add_argument("--student", metavar="NAMES", default=None,
                       help="use the student's version of these components "
                            "(comma-separated, e.g. slam.action_model, or 'all')")
    group.add_argument("--submission", metavar="DIR", default=None,
                       help="directory with the student's files (default: assignments/)")
    group.add_argument("--in-process", action="store_true",
                       help="run the student's code in this process (for a debugger; no watchdog)")


def robot_from_args(args: argparse.Namespace) -> RobotConfig:
    return load_robot_config(getattr(args, "robot_config", None), preset_name=getattr(args, "preset", None))


def registry_from_args(args: argparse.Namespace) -> Registry:
    return Registry.from_spec(getattr(args, "student", None), getattr(args, "submission", None),
                              isolation="in-process" if getattr(args, "in_process", False) else "process")


def add_sim_options(parser: argparse.ArgumentParser, *, world: str = "convex", calibration: bool = True,
                    gyrodometry: bool = True) -> None:
    """--world, --seed, --no-noise, and --calibration / --gyrodometry for the commands whose runs
    they change (a command that would ignore one does not offer it)."""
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


def sim_kwargs(args: argparse.Namespace) -> dict:
    """Keyword arguments of SimSource and the simulator experiments from the options (robot and
    registry included; calibration and gyrodometry when the command offers them)."""
    kwargs = {"seed": args.seed, "robot": robot_from_args(args), "registry": registry_from_args(args),
              "noise": SimNoise.none() if getattr(args, "no_noise", False) else SimNoise()}
    for key in ("calibration", "gyrodometry"):
        if hasattr(args, key):
            kwargs[key] = getattr(args, key)
    return kwargs


def print_json(data, *, indent: int | None = 2) -> None:
    """Print `data` as strict JSON (RFC 8259: no NaN or Infinity), see `to_json`."""
    sys.stdout.write(to_json(data, indent=indent) + "\n")
    sys.stdout.flush()


def to_json(data, *, indent: int | None = 2) -> str:
    """`data` as strict JSON text. numpy scalars and arrays become numbers and lists; a non-finite
    float becomes null, and a top-level dict gets a "notes" list naming each one ("realtime_factor
    is null: the value was inf"), so a reader knows the null is not a missing measurement. Commands
    that know why a value is undefined say so themselves (``"rmse": null, "rmse_reason": ...``)."""
    notes: list[str] = []
    clean = _strict(data, "", notes)
    if notes and isinstance(clean, dict):
        if len(notes) > 10:  # an array of NaN: say so without a note per element
            notes = notes[:10] + [f"and {len(notes) - 10} more non-finite values are null"]
        clean["notes"] = list(clean.get("notes") or []) + notes
    return json.dumps(clean, indent=indent, allow_nan=False)


def _strict(value, where: str, notes: list[str]):
    import numpy as np

    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        notes.append(f"{where or 'the value'} is null: the value was {value}")
        return None
    if isinstance(value, dict):
        return {str(k): _strict(v, f"{where}.{k}" if where else str(k), notes) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v, f"{where}[{i}]", notes) for i, v in enumerate(value)]
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    if hasattr(value, "__fspath__"):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
