"""Options shared by every command that runs the stack: robot description and student components."""

from __future__ import annotations

import argparse
import json
import sys

from mbot_lab.components import Registry
from mbot_lab.config import PRESETS, RobotConfig, load_robot_config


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


def print_json(data) -> None:
    json.dump(data, sys.stdout, indent=2, sort_keys=False, default=_jsonable)
    sys.stdout.write("\n")


def _jsonable(value):
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
