"""Benchmarks that print JSON: each is a module of `mbot_lab.bench` (sim, slam, planning, tui ...)."""

from __future__ import annotations

import argparse

from mbot_lab import bench
from mbot_lab.cli import add_subcommands

NAME = "bench"
HELP = "benchmarks that print JSON"


def configure(parser: argparse.ArgumentParser) -> None:
    add_subcommands(parser, bench, "bench_command")
