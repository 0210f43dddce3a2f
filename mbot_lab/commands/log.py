"""Inspect LCM logs: `mbot-lab log info LOG` lists channels, types, counts, rates and duration, and
names the damage: stretches of bytes skipped (with the events lost) and payloads that do not decode
(channel, event number, byte offset). A damaged log is still summarised (exit 0); `--json` says
`"healthy": false`."""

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
                          "and skipped; damaged stretches and payloads that do not decode are "
                          "skipped and reported as warnings.")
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
