"""Inspect LCM logs: `mbot-lab log info LOG` lists channels, types, counts, rates and duration."""

from __future__ import annotations

import argparse

from mbot_lab.commands._options import print_json
from mbot_lab.logs.info import format_summary, summarize

NAME = "log"
HELP = "inspect LCM logs: channels, types, counts, rates"


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="log_command", metavar="COMMAND", required=True)
    info = sub.add_parser("info", help="channels, types, message counts, rates and duration of a log",
                          description="Summarise an LCM log. Channels of unknown type are listed "
                          "and skipped; a damaged tail is reported as a warning.")
    info.add_argument("log", help="LCM log file")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(_run=run_info)


def run_info(args: argparse.Namespace) -> int:
    summary = summarize(args.log)
    if args.json:
        print_json(summary.as_dict())
    else:
        print(format_summary(summary))
    return 0
