"""Full SLAM on the classic building-scale datasets (Radish Intel, Freiburg 101), scored.

`mbot-lab bench slam-datasets --json` imports each CARMEN log — the bundled ones, or every one
under --folder — (`mbot-lab import carmen`), replays it as `mbot-lab replay LOG --mode slam` does
with no flags (the log's preset, its SLAM tuning, 1000 particles) for each seed (0–9 by default),
and prints per dataset and seed: the position RMSE after the best SE(2) alignment and the
relative pose error (1, 5, 10 m segments) against the logs' corrected poses of full SLAM (the
trajectory after the preset's pose graph, `SlamNode.poses`), of the filter's estimates as it
published them (slam_online) and of dead reckoning (the odometry alone); what the graph did; the
filter's N_eff (mean and min over the scans) beside the log's own (its NEFF lines); the wall
time and the real-time factor (null for a log whose stamps are not a clock, `CarmenLog.timed`);
then per dataset the median and the worst over the seeds. The map of the first seed is written
as a PNG (free white, walls black, the estimate red) into --out.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from mbot_lab import messages as m
from mbot_lab.commands._options import (PARTICLES, SLAM, add_stack_options, components, number, print_json,
                                        registry_from_args)
from mbot_lab.errors import MbotLabError
from mbot_lab.paths import DATASETS, SOURCE_TREE, output_folder

NAME = "slam-datasets"
HELP = "SLAM on the Intel and Freiburg 101 logs, scored"
USES = SLAM


#: The names a CARMEN log goes by under --folder (plain or gzipped).
CARMEN_SUFFIXES = (".log", ".log.gz", ".clf", ".clf.gz")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--datasets", default=",".join(DATASETS),
                        help=f"comma-separated, of {', '.join(DATASETS)} (default: all)")
    parser.add_argument("--folder", metavar="DIR", default=None,
                        help="replay every CARMEN log under DIR (" + ", ".join(CARMEN_SUFFIXES)
                             + ") instead of the bundled datasets")
    parser.add_argument("--seeds", default="0-9",
                        help="comma-separated seeds or ranges, e.g. 0,1,2 or 0-9 (default 0-9)")
    parser.add_argument("--particles", type=PARTICLES, default=1000, help="particle count (default 1000)")
    parser.add_argument("--scans", type=number(int, min=1), default=None, metavar="N",
                        help="replay only the first N scans of each log (default: all)")
    parser.add_argument("--out", default="slam-datasets", metavar="DIR",
                        help="where the map PNGs go (default ./slam-datasets)")
    parser.add_argument("--json", action="store_true", help="print JSON (the default output)")
    add_stack_options(parser, uses=USES)


def _run_once(log: Path, seed: int, particles: int, registry, timed: bool = True
              ) -> tuple[dict, object, np.ndarray]:
    from mbot_lab.experiments.replay import effective_size_summary, effective_sizes_of, replay_through
    from mbot_lab.metrics import interpolate_trajectory, relative_pose_error, score_trajectory
    from mbot_lab.nodes.slam_node import SlamNode, tuned_config
    from mbot_lab.sources.replay import ReplaySource, recorded_robot

    source = ReplaySource(log)
    robot = recorded_robot(source)
    config = tuned_config(robot, registry, mode="slam", particles=particles, seed=seed,
                          sensor_model=None)
    node = SlamNode(config, robot=robot, components=registry)
    wall = replay_through(source, node)
    rows = {ch: np.array([(u, p.x, p.y, p.theta) for u, c, p in source.events if c == ch])
            for ch in (m.TRUE_POSE, m.ODOMETRY)}
    truth, estimate = rows[m.TRUE_POSE], node.poses
    # dead reckoning at the scans the odometry spans (a log may end on scans after its last line)
    odometry, spanned = interpolate_trajectory(rows[m.ODOMETRY], estimate[:, 0])
    dead_reckoning = np.column_stack((estimate[spanned, 0], odometry))

    def scored(trajectory):
        score = score_trajectory(trajectory, truth)
        return {"aligned_rmse_m": score.aligned.position, "aligned_rmse_rad": score.aligned.theta,
                "relative_error": [e.as_dict() for e in relative_pose_error(
                    trajectory, truth, time_offset_s=score.time_offset_s)]}

    effective_sizes = effective_sizes_of(node, source)
    result = {"seed": seed, "scans": node.scans, "wall_s": wall,
              "realtime_factor": source.duration_s / wall if timed else None, "slam": scored(estimate),
              "slam_online": scored(node.online_poses),
              "graph": node.closed.as_dict() if node.closed else None,
              "dead_reckoning": scored(dead_reckoning),
              "effective_size": effective_size_summary(effective_sizes[:, 1]),
              "log_effective_size": effective_size_summary(effective_sizes[:, 2])}
    return result, node.grid, estimate


def parse_seeds(text: str) -> list[int]:
    """The seeds of "0,1,2", "0-9" or "0-4,7"; [] when the text is none of these."""
    seeds: list[int] = []
    try:
        for part in filter(None, (p.strip() for p in text.split(","))):
            low, _, high = part.partition("-") if not part.startswith("-") else (part, "", "")
            seeds += list(range(int(low), int(high) + 1)) if high else [int(low)]
    except ValueError:
        return []
    return seeds


def carmen_logs(folder: str) -> dict[str, Path]:
    """{name: path} of every CARMEN log under `folder` (by CARMEN_SUFFIXES), named by its path
    inside the folder less the suffix; a folder that is not one, or holds none, is a sentence."""
    root = Path(folder)
    if not root.is_dir():
        raise MbotLabError(f"--folder {folder}: no such folder")
    logs = {}
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        suffix = next((s for s in CARMEN_SUFFIXES if path.name.endswith(s)), None)
        if suffix is not None:
            logs[str(path.relative_to(root))[:-len(suffix)]] = path
    if not logs:
        raise MbotLabError(f"--folder {folder}: no CARMEN logs ({', '.join(CARMEN_SUFFIXES)}) in it")
    return logs


def summary(runs: list[dict]) -> dict:
    """The median and the worst over the seeds of a dataset's figures."""
    def of(values, worst):
        values = np.asarray([v for v in values if v is not None], dtype=float)
        if values.size == 0:  # a log with no clock has no real-time factor
            return {"median": None, "worst": None}
        return {"median": float(np.median(values)), "worst": float(worst(values))}

    def one_metre(run, kind):
        return next((e["translation_rmse"] for e in run[kind]["relative_error"] if e["distance"] == 1.0),
                    float("nan"))

    return {"slam_aligned_rmse_m": of([r["slam"]["aligned_rmse_m"] for r in runs], np.max),
            "slam_relative_error_1m_m": of([one_metre(r, "slam") for r in runs], np.max),
            "slam_online_aligned_rmse_m": of([r["slam_online"]["aligned_rmse_m"] for r in runs], np.max),
            "slam_online_relative_error_1m_m": of([one_metre(r, "slam_online") for r in runs], np.max),
            "dead_reckoning_aligned_rmse_m": runs[0]["dead_reckoning"]["aligned_rmse_m"],
            "dead_reckoning_relative_error_1m_m": one_metre(runs[0], "dead_reckoning"),
            "effective_size_mean": of([r["effective_size"]["mean"] for r in runs], np.min),
            "effective_size_min": of([r["effective_size"]["min"] for r in runs], np.min),
            "log_effective_size": runs[0]["log_effective_size"],
            "realtime_factor": of([r["realtime_factor"] for r in runs], np.min)}


def run(args: argparse.Namespace) -> int:
    from mbot_lab.logs.carmen import read_carmen, write_lcm
    from mbot_lab.slam.map_image import grid_to_rgb, write_png

    seeds = parse_seeds(args.seeds)
    if not seeds or min(seeds) < 0:
        raise MbotLabError(f"--seeds must be comma-separated integers ≥ 0 or ranges like 0-9 "
                           f"(got {args.seeds!r})")
    if args.folder is not None:
        datasets = carmen_logs(args.folder)
    else:
        names = [n.strip() for n in args.datasets.split(",") if n.strip()]
        unknown = [n for n in names if n not in DATASETS]
        if unknown or not names:
            raise MbotLabError(f"--datasets: unknown {', '.join(unknown) or '(none)'}; "
                               f"datasets: {', '.join(DATASETS)}")
        missing = [name for name in names if not DATASETS[name].is_file()]
        if missing:
            raise MbotLabError(f"the CARMEN datasets ({', '.join(DATASETS[n].name for n in missing)}) are "
                               f"not installed: they are in {SOURCE_TREE}; run the bench from a checkout")
        datasets = {name: DATASETS[name] for name in names}
    out = output_folder(args.out)
    registry = registry_from_args(args)
    report = {"particles": args.particles, "seeds": seeds, "datasets": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in datasets.items():
            log = Path(tmp) / f"{len(report['datasets'])}.log"
            carmen = read_carmen(path)
            if args.scans is not None:
                carmen = carmen.first(args.scans)
            write_lcm(carmen, log, origin=f"carmen:{path.name}")
            runs = []
            png = out / f"{name.replace('/', '_')}.png"
            for seed in seeds:
                result, grid, estimate = _run_once(log, seed, args.particles, registry, carmen.timed)
                runs.append(result)
                if seed == seeds[0]:
                    write_png(png, grid_to_rgb(grid, {(220, 0, 0): estimate[:, 1:3]}))
            report["datasets"][name] = {"log": str(path), "runs": runs, "map_png": str(png),
                                        "summary": summary(runs)}
    print_json({**report, "components": components(args, registry)})
    return 0
