"""Calibrate the motors on the simulator: sweep the duty from −1 to 1 with the wheels turning in
opposite directions (the robot spins in place), measure each wheel's steady speed from the
encoders, fit duty = slope·speed + intercept per wheel and direction (`control.calibration`), and
write the calibration file that the wheel-speed controller loads (`--calibration FILE`).

    mbot-lab calibrate --out calibration.toml --json
"""

from __future__ import annotations

import argparse
from dataclasses import asdict

from mbot_lab.commands._options import (add_sim_options, add_stack_options, components, number,
                                        print_components, print_json, sim_kwargs)

NAME = "calibrate"
HELP = "duty sweep and duty↔speed fit per wheel and direction"
USES = ("control.calibration", "odometry.odometry")  # the sweep sets the duties itself


def configure(parser: argparse.ArgumentParser) -> None:
    add_sim_options(parser, world="square", calibration=False, gyrodometry=False)
    parser.add_argument("--out", default="calibration.toml", metavar="TOML",
                        help="calibration file to write (default: calibration.toml)")
    parser.add_argument("--step", type=number(float, min=0, min_open=True, max=0.5), default=0.05,
                        help="duty step of the sweep, in (0, 0.5] (default 0.05)")
    parser.add_argument("--hold", type=number(float, min=0, min_open=True), default=0.8, metavar="S",
                        help="seconds at each duty (default 0.8; the speed is measured on the second half)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_stack_options(parser, uses=USES)


def run(args: argparse.Namespace) -> int:
    from mbot_lab.experiments.calibration import calibration_sweep

    kwargs = sim_kwargs(args)
    result = calibration_sweep(args.world, duty_step=args.step, hold_s=args.hold, **kwargs)
    registry = kwargs["registry"]
    registry.load("control.calibration").save_calibration(args.out, result["calibration"])
    lines = {key: fit for key, fit in asdict(result["calibration"]).items()}
    summary = {
        "file": args.out,
        "lines": lines,
        "max_wheel_speed": result["max_wheel_speed"],
        "min_wheel_speed": result["min_wheel_speed"],
        "sweep": {"duty": result["duties"], "left_speed": result["left_speeds"],
                  "right_speed": result["right_speeds"]},
        "sim_time_s": result["sim_time_s"],
        "components": components(args, registry),
    }
    if args.json:
        print_json(summary)
    else:
        print_components(args, registry)
        print(f"wrote {args.out}: duty = slope * speed + intercept")
        for key, fit in lines.items():
            print(f"  {key:15s} slope {fit['slope']:.4f} /(m/s)  intercept {fit['intercept']:+.4f}  "
                  f"R² {fit['r2']:.5f}")
        print(f"  max wheel speed {summary['max_wheel_speed']:.3f} m/s, "
              f"min {summary['min_wheel_speed']:.3f} m/s")
    return 0
