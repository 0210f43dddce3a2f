"""The `mbot-lab` command. Each subcommand is a module of `mbot_lab.commands` that defines
``NAME``, ``HELP``, ``configure(parser)`` and ``run(args) -> int``; they are found by name, so
adding a command is adding a module.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import re
import sys
import warnings

from mbot_lab import __version__
from mbot_lab.errors import MbotLabError


def discover(package) -> list:
    """The command modules of a package (modules whose names do not start with '_'), by NAME."""
    modules = [importlib.import_module(f"{package.__name__}.{info.name}")
               for info in pkgutil.iter_modules(package.__path__) if not info.name.startswith("_")]
    return sorted((m for m in modules if hasattr(m, "NAME")), key=lambda m: m.NAME)


class Parser(argparse.ArgumentParser):
    """argparse, with its errors as one line on stderr and exit 2, like a MbotLabError:
    ``mbot-lab replay: --particles must be an integer ≥ 1 (got 0)``."""

    def error(self, message: str):
        # argparse words a bad value "argument --particles: must be ..." (commands._options.Number)
        sentence, ranged = re.subn(r"^argument ([^:]+): must ", r"\1 must ", message)
        if not ranged:  # invalid choice, missing argument ...: the usage is in --help
            sentence = re.sub(r"^argument ([^:]+): ", r"\1: ", message) + f" (see {self.prog} --help)"
        self.exit(2, f"{self.prog}: {sentence}\n")


class OneLineHelp(argparse.RawDescriptionHelpFormatter):
    """Docstring descriptions as written, and the subcommand helps in one column from position 20,
    so every subcommand, however long its name, is listed on one line."""

    def __init__(self, prog: str) -> None:
        super().__init__(prog, max_help_position=20)
        self._action_max_length = 18


def add_subcommands(parser: argparse.ArgumentParser, package, dest: str) -> None:
    sub = parser.add_subparsers(dest=dest, metavar="COMMAND", required=True)
    for module in discover(package):
        child = sub.add_parser(module.NAME, help=module.HELP, description=module.__doc__,
                               formatter_class=OneLineHelp)
        child.prog = f"{parser.prog} {module.NAME}"
        module.configure(child)
        if hasattr(module, "run"):
            child.set_defaults(_run=module.run)


def build_parser() -> argparse.ArgumentParser:
    from mbot_lab import commands

    parser = Parser(
        prog="mbot-lab", description="The ROB 550 BotLab pipeline for the MBot: simulate, drive, "
        "replay, grade.", formatter_class=OneLineHelp)
    parser.add_argument("--version", action="version", version=f"mbot-lab {__version__}")
    add_subcommands(parser, commands, "command")
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"mbot-lab: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.showwarning = _one_line_warning
    try:
        return int(args._run(args) or 0)
    except MbotLabError as exc:
        print(f"mbot-lab: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
