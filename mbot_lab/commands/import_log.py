"""Convert a log of another robot's format into an LCM log in the course layout.

    mbot-lab import carmen intel-corrected.log.gz intel.log
    mbot-lab replay intel.log --mode slam

Formats:
  carmen   CARMEN text log (plain or .gz; the Radish / Freiburg "corrected" datasets): FLASER scans
           on LIDAR, the raw odometry rebuilt from the re-anchored ODOM lines on ODOMETRY, the
           corrected poses on TRUE_POSE, and the lidar's description on SENSOR_DESCRIPTION (preset
           radish-sick), so the replay needs no flags.

Malformed lines are skipped, counted and reported with their line numbers. Stamps that run
backwards in the file's order (or are 0) are re-timed so that the replay sees the file's order,
and counted.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mbot_lab.commands._options import print_json
from mbot_lab.errors import MbotLabError

NAME = "import"
HELP = "convert a CARMEN log to an LCM log in the course layout"

FORMATS = ("carmen",)
SHOWN_LINES = 10  # malformed line numbers listed in the report


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("format", choices=FORMATS, help="the input format: " + ", ".join(FORMATS))
    parser.add_argument("input", help="the log to convert (CARMEN: .log or .log.gz)")
    parser.add_argument("output", help="the LCM log to write")
    parser.add_argument("--json", action="store_true", help="print JSON")


def run(args: argparse.Namespace) -> int:
    from mbot_lab.logs.carmen import read_carmen, write_lcm

    source, out = Path(args.input), Path(args.output)
    if out.resolve() == source.resolve():
        raise MbotLabError(f"{out}: the output would overwrite the input")
    log = read_carmen(source)
    events = write_lcm(log, out, origin=f"carmen:{source.name}")
    malformed = [{"line": n, "reason": why} for n, why in log.malformed]
    result = {"input": str(source), "output": str(out), "format": args.format, "events": events,
              "scans": len(log.scans), "odometry": len(log.odometry), "true_poses": len(log.truth),
              "beams": len(log.scans[0]), "max_range": log.max_range,
              "duration_s": log.duration_s, "timed": log.timed,
              "malformed_lines": len(malformed), "malformed": malformed,
              "retimed_stamps": log.retimed, "missing_stamps": log.missing}
    if args.json:
        print_json(result)
        return 0
    print(f"{out}: {result['scans']} scans of {result['beams']} beams, {result['odometry']} odometry "
          f"and {result['true_poses']} corrected poses over {result['duration_s']:.0f} s "
          f"({events} events)")
    if not log.timed:
        print("  its stamps are not a clock (written to too few digits: the scans span "
              f"{log.duration_s * 1e3:.1f} ms), so the replay keeps the file's order and its timing "
              "means nothing")
    if log.retimed or log.missing:
        print(f"  re-timed {log.retimed} stamp(s) that ran backwards in the file's order and "
              f"{log.missing} missing (0); the file's order is kept")
    if malformed:
        shown = ", ".join(f"{d['line']}" for d in malformed[:SHOWN_LINES])
        more = f" and {len(malformed) - SHOWN_LINES} more" if len(malformed) > SHOWN_LINES else ""
        print(f"  skipped {len(malformed)} malformed line(s): {shown}{more}")
        for d in malformed[:3]:
            print(f"    line {d['line']}: {d['reason']}")
    return 0
