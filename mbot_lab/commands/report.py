"""Measure the BotLab report's Tables I–VII and draw its figures with your components.

    mbot-lab report --out report/                        # the reference
    mbot-lab report --student all --out report/          # your components (assignments/)
    mbot-lab report --student slam.action_model --quick --out /tmp/r

Runs the experiments the other commands and the grader run (calibrate, step-test, drive-square,
replay on the W18 course log, bench slam's update timing, plan-test, the small-dungeon
exploration) and writes DIR/report.md with the seven tables and the figures as PNG and SVG.
Table IV gives this machine's update times and their ratio to the reference's, measured in the
same run. --quick (under a minute) uses 200 particles, one loop of the square, fewer repeats and
no exploration. Needs matplotlib: pip install 'mbot-lab[report]'.
"""

from __future__ import annotations

import argparse
import sys
import time

from mbot_lab.commands._options import (EXPLORATION, PICO, PLANNING, SLAM, add_stack_options,
                                        registry_from_args)
from mbot_lab.errors import MbotLabError
from mbot_lab.paths import output_folder

NAME = "report"
HELP = "measure the report's tables and draw its figures"
USES = tuple(dict.fromkeys(PICO + ("control.calibration", "control.motion") + SLAM + PLANNING
                           + EXPLORATION))


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for report.md and the figures")
    parser.add_argument("--quick", action="store_true",
                        help="under a minute: fewer particles and repeats, one loop, no exploration")
    add_stack_options(parser, uses=USES)


def run(args: argparse.Namespace) -> int:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise MbotLabError("mbot-lab report draws with matplotlib, which is not installed: "
                           "pip install 'mbot-lab[report]'") from None
    from mbot_lab.report.document import write_report
    from mbot_lab.report.measure import Settings, measure

    out = output_folder(args.out)   # before the experiments: an output that cannot be made loses no run
    registry = registry_from_args(args)
    settings = Settings.quick() if args.quick else Settings()  # seed 0: the same report every run
    started = time.perf_counter()
    try:
        results = measure(registry, settings,
                          progress=lambda name: print(f"measuring {name} ...", file=sys.stderr, flush=True))
    finally:
        registry.close()
    path = write_report(results, out)
    student = [n for n, who in results["components"].items() if who == "student"]
    print(f"wrote {path} and its figures in {time.perf_counter() - started:.0f} s "
          f"(components: {'student ' + ', '.join(student) if student else 'all reference'})")
    return 0
