"""Drive the square on the simulator with the RTR motion controller on odometry, and score the end
against the truth (report II.A: final error ≈ 3 cm on the real robot).

    mbot-lab drive-square --size 1 --loops 4 --json
    mbot-lab drive-square --seeds 0-9 --json         # several seeds, with the worst case

final_error: the true end pose against the start pose (the square closes there);
odometry_drift_m: the odometry's end position against the true one.
"""

from __future__ import annotations

import argparse

from mbot_lab.commands._options import (PICO, SEED, add_sim_options, add_stack_options, components, number,
                                        print_components, print_json, sim_kwargs)

NAME = "drive-square"
HELP = "drive the square with the RTR controller; final error"
USES = PICO + ("control.motion",)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--size", type=number(float, min=0, min_open=True, max=10), default=1.0, metavar="M",
                        help="side [m], up to 10 (default 1)")
    parser.add_argument("--loops", type=number(int, min=1, max=100), default=4,
                        help="number of loops, up to 100 (default 4)")
    parser.add_argument("--seeds", type=seed_list, metavar="A-B|A,B,..", default=None,
                        help="run several seeds (overrides --seed) and report the worst")
    parser.add_argument("--record", metavar="LOG", help="record the (first) run to an LCM log")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_sim_options(parser, world="square")
    add_stack_options(parser, uses=USES)


def run(args: argparse.Namespace) -> int:
    from mbot_lab.experiments.drive_square import drive_square

    seeds = args.seeds or [args.seed]
    kwargs = sim_kwargs(args)
    kwargs.pop("seed")
    runs = [drive_square(args.world, seed, args.size, args.loops,
                         record=args.record if i == 0 else None, **kwargs)
            for i, seed in enumerate(seeds)]
    summary = dict(runs[0])
    if len(runs) > 1:
        summary = {
            "seeds": seeds,
            "final_error": {"position_m": max(r["final_error"]["position_m"] for r in runs),
                            "heading_rad": max(r["final_error"]["heading_rad"] for r in runs)},
            "odometry_drift_m": min(r["odometry_drift_m"] for r in runs),
            "odometry_drift_max_m": max(r["odometry_drift_m"] for r in runs),
            "completed": all(r["completed"] for r in runs),
            "runs": runs,
        }
    if args.json:
        print_json({**summary, "components": components(args, kwargs["registry"])})
    else:
        print_components(args, kwargs["registry"])
        for r in runs:
            print(f"seed {r['seed']}: final error {r['final_error']['position_m'] * 100:.2f} cm, "
                  f"{r['final_error']['heading_rad'] * 57.29578:.2f}°; odometry drift "
                  f"{r['odometry_drift_m'] * 1000:.1f} mm ({'completed' if r['completed'] else 'TIMED OUT'}, "
                  f"{r['sim_time_s']:.0f} s)")
    return 0 if all(r["completed"] for r in runs) else 1


def seed_list(text: str) -> list[int]:
    """The ``type=`` of --seeds: "0-9" (inclusive) or "1,2,5", each a valid --seed."""
    try:
        if "-" in text:
            a, b = text.split("-", 1)
            seeds = list(range(SEED(a), SEED(b) + 1))
        else:
            seeds = [SEED(s) for s in text.split(",") if s.strip()]
    except argparse.ArgumentTypeError:
        seeds = []
    if not seeds:
        raise argparse.ArgumentTypeError(f"must look like 0-9 or 1,2,5 with seeds ≥ 0 (got {text!r})")
    return seeds
