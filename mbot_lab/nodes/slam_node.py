"""The SLAM node: mapping, action-only, localization or full SLAM on the bus (report II.B).

Modes (the BotLab ``slam`` program's):

* ``mapping`` — poses come from a channel (SLAM_POSE by default, e.g. a log's own SLAM); the node
  builds the map from them and republishes them, interpolated at each scan, as its SLAM_POSE.
* ``action`` — the particle filter with the action model only (no sensor model); maps with it.
* ``localization`` — the particle filter on a given map; the map is not changed.
* ``slam`` — the particle filter on the map it builds from its own estimates.

Wiring::

    bus = Bus()
    node = SlamNode(SlamConfig(mode="slam"), robot=preset("botlab-w18"))
    node.attach(bus)          # subscribes LIDAR and the odometry (and pose) channels
    ...                       # a source publishes on the bus
    node.flush()              # process the scans still waiting for odometry

Each scan is processed once odometry (or the pose channel) has passed its utime, so the pose at
the scan is interpolated, never extrapolated. Outputs: SLAM_POSE (Pose2D at the scan's utime),
SLAM_PARTICLES (every scan, filter modes), SLAM_MAP (every ``map_every`` scans and at flush).
Components come from the `ComponentSet` the node is handed (the stack hands its registry; default:
the reference implementations).

Beyond the course arena (building-scale logs, key-frame scans, long-range lidars: the CARMEN
datasets) four things change, all chosen by the robot preset through `TUNING` (the course's
robots keep the report's settings):

* ``proposal="scan_matching"`` — the odometry handed to the particle filter is first corrected by
  the correlative scan matcher (`mbot_lab.slam.scan_matcher.ScanMatchingProposal`), whose motion
  prior keeps the odometry where the scan cannot tell (a corridor's length); the action model,
  the sensor model and the resampler are still the handed components; the estimate is the
  weighted mean of the whole cloud (``top_fraction=1``: the report's top 10 % follows a few
  particles off a corridor's axis, and loses Intel on some seeds);
  ``proposal="improved"`` (`replay --proposal improved`) is GMapping's improved proposal
  (`mbot_lab.slam.improved_proposal`): each particle drawn from a Gaussian fitted around the scan
  matcher's optimum from its own odometry-predicted pose and weighed by its normaliser η, the
  plain motion model where the match is degenerate (with a student's particle filter or action
  model, which the proposal would bypass, the filter gets the scan-matched odometry); with ``resample_threshold`` the filter resamples
  only when N_eff falls below that share of the particles;
* the score field is built on the map within reach of the lidar around the robot
  (`OccupancyGrid.window`), coarsened ``field_cell_factor`` times (`OccupancyGrid.coarsened`), so
  its cost does not grow with the building;
* the map grows (``grow_map``) to fit every scan (by default, only the robot's travel), and beams longer than the lidar's usable range
  (no return included) clear free space up to it and add no hit (`LidarConfig.clear_range`);
* at flush, ``graph`` (`GraphParams`) closes a pose graph over the key frames
  (`mbot_lab.slam.pose_graph`): the filter's trajectory with its snaps taken out, held by the
  loops its scans confirm; `poses` is then that trajectory (`online_poses`: the filter's, as
  published), and the map is rebuilt along it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from mbot_lab import messages as m
from mbot_lab.bus import Bus
from mbot_lab.component_set import REFERENCES, ComponentSet
from mbot_lab.config import RobotConfig, preset
from mbot_lab.geometry import Pose2D
from mbot_lab.slam.moving_scan import ScanTiming, to_local
from mbot_lab.occupancy_grid import OccupancyGrid
from mbot_lab.slam import action_model as reference_action_model
from mbot_lab.slam import particle_filter as reference_particle_filter
from mbot_lab.slam import sensor_model as reference_sensor_model
from mbot_lab.slam.improved_proposal import ProposalParams, improved_proposal
from mbot_lab.slam.pose_graph import ClosedGraph, GraphParams, close_loops
from mbot_lab.slam.pose_buffer import PoseBuffer
from mbot_lab.slam.scan_matcher import MatcherParams, ScanMatchingProposal, matcher_table

if TYPE_CHECKING:  # the parameter types of the reference components; the handed set supplies the code
    from mbot_lab.slam.action_model import ActionParams
    from mbot_lab.slam.mapping import MappingParams
    from mbot_lab.slam.sensor_model import SensorParams

__all__ = ["IMPROVED_TUNING", "MODES", "PROPOSALS", "TUNING", "SlamConfig", "SlamNode", "PoseBuffer", "tuned_config"]

#: The modes, in the order the TUI cycles through them.
MODES = ("slam", "localization", "mapping", "action")
GROWTH = ("travel", "scans", "off")
GROW_MARGIN_M = 1.0   # [m] the map keeps this much room beyond the robot (or every scan)
GROW_CHUNK_M = 10.0   # [m] and grows by whole chunks (few reallocations)

#: Where the particle filter's motion comes from: the odometry (the report's), the odometry
#: corrected by one scan match, or GMapping's improved proposal (a match per cluster of particles).
PROPOSALS = ("odometry", "scan_matching", "improved")

#: SLAM settings per robot preset, over SlamConfig's defaults: SlamConfig fields, and the action
#: model's, the sensor model's and the matcher's parameters as keyword arguments.
TUNING: dict[str, dict] = {
    # the Radish / Freiburg datasets: SICK LMS, key frames every ~0.5 m or ~20°, buildings
    "radish-sick": {"proposal": "scan_matching", "top_fraction": 1.0,
                    "field_cell_factor": 2, "grow_map": "scans",
                    "action": {"k1": 0.05, "k2": 0.05, "min_rotation_std": 0.005,
                               "min_translation_std": 0.01},
                    # the prior is the odometry's own error between key frames (Intel: 0.05 rad
                    # and 0.04 m + 0.02 m per metre, mean absolute, whatever the turn; Freiburg
                    # 101: 0.03 rad, 0.03 m + 0.01 m/m); a turn the odometry missed (Seattle: 80°
                    # in one key frame) is found by the wider search
                    "matcher": {"linear_window": 0.5, "angular_window": 0.5, "angular_step": 0.01,
                                "prior_xy": 0.05, "prior_xy_per_m": 0.05, "prior_theta": 0.08,
                                "prior_theta_per_rad": 0.05, "wide_linear_window": 1.0,
                                "wide_angular_window": math.pi},
                    "sensor": {"model": "likelihood_field", "sigma": 0.1},
                    "graph": {}},
}


#: What the improved proposal brings with it over a preset's tuning, whichever asks for it: the
#: filter resamples only below half the particles, the field is read bilinearly.
IMPROVED_TUNING: dict = {"resample_threshold": 0.5, "sensor": {"interpolate": True}}


@dataclass
class SlamConfig:
    """What the SLAM node runs.

    Args:
        mode: one of MODES.
        particles: N of the particle filter.
        seed: seed of the filter's Generator.
        pose_channel: the poses of ``mapping`` mode.
        odometry_channel: ODOMETRY (poses) or MBOT_ENCODERS (ticks, integrated here by the
            odometry.gyrodometry component with MBOT_IMU, or odometry.odometry without the gyro).
        use_gyro: integrate MBOT_ENCODERS with the gyro (MBOT_IMU).
        start: known start pose (x [m], y [m], θ [rad]), or "uniform" (localization over the
            map's free space).
        init_std: spread of the particles around a known start (x [m], y [m], θ [rad]).
        map_size_m: side of the new map of the modes that map [m].
        meters_per_cell: its resolution [m].
        map_every: publish SLAM_MAP every k scans (0: only at flush).
        publish_particles: publish SLAM_PARTICLES every scan (filter modes).
        action, sensor, mapping: the components' parameters (None: their defaults).
        proposal: one of PROPOSALS.
        matcher: the scan matcher's parameters (`MatcherParams`; None: its defaults).
        field_cell_factor: the sensor model's (and matcher's) field is built on the map coarsened
            this many times (1: the map itself).
        grow_map: one of GROWTH — "travel": the map grows so that the robot stays GROW_MARGIN_M
            inside it; "scans": so that every beam fits; "off".
        resample_threshold: the filter resamples only when N_eff < this share of the particles
            (None: at every update, the report's filter).
        improved: the improved proposal's parameters (`ProposalParams`; None: its defaults).
        top_fraction: the share of the particles, by weight, in the pose estimate (the report's
            top 10 %; 1: the weighted mean of the whole cloud, which a cloud spread along a
            corridor by the improved proposal needs).
        graph: the pose graph closed over the key frames at flush, ``slam`` mode (`GraphParams`;
            None: none).
    """

    mode: str = "slam"
    particles: int = 1000
    seed: int = 0
    pose_channel: str = m.SLAM_POSE
    odometry_channel: str = m.ODOMETRY
    use_gyro: bool = True
    start: Sequence[float] | str = (0.0, 0.0, 0.0)
    init_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    map_size_m: float = 10.0
    meters_per_cell: float = 0.05
    map_every: int = 5
    publish_particles: bool = True
    action: ActionParams | None = None
    sensor: SensorParams | None = None
    mapping: MappingParams | None = None
    proposal: str = "odometry"
    matcher: MatcherParams | None = None
    field_cell_factor: int = 1
    grow_map: str = "travel"
    resample_threshold: float | None = None
    improved: ProposalParams | None = None
    top_fraction: float = 0.1
    graph: GraphParams | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown SLAM mode {self.mode!r}; modes: {', '.join(MODES)}")
        if self.grow_map not in GROWTH:
            raise ValueError(f"unknown map growth {self.grow_map!r}; choices: {', '.join(GROWTH)}")
        if self.proposal not in PROPOSALS:
            raise ValueError(f"unknown proposal {self.proposal!r}; proposals: {', '.join(PROPOSALS)}")
        # checked here too, in the node's own words: mapping builds no filter, and a student
        # edition withholds the reference filter whose FilterParams checks it
        if self.resample_threshold is not None and not 0.0 < self.resample_threshold <= 1.0:
            raise ValueError(f"the resampling threshold is a share of the particles in (0, 1] "
                             f"(got {self.resample_threshold})")


def tuned_config(robot: RobotConfig, components: ComponentSet = REFERENCES, *,
                 sensor_model: str | None = None, **fields) -> SlamConfig:
    """A SlamConfig with the robot preset's `TUNING` under the given `fields` (which win);
    `sensor_model` picks the sensor model (None: the preset's, else the report's endpoint model),
    with the preset's sensor parameters over it."""
    tuning = dict(TUNING.get(robot.name, {}))
    if (fields.get("proposal") or tuning.get("proposal")) == "improved":
        tuning = {**tuning, **IMPROVED_TUNING,
                  "sensor": {**tuning.get("sensor", {}), **IMPROVED_TUNING["sensor"]}}
    sensor = dict(tuning.pop("sensor", {}))
    model = sensor_model or sensor.pop("model", "endpoint")
    sensor.pop("model", None)
    if fields.get("sensor") is None:
        fields["sensor"] = components.load("slam.sensor_model").SensorParams(model=model, **sensor)
    if "action" in tuning and fields.get("action") is None:
        fields["action"] = components.load("slam.action_model").ActionParams(**tuning["action"])
    if "matcher" in tuning and fields.get("matcher") is None:
        fields["matcher"] = MatcherParams(**tuning["matcher"])
    if "graph" in tuning and fields.get("graph") is None:
        fields["graph"] = GraphParams(**tuning["graph"])
    for key in ("action", "matcher", "graph"):
        tuning.pop(key, None)
    return SlamConfig(**{**tuning, **{k: v for k, v in fields.items() if v is not None}})


class SlamNode:
    """Mapping / MCL / SLAM on a bus. See the module docstring for the modes and channels.

    Which steps a scan goes through is decided here, once, from the mode: where the pose comes
    from (the pose channel, or the filter with or without the sensor model), whether the map is
    updated, and whether the pose is published. ``last_update_ms`` is the time of the last scan's
    update [ms] (the TUI shows it).

    Args:
        config: SlamConfig.
        robot: the robot (its lidar's angle_sign, min/max range and rate matter here).
        components: the ComponentSet the node takes its components from (default: the reference
            implementations; the stack hands its registry).
        grid: the map — required for ``localization``; the starting map otherwise (default empty).
    """

    def __init__(self, config: SlamConfig = SlamConfig(), robot: RobotConfig | None = None,
                 components: ComponentSet = REFERENCES, grid: OccupancyGrid | None = None):
        self.config = config
        self.robot = robot or preset("mbot-classic")
        mode = config.mode
        self.mapping = components.load("slam.mapping")
        self.sensor_model = components.load("slam.sensor_model")
        pf = components.load("slam.particle_filter")
        if mode == "localization" and grid is None:
            raise ValueError("localization mode needs a map")
        # a map the node started from empty is rebuilt along the closed graph; a given one is kept
        self._rebuilds_map = grid is None
        if grid is None:
            grid = OccupancyGrid.empty(config.map_size_m, config.map_size_m, config.meters_per_cell)
        self.grid = grid
        self.mapping_params = config.mapping or self.mapping.MappingParams()
        self.rng = np.random.default_rng(config.seed)
        self.filter = None
        if mode != "mapping":
            params = pf.FilterParams(particles=config.particles, init_std=tuple(config.init_std),
                                     action=config.action, sensor=config.sensor,
                                     resample_threshold=config.resample_threshold,
                                     top_fraction=config.top_fraction)
            self.filter = pf.ParticleFilter(components.load("slam.action_model"), self.sensor_model,
                                            components.load("slam.resampling"), params, self.rng)
            if isinstance(config.start, str) and config.start == "uniform":
                self.filter.initialize_uniform(self.grid)
            else:
                self.filter.initialize_at(np.asarray(config.start, dtype=float))
        self.bus: Bus | None = None
        self.odometry = PoseBuffer()
        self.poses_in = PoseBuffer()
        self._dead_reckoning = None
        if config.odometry_channel == m.MBOT_ENCODERS:
            if config.use_gyro:
                self._dead_reckoning = components.load("odometry.gyrodometry").Gyrodometry(self.robot)
            else:
                self._dead_reckoning = components.load("odometry.odometry").Odometry(self.robot)
        # The mode's steps. In mapping mode the pose channel stands in for the odometry, and its
        # poses already belong with each scan's stamp (no lidar latency to take off).
        self._motion = self.poses_in if mode == "mapping" else self.odometry
        self.timing = ScanTiming(self.robot.lidar, self.mapping.moving_scan, latency=mode != "mapping")
        self._proposal = None
        self._improved = None
        if config.proposal != "odometry" and self.filter is not None:
            self._proposal = ScanMatchingProposal(config.matcher or MatcherParams())
            # the improved proposal replaces the action model inside the reference loop: a student's
            # loop or action model gets the scan-matched odometry instead, so that their code runs
            if config.proposal == "improved" and self.filter.action_model is reference_action_model \
                    and type(self.filter).update is reference_particle_filter.ParticleFilter.update:
                self._improved = config.improved or ProposalParams()
        self._estimate = {"mapping": self._pose_from_channel, "action": self._pose_from_motion,
                          "localization": self._pose_from_scan, "slam": self._pose_from_scan}[mode]
        self._maps = mode != "localization"
        # (mapping from the bus's own SLAM_POSE must not feed its poses back to itself)
        self._publishes_pose = not (mode == "mapping" and config.pose_channel == m.SLAM_POSE)
        self._pending: list[m.LidarScan] = []
        self._prev: tuple[int, np.ndarray, np.ndarray] | None = None  # (utime, odometry, pose)
        self._map_version = 0
        self._field_version = -1
        self._field = None
        # the reference field is kept up to date where the map changed, not rebuilt per scan
        self._field_keeper = None
        if self.filter is not None and self.sensor_model is reference_sensor_model:
            from mbot_lab.slam.incremental_field import IncrementalField  # the reference's companion

            self._field_keeper = IncrementalField(self.filter.sensor_params)
        self.trajectory: list[tuple[int, float, float, float]] = []
        # the key frames the pose graph closes at flush: (scan, odometry, hit endpoints)
        self._key_frames: list[tuple[m.LidarScan, np.ndarray, np.ndarray]] | None = \
            [] if config.graph is not None and mode == "slam" else None
        self._endpoints: np.ndarray | None = None
        self.closed: ClosedGraph | None = None
        self.effective_sizes: list[float] = []  # the filter's N_eff after each processed scan
        self.scans = 0
        self.last_update_ms: float | None = None

    # -- wiring -----------------------------------------------------------------------------------

    def attach(self, bus: Bus) -> None:
        self.bus = bus
        bus.subscribe(m.LIDAR, self.on_scan)
        if self.config.odometry_channel == m.MBOT_ENCODERS:
            bus.subscribe(m.MBOT_ENCODERS, self.on_encoders)
            if self.config.use_gyro:
                bus.subscribe(m.MBOT_IMU, self._dead_reckoning.add_imu)
        else:
            bus.subscribe(self.config.odometry_channel, self.on_odometry)
        if self.config.mode == "mapping":
            bus.subscribe(self.config.pose_channel, self.on_pose)

    def _publish(self, channel: str, message) -> None:
        if self.bus is not None:
            self.bus.publish(channel, message)

    # -- inputs -----------------------------------------------------------------------------------

    def on_scan(self, scan: m.LidarScan) -> None:
        self._pending.append(self.timing.scan_time(scan))
        self._drain(final=False)

    def on_odometry(self, pose: Pose2D) -> None:
        self.odometry.add(pose.utime, (pose.x, pose.y, pose.theta))
        self._drain(final=False)

    def on_encoders(self, enc: m.Encoders) -> None:
        pose = self._dead_reckoning.update(enc)
        self.odometry.add(enc.utime, (pose.x, pose.y, pose.theta))
        self._drain(final=False)

    def on_pose(self, pose: Pose2D) -> None:
        self.poses_in.add(pose.utime, (pose.x, pose.y, pose.theta))
        self._drain(final=False)

    def flush(self) -> None:
        """Process every scan still waiting, close the pose graph (``graph``) and publish the
        final map."""
        self._drain(final=True)
        if self._key_frames and (self.closed is None or len(self.closed.poses) < len(self._key_frames)):
            self._close_loops()  # (once per scan processed since: a second flush finds it closed)
        self._publish(m.SLAM_MAP, self.grid.copy())

    def _close_loops(self) -> None:
        """The pose graph over the key frames (`close_loops`); the map rebuilt along its poses."""
        scans, odometry, endpoints = zip(*self._key_frames)
        self.closed = close_loops(self.online_poses[:, 1:], np.array(odometry), list(endpoints),
                                  self.config.graph)
        if not self._rebuilds_map:
            return
        self.grid.cells[:] = 0
        prev = None
        for scan, odometry_at, pose in zip(scans, odometry, self.closed.poses):
            self._update_map(scan, odometry_at, pose, prev)
            prev = (scan.utime, odometry_at, pose)

    def _drain(self, final: bool) -> None:
        while self._pending:
            until = self._motion.last_utime
            scan = self._pending[0]
            if not final and (until is None or until < scan.utime):
                return
            self._pending.pop(0)
            self.process(scan)

    # -- one scan ---------------------------------------------------------------------------------

    def process(self, scan: m.LidarScan) -> None:
        """Estimate the pose at this (re-stamped, `ScanTiming.scan_time`) scan, update the map
        (modes that map) and publish; the pose published is the robot's at the end of the
        revolution. A scan before the first odometry (or channel pose) is skipped."""
        started = time.perf_counter()
        odometry = self._motion.at(scan.utime)
        if odometry is not None:
            self._endpoints = None
            pose = self._estimate(scan, odometry)
            if self._maps:
                self._update_map(scan, odometry, pose, self._prev)
            if self._key_frames is not None:
                self._keep_key_frame(scan, odometry)
            self._prev = (scan.utime, np.asarray(odometry, dtype=float), np.asarray(pose, dtype=float))
            self.scans += 1
            self.trajectory.append((int(scan.utime), float(pose[0]), float(pose[1]), float(pose[2])))
            # from the weights, which every filter has (a student's has no effective_size)
            self.effective_sizes.append(float("nan") if self.filter is None else
                                        reference_particle_filter.ParticleFilter.effective_sample_size(
                                            np.asarray(self.filter.weights, dtype=float)))
            self._publish_outputs(scan.utime, pose)
        self.last_update_ms = (time.perf_counter() - started) * 1e3

    def _keep_key_frame(self, scan: m.LidarScan, odometry) -> None:
        endpoints = self._endpoints
        if endpoints is None:  # the first scan: its beams as the map took them
            beams = self.timing.first_beams(scan, self._motion, odometry, odometry)
            endpoints = to_local(beams, odometry)[1][beams.hit]
        self._key_frames.append((scan, np.asarray(odometry, dtype=float), endpoints.astype(np.float32)))

    def _pose_from_channel(self, scan, odometry) -> np.ndarray:
        return odometry   # mapping: the pose channel's pose at the scan

    def _pose_from_motion(self, scan, odometry) -> np.ndarray:
        if self._prev is None:
            return self.filter.pose.copy()
        return np.array(self.filter.update(self._prev[1], odometry, None, None))

    def _pose_from_scan(self, scan, odometry) -> np.ndarray:
        if self._prev is None:
            return self.filter.pose.copy()
        prev_utime, prev_odometry, prev_pose = self._prev
        beams = self.timing.beams(scan, prev_utime, prev_odometry, odometry)
        endpoints = to_local(beams, odometry)[1]
        self._endpoints = endpoints[beams.hit]  # a beam that hit nothing says nothing about walls
        if self._proposal is None:
            return np.array(self.filter.update(prev_odometry, odometry, endpoints, self._score_field()))
        endpoints = self._endpoints
        moved = Pose2D.from_array(odometry).relative_to(Pose2D.from_array(prev_odometry))
        guess = Pose2D.from_array(prev_pose).compose(moved)
        field, table = self._fields_near(guess)
        if self._improved is not None:
            return np.array(self.filter.update_with_proposal(
                prev_odometry, odometry, endpoints, field, self._improved_draw(moved, endpoints, field, table)))
        before, after = self._proposal.step(prev_odometry, odometry, prev_pose, endpoints, table)
        return np.array(self.filter.update(before, after, endpoints, field))

    def _improved_draw(self, moved: Pose2D, endpoints: np.ndarray, field, table):
        """The improved proposal of this scan: (parents, rng) → `Proposal`."""
        sensor_model, sensor_params = self.sensor_model, self.filter.sensor_params

        def log_likelihood(poses: np.ndarray) -> np.ndarray:
            return sensor_model.log_likelihood(poses, endpoints, field, sensor_params)

        def draw(parents: np.ndarray, rng: np.random.Generator):
            return improved_proposal(parents, (moved.x, moved.y, moved.theta), endpoints, table,
                                     log_likelihood, rng, self._proposal.params, self._improved)
        return draw

    def _update_map(self, scan, odometry, pose, prev) -> None:
        """The map with `scan` at `pose`, moving from the previous scan's (utime, odometry, pose)
        `prev` (None: the first scan)."""
        if prev is None:
            beams = self.timing.first_beams(scan, self._motion, odometry, pose)
        else:
            beams = self.timing.beams(scan, prev[0], prev[2], pose)
        if self.config.grow_map != "off" and len(beams):
            reach = beams.origins[:, :2]
            if self.config.grow_map == "scans":
                reach = np.vstack((beams.endpoints, reach))
            low, high = reach.min(axis=0) - GROW_MARGIN_M, reach.max(axis=0) + GROW_MARGIN_M
            self.grid.grow_to_fit(low[0], high[0], low[1], high[1], chunk_m=GROW_CHUNK_M)
        self.mapping.update_map(self.grid, beams, self.mapping_params)
        self.grid.utime = scan.utime
        self._map_version += 1

    def _publish_outputs(self, utime: int, pose) -> None:
        if self._publishes_pose:
            self._publish(m.SLAM_POSE, Pose2D.from_array(pose, utime))
        if self.filter is not None and self.config.publish_particles:
            self._publish(m.SLAM_PARTICLES, m.Particles(utime, self.filter.particles,
                                                        self.filter.weights, self.filter.parents))
        if self._maps and self.config.map_every > 0 and self.scans % self.config.map_every == 0:
            self._publish(m.SLAM_MAP, self.grid.copy())

    def _score_field(self):
        if self._field_version != self._map_version or self._field is None:
            grid = self.grid.coarsened(self.config.field_cell_factor)
            if self._field_keeper is not None:
                self._field = self._field_keeper.field(grid)
            else:
                self._field = self.sensor_model.build_field(grid, self.filter.sensor_params)
            self._field_version = self._map_version
        return self._field

    def _fields_near(self, guess: Pose2D):
        """(the sensor model's field, the matcher's table) of the map within reach of the scan at
        `guess`: the lidar's clear range, the matcher's (wider) window and a margin."""
        matcher = self._proposal.params
        reach = max(matcher.linear_window, matcher.wide_linear_window or 0.0)
        radius = self.robot.lidar.clear_range + reach + GROW_MARGIN_M
        local = self.grid.window(guess.x, guess.y, radius).coarsened(self.config.field_cell_factor)
        field = self.sensor_model.build_field(local, self.filter.sensor_params)
        if self.sensor_model is reference_sensor_model and field.model == "likelihood_field":
            return field, field  # the reference likelihood field is a matcher table already
        return field, matcher_table(local, matcher)

    @property
    def online_poses(self) -> np.ndarray:
        """(K, 4) [utime, x, y, θ] of every processed scan, as published."""
        return np.array(self.trajectory, dtype=float).reshape(-1, 4)

    @property
    def poses(self) -> np.ndarray:
        """(K, 4) [utime, x, y, θ] of every processed scan: the closed graph's after flush
        (``graph``), else as published."""
        online = self.online_poses
        if self.closed is None:
            return online
        return np.column_stack((online[:, 0], self.closed.poses))
