"""Run mapping, MCL or SLAM on a recorded LCM log, faster than real time, and score it.

    mbot-lab replay LOG --mode slam --json
    mbot-lab replay LOG --mode localization --map worlds/maps/sweep_convex_10mx10m_5cm.map
    mbot-lab replay LOG --mode mapping --truth TRUE_POSE --map-truth MAP

The estimate (one pose per scan) is scored against the truth channel of the same log (TRUE_POSE by
default; SLAM_POSE scores against the log's own SLAM): raw RMSE, and RMSE after the best SE(2)
alignment and the best constant time offset within ±1 s (`mbot_lab.metrics`). In `mapping` mode
the estimate is the pose channel (SLAM_POSE) itself, so `--mode mapping --truth TRUE_POSE` scores
the log's own SLAM. With --out DIR the run writes DIR/poses.csv, DIR/slam.log (SLAM_POSE,
SLAM_MAP, SLAM_PARTICLES as LCM, for the course's tools) and DIR/map.map, as it goes: a run that
stops part-way (a student component that raises) keeps the poses and the map up to the scan where
it stopped, and names that scan.

A damaged log replays what survives, with a warning for each damaged stretch and each channel's
payloads that do not decode (`mbot_lab.logs.damage`; "log_damage" in the JSON). A log without
ODOMETRY falls back to MBOT_ENCODERS with a warning; "odometry_source" in the JSON names the input.

The building-scale preset (radish-sick, the CARMEN logs) closes a pose graph over the key frames
at the end (`mbot_lab.slam.pose_graph`): the score, --export and the final map are of its
trajectory; "online_rmse" scores the filter's own estimates, which SLAM_POSE and poses.csv carry.

The W18 course logs (Scanse Sweep: thetas that run from 2π down to 0) select the `botlab-w18`
robot preset unless --preset or --robot-config says otherwise.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from mbot_lab import messages as m
from mbot_lab.bus import Bus
from mbot_lab.commands._options import (PARTICLES, SEED, SLAM, add_stack_options, components, number,
                                        print_components, print_json, registry_from_args)
from mbot_lab.config import load_robot_config
from mbot_lab.experiments.replay import effective_size_summary, effective_sizes_of
from mbot_lab.errors import MbotLabError
from mbot_lab.geometry import relative_poses
from mbot_lab.logs.carmen import clocked
from mbot_lab.metrics import compare_maps, relative_pose_error, score_trajectory
from mbot_lab.ranges import Range
from mbot_lab.occupancy_grid import OccupancyGrid
from mbot_lab.nodes.slam_node import MODES, PROPOSALS, SlamNode, tuned_config
from mbot_lab.sources.replay import LOG_PREFIX, ReplaySource, detect_preset, recorded_robot

NAME = "replay"
HELP = "mapping, localization or SLAM on a log, scored"
USES = SLAM

POSE_CHANNELS = (m.TRUE_POSE, m.SLAM_POSE, m.ODOMETRY, m.MBOT_ODOMETRY)  # messages with x, y, θ
COORDINATE = Range(float)  # each of --start's x, y, theta
LOG_ODDS_STEP = number(int, min=0, max=127)  # a cell's log-odds is an int8
MAX_MAP_CELLS = 5000  # a side: 25 M cells, 250 m at 5 cm


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="LCM log file")
    parser.add_argument("--mode", choices=MODES, default="slam", help="what to run (default: slam)")
    parser.add_argument("--map", metavar="MAP", help="the map (.map) for localization mode")
    parser.add_argument("--map-truth", metavar="MAP", help="ground-truth map to score the produced map")
    parser.add_argument("--particles", type=PARTICLES, default=1000, help="particle count (default 1000)")
    parser.add_argument("--seed", type=SEED, default=0, help="random seed (default 0)")
    parser.add_argument("--truth", choices=POSE_CHANNELS, default=m.TRUE_POSE,
                        help="truth channel: TRUE_POSE (default) or SLAM_POSE")
    parser.add_argument("--pose-channel", choices=POSE_CHANNELS, default=m.SLAM_POSE,
                        help="poses for mapping mode (default SLAM_POSE)")
    parser.add_argument("--odometry", choices=(m.ODOMETRY, m.MBOT_ENCODERS, m.MBOT_ODOMETRY), default=None,
                        help="the action model's input: the log's ODOMETRY (default when present) or "
                             "MBOT_ENCODERS integrated here (gyrodometry with MBOT_IMU)")
    parser.add_argument("--hit", type=LOG_ODDS_STEP, default=3, help="log-odds added at a hit (default 3)")
    parser.add_argument("--miss", type=LOG_ODDS_STEP, default=1,
                        help="log-odds removed along a ray (default 1)")
    parser.add_argument("--start", default="0,0,0",
                        help="start pose x,y,theta, 'truth' (the truth channel's pose at the first "
                             "scan: a simulator recording's map frame) or 'uniform' (localization "
                             "over the map's free space); default 0,0,0")
    parser.add_argument("--sensor-model", choices=("likelihood_field", "endpoint"),
                        default="endpoint", help="sensor model: the report's endpoint log-odds model (default) or a likelihood field")
    parser.add_argument("--resolution", type=number(float, min=0.005, max=1.0), default=0.05, metavar="M",
                        help="cell size of the map built by mapping/action/slam (default 0.05 m)")
    parser.add_argument("--map-size", type=number(float, min=0, min_open=True, max=1000), default=10.0,
                        metavar="M",
                        help="side of the square map built, centred on the origin (default 10 m)")
    parser.add_argument("--proposal", choices=PROPOSALS, default=None,
                        help="where the filter's motion comes from: the odometry (the course's), "
                             "the odometry corrected by one scan match (the building-scale preset's) "
                             "or GMapping's improved proposal (default: the preset's)")
    parser.add_argument("--resample-threshold", type=number(float, min=0, min_open=True, max=1), default=None,
                        metavar="R", help="resample only when N_eff < R × particles (default: the "
                                          "preset's; the course's filter resamples at every scan)")
    parser.add_argument("--out", metavar="DIR", help="write poses.csv, slam.log and map.map here")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_stack_options(parser, uses=USES)
    # no --sensor-model: the report's endpoint model, or the one an imported log's preset tunes
    parser.set_defaults(sensor_model=None)
    parser.add_argument("--export", nargs=2, metavar=("FORMAT", "FILE"),
                        help="also write the estimate for other tools: 'tum' (evo's format; the "
                             "truth beside it, as FILE with .truth before its suffix)")


def _start(text: str, source: ReplaySource | None = None, truth_channel: str = m.TRUE_POSE):
    if text.strip().lower() == "uniform":
        return "uniform"
    if text.strip().lower() == "truth":
        from mbot_lab.metrics import interpolate_trajectory

        truth = _trajectory(source, truth_channel)
        first_scan = next(u for u, ch, _ in source.events if ch == m.LIDAR)
        if truth.shape[0] < 2:
            raise MbotLabError(f"--start truth: the log has no {truth_channel} poses")
        at = np.clip([first_scan], truth[0, 0], truth[-1, 0])
        return tuple(float(v) for v in interpolate_trajectory(truth, at)[0][0])
    try:
        values = [COORDINATE.parse(v) for v in text.split(",")]
        if len(values) != 3:
            raise ValueError
    except ValueError:
        raise MbotLabError(f"--start must be x,y,theta (finite numbers), 'truth' or 'uniform' "
                           f"(got {text!r})") from None
    return tuple(values)


def _trajectory(source: ReplaySource, channel: str) -> np.ndarray:
    rows = [(u, msg.x, msg.y, msg.theta) for u, ch, msg in source.events if ch == channel]
    return np.array(rows, dtype=float).reshape(-1, 4)


def run(args: argparse.Namespace) -> int:
    cells = round(args.map_size / args.resolution)
    if not 2 <= cells <= MAX_MAP_CELLS:
        raise MbotLabError(f"--map-size / --resolution must give 2 to {MAX_MAP_CELLS} cells a side "
                           f"(got {args.map_size:g} m / {args.resolution:g} m = {cells})")
    source = ReplaySource(args.log, exclude=(m.SLAM_MAP, m.SLAM_PARTICLES),
                          remap={m.SLAM_POSE: LOG_PREFIX + m.SLAM_POSE})
    preset_name = args.preset
    if preset_name is None and args.robot_config is None:
        preset_name = detect_preset(source)
    robot = load_robot_config(args.robot_config, preset_name=preset_name)
    description = recorded_robot(source)
    if description is not None and args.preset is None and args.robot_config is None:
        robot = description  # an imported log says what recorded it
    registry = registry_from_args(args)
    if args.export and args.export[0].lower() not in EXPORTS:
        raise MbotLabError(f"--export: unknown format {args.export[0]!r}; formats: {', '.join(EXPORTS)}")
    channels = {ch for _, ch, _ in source.events}
    if m.LIDAR not in channels:
        raise MbotLabError(f"{args.log} has no LIDAR messages to replay")
    odometry_channel = next((c for c in (m.ODOMETRY, m.MBOT_ENCODERS, m.MBOT_ODOMETRY) if c in channels), None)
    if args.odometry is not None:
        if args.odometry not in channels:
            raise MbotLabError(f"{args.log} has no {args.odometry} messages")
        odometry_channel = args.odometry
    if odometry_channel is None and args.mode != "mapping":
        raise MbotLabError(f"{args.log} has neither ODOMETRY nor MBOT_ENCODERS for the action model")
    notes = []  # said with the result: what the run did that was not asked for
    odometry_source = None if args.mode == "mapping" else odometry_channel
    if odometry_source not in (None, m.ODOMETRY) and args.odometry is None:
        notes.append(odometry_fallback(args.log, odometry_source, m.MBOT_IMU in channels))
    pose_channel = args.pose_channel
    if args.mode == "mapping":
        if pose_channel not in channels:
            raise MbotLabError(f"{args.log} has no {pose_channel} poses to map with")
        if pose_channel == m.SLAM_POSE:
            pose_channel = LOG_PREFIX + m.SLAM_POSE
    grid = None
    if args.map:
        grid = OccupancyGrid.read(args.map)
    elif args.mode == "localization":
        raise MbotLabError("localization mode needs --map MAP")
    config = tuned_config(robot, registry, mode=args.mode, particles=args.particles, seed=args.seed,
                          pose_channel=pose_channel, odometry_channel=odometry_channel or m.ODOMETRY,
                          start=_start(args.start, source, args.truth), sensor_model=args.sensor_model,
                          map_size_m=args.map_size, meters_per_cell=args.resolution,
                          mapping=registry.load("slam.mapping").MappingParams(hit=args.hit, miss=args.miss),
                          use_gyro=m.MBOT_IMU in channels, resample_threshold=args.resample_threshold,
                          proposal=args.proposal)
    node = SlamNode(config, robot=robot, components=registry, grid=grid)
    bus = Bus()
    outputs = _Outputs(Path(args.out), bus) if args.out else None
    node.attach(bus)
    source.attach(bus)
    scans = sum(1 for _, channel, _ in source.events if channel == m.LIDAR)
    started = time.perf_counter()
    try:
        source.run()
        node.flush()
    except MbotLabError as exc:
        kept = f"; {outputs.kept(node.scans)}" if outputs is not None else ""
        raise MbotLabError(f"stopped at scan {node.scans + 1} of {scans}: {exc}{kept}") from None
    finally:
        if outputs is not None:
            outputs.close(node.grid)  # whatever happened, keep what was computed
    wall = time.perf_counter() - started
    estimate = node.poses
    # a log whose stamps are not a clock (a CARMEN file written to too few digits) has no factor
    factor = None
    if clocked(source.duration_s, scans):
        factor = source.duration_s / wall if wall > 0 else float("inf")
    result: dict = {"log": str(args.log), "mode": args.mode, "preset": robot.name,
                    "particles": args.particles if args.mode != "mapping" else 0, "seed": args.seed,
                    "scans": node.scans, "wall_s": wall,
                    "realtime_factor": factor,
                    "truth": args.truth, "odometry_source": odometry_source,
                    "log_damage": source.damage.as_dict() if source.damage else None,
                    "warnings": notes, "components": components(args, registry)}
    truth = _trajectory(source, args.truth)  # events keep the log's channel names
    unscored = _why_unscored(estimate, truth, args.truth)
    if unscored is None:
        score = score_trajectory(estimate, truth)
        result.update({"rmse": {"raw": score.raw.as_dict(), "aligned": score.aligned.as_dict()},
                       "time_offset_s": score.time_offset_s, "alignment": list(score.transform),
                       "scored_poses": score.samples,
                       "relative_error": [e.as_dict() for e in relative_pose_error(
                           estimate, truth, time_offset_s=score.time_offset_s)]})
        if odometry_channel in (m.ODOMETRY, m.MBOT_ODOMETRY) and args.mode != "mapping":
            # odometry alone, started at the same pose as the estimate: the baseline SLAM must beat
            odo = _trajectory(source, odometry_channel)
            start = config.start if not isinstance(config.start, str) else (0.0, 0.0, 0.0)
            dead_reckoning = _from_start(start, _interp(odo, estimate[:, 0]))
            base = score_trajectory(np.column_stack((estimate[:, 0], dead_reckoning)), truth)
            result["odometry_rmse"] = {"raw": base.raw.as_dict(), "aligned": base.aligned.as_dict()}
            result["odometry_relative_error"] = [e.as_dict() for e in relative_pose_error(
                np.column_stack((estimate[:, 0], dead_reckoning)), truth, time_offset_s=base.time_offset_s)]
        if node.closed is not None:  # the filter's own estimates, before the pose graph
            online = score_trajectory(node.online_poses, truth)
            result["online_rmse"] = {"raw": online.raw.as_dict(), "aligned": online.aligned.as_dict()}
    else:
        result["rmse"] = None
        result["rmse_reason"] = unscored
    if node.closed is not None:
        result["graph"] = node.closed.as_dict()
    if args.map_truth:
        result["map"] = compare_maps(node.grid, OccupancyGrid.read(args.map_truth)).as_dict()
    if node.filter is not None and node.filter.resets:
        result["weight_resets"] = node.filter.resets
    effective_sizes = effective_sizes_of(node, source)
    if effective_sizes is not None:
        result["effective_size"] = effective_size_summary(effective_sizes[:, 1])
        if np.isfinite(effective_sizes[:, 2]).any():
            result["log_effective_size"] = effective_size_summary(effective_sizes[:, 2])
    if outputs is not None:
        result["outputs"] = outputs.paths
    if args.export:
        result.setdefault("outputs", {}).update(_export(args.export, estimate, truth, effective_sizes))
    if args.json:
        print_json(result)
    else:
        print_components(args, registry)
        _print_text(result)
    return 0


def _why_unscored(estimate: np.ndarray, truth: np.ndarray, channel: str) -> str | None:
    """Why the estimate (K, 4) cannot be scored against the truth (M, 4), or None when it can: the
    aligned RMSE needs 3 estimated poses within the truth's time span."""
    if truth.shape[0] < 2:
        return f"the log has no {channel} poses to score against"
    if estimate.shape[0] == 0:
        return "no pose was estimated (no scan was processed)"
    inside = int(((estimate[:, 0] >= truth[0, 0]) & (estimate[:, 0] <= truth[-1, 0])).sum())
    if inside < 3:
        return (f"no {channel} poses overlap the estimate" if inside == 0 else
                f"only {inside} estimated poses fall within the {channel} poses' time span (3 needed)")
    return None


def odometry_fallback(log: str, channel: str, gyro: bool) -> str:
    """The sentence for a log whose action model input is not ODOMETRY (`channel` instead)."""
    how = {m.MBOT_ENCODERS: "integrates MBOT_ENCODERS" + (" with the MBOT_IMU gyro" if gyro else "")}
    return f"{log} has no ODOMETRY messages: the action model {how.get(channel, 'uses ' + channel)} instead"


class _Outputs:
    """What --out DIR keeps, written as the run goes so a run that stops keeps what it computed:
    SLAM_POSE, SLAM_MAP and SLAM_PARTICLES to slam.log (event by event), each SLAM_POSE as a row of
    poses.csv (line by line), and the map to map.map when the run ends, however it ends."""

    def __init__(self, out: Path, bus: Bus):
        from mbot_lab.logs import codec
        from mbot_lab.logs.eventlog import LogWriter

        try:
            out.mkdir(parents=True, exist_ok=True)
            self.poses = (out / "poses.csv").open("w", buffering=1)  # line-buffered: row by row
        except OSError as exc:
            raise MbotLabError(f"--out {out}: cannot be written ({exc.strerror})") from None
        self.paths = {"poses": str(out / "poses.csv"), "log": str(out / "slam.log"),
                      "map": str(out / "map.map")}
        self.poses.write("utime,x,y,theta\n")
        self.log = LogWriter(out / "slam.log")

        def record(channel):
            return lambda msg: self.log.write(channel, msg.utime, codec.encode(channel, msg))

        for channel in (m.SLAM_POSE, m.SLAM_MAP, m.SLAM_PARTICLES):
            bus.subscribe(channel, record(channel))
        bus.subscribe(m.SLAM_POSE, self._pose_row)

    def _pose_row(self, pose) -> None:
        self.poses.write(f"{int(pose.utime)},{pose.x:.6f},{pose.y:.6f},{pose.theta:.6f}\n")

    def kept(self, scans: int) -> str:
        return (f"{self.paths['poses']} keeps the {scans} poses computed, {self.paths['map']} "
                f"the map so far")

    def close(self, grid: OccupancyGrid) -> None:
        self.poses.close()
        self.log.close()
        grid.write(self.paths["map"])


EXPORTS = ("tum",)


def _export(export, estimate: np.ndarray, truth: np.ndarray, effective_sizes: np.ndarray | None) -> dict:
    """Write the estimate (and the truth beside it) in the export format (tum, the only one,
    checked before the run), and the filter's N_eff per scan beside the log's (FILE with .neff
    before its suffix, CSV); their paths."""
    from mbot_lab.metrics import to_tum

    path = Path(export[1])
    truth_path = path.with_name(f"{path.stem}.truth{path.suffix or '.tum'}")
    neff_path = path.with_name(f"{path.stem}.neff.csv")
    try:
        path.write_text(to_tum(estimate))
        if truth.shape[0]:
            truth_path.write_text(to_tum(truth))
        if effective_sizes is not None:
            rows = "".join(f"{int(u)},{ours:.4f},{theirs:.4f}\n" for u, ours, theirs in effective_sizes)
            neff_path.write_text("utime,effective_size,log_effective_size\n" + rows.replace("nan", ""))
    except OSError as exc:
        raise MbotLabError(f"--export: cannot write {exc.filename} ({exc.strerror})") from None
    return {"export": str(path), **({"export_truth": str(truth_path)} if truth.shape[0] else {}),
            **({"export_neff": str(neff_path)} if effective_sizes is not None else {})}


def _interp(trajectory: np.ndarray, utimes: np.ndarray) -> np.ndarray:
    from mbot_lab.metrics import interpolate_trajectory

    clipped = np.clip(utimes, trajectory[0, 0], trajectory[-1, 0])
    return interpolate_trajectory(trajectory, clipped)[0]


def _from_start(start, odometry: np.ndarray) -> np.ndarray:
    """(K, 3) odometry poses (frame: the odometry's first pose) moved onto `start` (3,)."""
    local = relative_poses(odometry, odometry[0])
    c, s = np.cos(start[2]), np.sin(start[2])
    return np.column_stack((start[0] + c * local[:, 0] - s * local[:, 1],
                            start[1] + s * local[:, 0] + c * local[:, 1],
                            np.arctan2(np.sin(local[:, 2] + start[2]), np.cos(local[:, 2] + start[2]))))


def _times(realtime_factor: float | None) -> str:
    return "its stamps are not a clock" if realtime_factor is None else f"{realtime_factor:.1f}x real time"


def _print_text(result: dict) -> None:
    print(f"{result['log']}: mode {result['mode']}, {result['scans']} scans, preset {result['preset']}, "
          f"{result['wall_s']:.2f} s ({_times(result['realtime_factor'])})")
    if result.get("rmse"):
        for kind in ("raw", "aligned"):
            r = result["rmse"][kind]
            print(f"  RMSE vs {result['truth']} {kind:7s}: x {r['x']:.4f} m  y {r['y']:.4f} m  "
                  f"position {r['position']:.4f} m  theta {r['theta']:.4f} rad")
        print(f"  time offset {result['time_offset_s']:+.3f} s")
        for e in result.get("relative_error", []):
            print(f"  relative error over {e['distance']:g} m: translation {e['translation_rmse']:.4f} m "
                  f"({e['translation_percent']:.2f} %), rotation {e['rotation_rmse']:.4f} rad "
                  f"({e['pairs']} segments)")
        if "online_rmse" in result:
            r = result["online_rmse"]["aligned"]
            print(f"  the filter's own estimates (before the pose graph) aligned: position {r['position']:.4f} m  "
                  f"theta {r['theta']:.4f} rad")
        if "odometry_rmse" in result:
            for kind in ("raw", "aligned"):
                r = result["odometry_rmse"][kind]
                print(f"  odometry alone {kind:7s}: position {r['position']:.4f} m  theta {r['theta']:.4f} rad")
    elif result.get("rmse_reason"):
        print(f"  not scored: {result['rmse_reason']}")
    if "graph" in result:
        g = result["graph"]
        print(f"  pose graph: {g['loops']} loops confirmed ({g['loops_left_out']} left out), "
              f"{g['replaced_steps']} of the filter's steps replaced by the scan chain's")
    if "map" in result:
        s = result["map"]
        print(f"  map: occupied precision {s['precision']:.3f}, recall {s['recall']:.3f} (within one cell), "
              f"free agreement {s['free_agreement']:.3f}")
    for name, path in result.get("outputs", {}).items():
        print(f"  wrote {path}")
    for warning in result["warnings"]:
        print(f"  warning: {warning}")
