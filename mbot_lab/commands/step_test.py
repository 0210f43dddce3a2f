"""Step responses of the controllers on the simulator (report II.A.1).

    mbot-lab step-test --wheel 0.5          # both wheel-speed setpoints to 0.5 m/s from rest
    mbot-lab step-test --body               # 0.25, 0.5, 1 m/s forward; π/8, π/2, π rad/s turns
    mbot-lab step-test --wheel 0.5 --csv wheel.csv --json

Metrics on the true speeds at the physics rate: rise time (10–90 %), settling time (±5 %),
overshoot [%], steady-state error (mean of the last 0.5 s − setpoint).
"""

from __future__ import annotations

import argparse
import csv

from mbot_lab.commands._options import (PICO, add_sim_options, add_stack_options, components, number,
                                        print_components, print_json, sim_kwargs)
from mbot_lab.errors import MbotLabError

NAME = "step-test"
HELP = "wheel-speed or body-velocity step responses"
USES = ("control.pid", "control.wheel_speed", "control.body_frame", "odometry.odometry")


def configure(parser: argparse.ArgumentParser) -> None:
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--wheel", type=number(float), metavar="V", help="wheel speed step [m/s], not 0")
    what.add_argument("--body", action="store_true", help="the report's body-velocity sequences")
    parser.add_argument("--duration", type=number(float, min=0.5, min_open=True, max=600), default=2.0,
                        metavar="S", help="length of the wheel step, over 0.5 s (default 2 s)")
    parser.add_argument("--csv", metavar="FILE", help="write the time series to a CSV file")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_sim_options(parser, world="square", gyrodometry=False)  # the step test reads true speeds
    add_stack_options(parser, uses=USES)


def run(args: argparse.Namespace) -> int:
    from mbot_lab.experiments.step_test import body_step_test, wheel_step_test

    kwargs = sim_kwargs(args)
    if args.wheel is not None:
        if args.wheel == 0:
            raise MbotLabError("--wheel must not be 0: a step from rest to rest has no response")
        result = wheel_step_test(args.wheel, args.duration, args.world, **kwargs)
        summary = {"test": "wheel", "setpoint": args.wheel, "left": result["left"],
                   "right": result["right"]}
        rows = [("t_s", "left_m_s", "right_m_s")] + list(zip(result["series"]["t"],
                                                              result["series"]["left"],
                                                              result["series"]["right"]))
    else:
        result = body_step_test(world=args.world, **kwargs)
        summary = {"test": "body", "segments": [{k: v for k, v in s.items() if k != "series"}
                                                for s in result["segments"]]}
        rows = [("segment", "axis", "setpoint", "t_s", "v_m_s", "w_rad_s")]
        for i, s in enumerate(result["segments"]):
            rows += [(i, s["axis"], s["setpoint"], t, v, w)
                     for t, v, w in zip(s["series"]["t"], s["series"]["v"], s["series"]["w"])]
    if args.csv:
        with open(args.csv, "w", newline="") as handle:
            csv.writer(handle).writerows(rows)
        summary["csv"] = args.csv
    if args.json:
        print_json({**summary, "components": components(args, kwargs["registry"])})
    else:
        print_components(args, kwargs["registry"])
        items = ([("left", summary["left"]), ("right", summary["right"])] if args.wheel is not None
                 else [(f"{s['axis']} {s['setpoint']:.3f}", s) for s in summary["segments"]])
        for label, m in items:
            print(f"{label:16s} rise {_fmt(m['rise_time_s'])} s  settle {_fmt(m['settling_time_s'])} s  "
                  f"overshoot {m['overshoot_pct']:.1f} %  steady-state error {m['steady_state_error']:+.4f}")
    return 0


def _fmt(value) -> str:
    return "  —  " if value is None else f"{value:.3f}"
