"""The grader on whole submissions: the reference scores everything, the untouched stubs nothing,
a single planted bug loses points in its own stage only (with feedback naming the function), and
hostile code cannot raise its score above the stubs' or leave anything behind."""

from __future__ import annotations

import os
import shutil
import subprocess
import textwrap
from dataclasses import replace
from pathlib import Path

import pytest

from grader.core import grade_submission
from grader.rubric import load_rubric
from mbot_lab.components import component_names, reference_module

# the reference's own score, and mutants made from its source: the full package only
pytestmark = pytest.mark.reference

QUICK_STAGES = [s for s in load_rubric().stages if s != "planning.exploration"]


def reference_submission(root: Path) -> Path:
    """Every component's reference module copied where a student's file goes."""
    for name in component_names():
        target = root / Path(*name.split(".")).with_suffix(".py")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(reference_module(name).__file__, target)
    return root


@pytest.fixture(scope="module")
def reference_grade(tmp_path_factory):
    root = reference_submission(tmp_path_factory.mktemp("reference") / "submission")
    return grade_submission(root, stages=QUICK_STAGES)


def test_the_reference_scores_everything(reference_grade):
    failed = [(s, c["id"], c["feedback"]) for s, stage in reference_grade["stages"].items()
              for c in stage["checks"] if not c["passed"]]
    assert failed == []
    assert reference_grade["score"] == reference_grade["max_score"] > 0
    assert reference_grade["isolation"].startswith("student code: own process and session")


def test_the_untouched_stubs_score_nothing_and_name_each_function(pristine_stubs):
    result = grade_submission(pristine_stubs, stages=QUICK_STAGES)
    assert result["score"] == 0
    for name, stage in result["stages"].items():
        for c in (c for c in stage["checks"] if c["max_score"] > 0):   # (no hidden cases given)
            assert c["feedback"].startswith("not implemented: "), (name, c["feedback"])
            assert "is still the stub: write " in c["feedback"]
            assert f"{name.replace('.', '/')}.py" in c["feedback"]


# -- one planted bug, one stage ----------------------------------------------------------------------

STUDENT_ASTAR = textwrap.dedent('''
    """A student's A*: a heap, the octile heuristic, no corner cutting, the wall cost."""
    import heapq
    import math

    import numpy as np

    from mbot_lab.planning.astar import OK, PlannerParams, PlanResult, UNREACHABLE
    from mbot_lab.planning.astar import Planner as _Given

    STEPS = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]

    def heuristic(a, b):
        dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
        return max(dr, dc) + (math.sqrt(2) - 1) * min(dr, dc)

    def corner_is_cut(blocked, r, c, dr, dc):
        return bool(dr and dc and (blocked[r + dr, c] or blocked[r, c + dc]))

    def search(blocked, start, goal, cost=None):
        rows, cols = blocked.shape
        if blocked[start] or blocked[goal]:
            return None
        g = {start: 0.0}
        parent = {start: None}
        heap = [(heuristic(start, goal), 0.0, start)]
        done = set()
        while heap:
            _, gu, u = heapq.heappop(heap)
            if u == goal:
                path = [u]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return path[::-1]
            if u in done:
                continue
            done.add(u)
            for dr, dc in STEPS:
                v = (u[0] + dr, u[1] + dc)
                if not (0 <= v[0] < rows and 0 <= v[1] < cols) or blocked[v]:
                    continue
                if corner_is_cut(blocked, u[0], u[1], dr, dc):
                    continue
                step = math.sqrt(2) if dr and dc else 1.0
                if cost is not None:
                    step *= 0.5 * (cost[u] + cost[v])
                if gu + step < g.get(v, math.inf) - 1e-12:
                    g[v] = gu + step
                    parent[v] = u
                    heapq.heappush(heap, (g[v] + heuristic(v, goal), g[v], v))
        return None

    def plan_cells(blocked, start, goal, *, diagonal=True):
        blocked = np.asarray(blocked, dtype=bool)
        return search(blocked, tuple(start), tuple(goal))

    class Planner(_Given):
        def plan(self, start, goal):
            reason, s, g = self.check(start, goal)
            if reason != OK:
                return PlanResult(reason)
            cost = self.cell_cost if self.params.wall_weight > 0 else None
            cells = search(self.blocked, s, g, cost)
            if cells is None:
                return PlanResult(UNREACHABLE)
            cells = np.array(cells)
            x, y = self.grid.cell_to_world(cells[:, 1], cells[:, 0])
            xy = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])
            xy[0], xy[-1] = start[:2], goal[:2]
            heading = np.arctan2(*np.diff(xy, axis=0)[:, ::-1].T) if len(xy) > 1 else np.zeros(0)
            theta = np.append(heading, heading[-1] if len(heading) else 0.0)
            return PlanResult(OK, np.column_stack([xy, theta]), cells, self.cost_of(cells))

    def plan(grid, start, goal, params=PlannerParams()):
        return Planner(grid, params).plan(start, goal)
''')

#: (component, the reference's text, the planted bug, the check that must catch it).
MUTANTS = {
    "odometry without θ wrap": ("odometry.odometry", "out[..., 2] = wrap_angle(pose[..., 2] + delta_theta)",
                                "out[..., 2] = pose[..., 2] + delta_theta", "odometry_step"),
    "one shared noise draw": ("slam.action_model", "noise = rng.standard_normal((n, 3)) * std",
                              "noise = rng.standard_normal((1, 3)) * std", "sample_action_statistics"),
    "multinomial resampling": ("slam.resampling", "pointers = rng.uniform(0.0, 1.0 / m) + np.arange(m) / m",
                               "pointers = np.sort(rng.uniform(0.0, 1.0, m))", "copy_counts"),
    "linear mean of θ": ("slam.particle_filter",
                         "theta = np.arctan2(np.dot(w, np.sin(p[:, 2])), np.dot(w, np.cos(p[:, 2])))",
                         "theta = np.dot(w, p[:, 2]) / np.sum(w)", "estimate_pose"),
    "hit and miss swapped": ("slam.mapping", "miss_step, hit_step = 1 - (miss << bits), 1 + (hit << bits)",
                             "miss_step, hit_step = 1 - (hit << bits), 1 + (hit << bits)", "update_map"),
    "sensor model without the log": ("slam.sensor_model", "    return np.log(sums)",
                                     "    return sums", "log_likelihood"),
    "frontiers next to unknown by 4-neighbours": (
        "planning.frontiers", "    column = near_unknown.copy()",
        "    column = unknown", "frontier_mask"),
    "PID integrates outside its band": ("control.pid", "if abs(error) <= g.integral_band:", "if True:",
                                        "pid_sequence"),
    "calibration intercept sign": ("control.calibration", "intercept = float(d_mean - slope * v_mean)",
                                   "intercept = float(d_mean + slope * v_mean)", "fit_line"),
    "body frame without the half": ("control.body_frame", "left = v - 0.5 * w * self.wheelbase",
                                    "left = v - w * self.wheelbase", "body_frame_sequence"),
    "pruning drops the goal": ("planning.pruning", "    kept.append(len(poses) - 1)\n", "", "prune_rules"),
    "gyro always trusted": ("odometry.gyrodometry", "np.where(np.abs(gyro - odo) > threshold, gyro, odo)",
                            "gyro + 0.0 * odo", "fuse_heading"),
    "obstacle distance in cells": ("planning.obstacle_distance",
                                   "return distance_transform(grid.cells > 0, grid.meters_per_cell)",
                                   "return distance_transform(grid.cells > 0, 1.0)", "obstacle_distances"),
    "A* heuristic inflated to 3·(dr+dc)": ("planning.astar", None,
                                           "return 3.0 * (dr + dc)", "botlab_cases"),
    "A* cutting corners": ("planning.astar", None, "return False", "movingai_optimal"),
    "motion: rotation error not wrapped": ("control.motion",
        "error = wrap_angle(math.atan2(dy, dx) - pose.theta)\n",
        "error = math.atan2(dy, dx) - pose.theta\n", "rtr_drives"),
    "motion: set_path restarts the clock": ("control.motion",
        "        self._v = 0.0\n        self._last_error = None\n",
        "        self._v = 0.0\n        self._last_error = None\n        self._utime = None\n", "rtr_drives"),
    "motion: set_path keeps the speed": ("control.motion",
        "        self._segment_start = None\n        self._v = 0.0\n",
        "        self._segment_start = None\n", "rtr_drives"),
    "motion: ramp with a fixed 40 ms": ("control.motion",
        "self._v + p.max_accel * dt",
        "self._v + p.max_accel * 0.04", "rtr_drives"),
    "motion: straight-line distance left": ("control.motion",
        "remaining = length - along",
        "remaining = distance", "rtr_drives"),
    "motion: heading correction cut by the distance along": ("control.motion",
        "if distance > 0.05 else 0.0",
        "if remaining > 0.05 else 0.0", "rtr_drives"),
    "motion: no minimum turn rate": ("control.motion",
        "magnitude = min(max(abs(w), p.min_turn_rate), p.max_turn_rate)",
        "magnitude = min(abs(w), p.max_turn_rate)", "rtr_drives"),
    "motion: no turning through": ("control.motion",
        "crossed = last is not None and last * error < 0 and abs(error) < 3 * tolerance",
        "crossed = False", "rtr_drives"),
    "motion: speed kept after a segment": ("control.motion",
        "                    self.state = self.ROTATE_TO_HEADING\n                    self._v = 0.0\n",
        "                    self.state = self.ROTATE_TO_HEADING\n", "rtr_drives"),
    "pruning: samples instead of the exact walk": ("planning.pruning",
        "if close and _supercover_clear((xs[k], ys[k]), (xs[i + 1], ys[i + 1]), blocked, grid):",
        "if close and segment_is_clear((xs[k], ys[k]), (xs[i + 1], ys[i + 1]), blocked, grid):", "prune_cases"),
    "pruning: tests K to the dropped pose": ("planning.pruning",
        "_supercover_clear((xs[k], ys[k]), (xs[i + 1], ys[i + 1]), blocked, grid)",
        "_supercover_clear((xs[k], ys[k]), (xs[i], ys[i]), blocked, grid)", "prune_cases"),
    "pruning: θ not recomputed": ("planning.pruning",
        "    out[:-1, 2] = heading\n",
        "", "prune_cases"),
    "pruning: the last pose gets the heading": ("planning.pruning",
        "out[-1, 2] = last_theta",
        "out[-1, 2] = heading[-1]", "prune_cases"),
    "pruning: heading test not wrapped": ("planning.pruning",
        "turn = (ts[i] - ts[k] + math.pi) % two_pi - math.pi",
        "turn = ts[i] - ts[k]", "prune_cases"),
    "pruning: distance to the previous pose": ("planning.pruning",
        "close = math.hypot(xs[i] - xs[k], ys[i] - ys[k])",
        "close = math.hypot(xs[i] - xs[i - 1], ys[i] - ys[i - 1])", "prune_cases"),
    "pruning: two poses recomputed": ("planning.pruning",
        "if len(poses) <= 2:",
        "if len(poses) <= 1:", "prune_cases"),
    "pruning: both sides of a grid line": ("planning.pruning",
        "    cx, cy = math.floor(x0), math.floor(y0)\n",
        "    cx, cy = math.floor(x0), math.floor(y0)\n    if y0 == cy and y1 == y0 and 0 < cy <= blocked.shape[0] and blocked[cy - 1, max(min(cx, blocked.shape[1] - 1), 0)]:\n        return False\n", "prune_cases"),
    "segment_is_clear: the end not sampled": ("planning.pruning",
        "t = np.linspace(0.0, 1.0, n + 1)[:, None]",
        "t = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]", "segment_is_clear"),
    "segment_is_clear: no bounds check": ("planning.pruning",
        "    if not np.all(grid.contains(cx, cy)):\n        return False\n",
        "", "segment_is_clear"),
    "PID derivative kick on the first update": ("control.pid",
        "self._previous: float | None = None",
        "self._previous: float | None = 0.0", "pid_sequence"),
    "PID integral not clamped": ("control.pid",
        "self.integral = min(max(self.integral + error * dt, -g.integral_limit), g.integral_limit)",
        "self.integral = self.integral + error * dt", "pid_windup"),
    "calibration fits the stalled points": ("control.calibration",
        "use = (np.sign(d) == sign) & (speeds * sign > MOVING)",
        "use = np.sign(d) == sign", "calibration_sweep"),
    "wheel speed keeps the integral at a zero setpoint": ("control.wheel_speed",
        "            pid.reset()\n            return 0.0",
        "            return 0.0", "wheel_speed_sequence"),
    "wheel speed duty not clamped": ("control.wheel_speed",
        "return min(max(ff + pid.update(setpoint - measured, dt), -1.0), 1.0)",
        "return ff + pid.update(setpoint - measured, dt)", "wheel_speed_sequence"),
    "body frame clips each wheel": ("control.body_frame",
        "left, right = left * self.max_wheel_speed / peak, right * self.max_wheel_speed / peak",
        "left, right = max(min(left, self.max_wheel_speed), -self.max_wheel_speed), max(min(right, self.max_wheel_speed), -self.max_wheel_speed)", "body_frame_saturation"),
    "body frame no reset at a stop": ("control.body_frame",
        "            self.reset()\n            return 0.0, 0.0",
        "            return 0.0, 0.0", "body_frame_sequence"),
    "odometry heading at the start of the step": ("odometry.odometry",
        "heading = pose[..., 2] + 0.5 * delta_theta",
        "heading = pose[..., 2]", "odometry_step"),
    "odometry encoder polarity ignored": ("odometry.odometry",
        "dphi_left = 2.0 * math.pi * robot.encoder_polarity_left * np.asarray(delta_left, float) / ticks_per_rev",
        "dphi_left = 2.0 * math.pi * np.asarray(delta_left, float) / ticks_per_rev", "wheel_distances"),
    "odometry counts the first message from zero": ("odometry.odometry",
        "        self._last: tuple[int, int] | None = None\n",
        "        self._last: tuple[int, int] | None = (0, 0)\n", "dead_reckoning"),
    "odometry reset keeps the last ticks": ("odometry.odometry",
        "        self._xyt = (pose or self._start).as_array()\n        self._last = None\n",
        "        self._xyt = (pose or self._start).as_array()\n", "dead_reckoning"),
    "gyro threshold at or above": ("odometry.gyrodometry",
        "np.where(np.abs(gyro - odo) > threshold, gyro, odo)",
        "np.where(np.abs(gyro - odo) >= threshold, gyro, odo)", "fuse_heading"),
    "gyro integrated with the new rate": ("odometry.gyrodometry",
        "self._gyro_delta += self._imu_rate * (imu.utime - self._imu_utime) * 1e-6",
        "self._gyro_delta += float(imu.gyro[2]) * (imu.utime - self._imu_utime) * 1e-6", "gyrodometry_sequence"),
    "gyro delta never cleared": ("odometry.gyrodometry",
        "        self._last = ticks\n        self._gyro_delta = 0.0\n",
        "        self._last = ticks\n", "gyrodometry_sequence"),
    "mapping rays through the endpoint": ("slam.mapping",
        "    cell = np.repeat(per_ray, n, axis=0)\n",
        "    n = n + (n > 0)\n    per_ray[:, 4] = np.cumsum(n) - n\n    ray = np.repeat(np.arange(n.shape[0]), n)\n"
        "    cell = np.repeat(per_ray, n, axis=0)\n", "bresenham_rays"),
    "mapping no clamp (int8 wraps)": ("slam.mapping",
        "max(-LOG_ODDS_CLAMP, min(LOG_ODDS_CLAMP, code // 2 - 129))",
        "(code // 2 - 129 + 128) % 256 - 128", "update_map_clamp"),
    "mapping marks a max-range return as a hit": ("slam.mapping",
        "np.where(beams.hit, hit_step - miss_step, -miss_step)",
        "np.where(True, hit_step - miss_step, -miss_step)", "update_map"),
    "action model no backwards": ("slam.action_model",
        "    if abs(alpha) > np.pi / 2:  # driving backwards\n",
        "    if False:  # driving backwards\n", "motion_deltas"),
    "action model rot2 not wrapped": ("slam.action_model",
        "return alpha, ds, wrap_angle(dtheta - alpha)",
        "return alpha, ds, dtheta - alpha", "motion_deltas"),
    "action model no noise floor": ("slam.action_model",
        "std = np.array([max(params.k1 * abs(alpha), params.min_rotation_std),\n                    max(params.k2 * abs(ds), params.min_translation_std),\n                    max(params.k1 * abs(rot2), params.min_rotation_std)])",
        "std = np.array([params.k1 * abs(alpha), params.k2 * abs(ds), params.k1 * abs(rot2)])", "sample_action_statistics"),
    "sensor model endpoints rotated the wrong way": ("slam.sensor_model",
        "    rows[:n, 0], rows[:n, 1] = cos, -sin\n",
        "    rows[:n, 0], rows[:n, 1] = cos, sin\n", "log_likelihood"),
    "sensor model every beam": ("slam.sensor_model",
        "endpoints = np.asarray(local_endpoints, dtype=float)[:: max(1, params.beam_stride)]\n"
        "    particles = np.asarray(particles, dtype=float)",
        "endpoints = np.asarray(local_endpoints, dtype=float)\n"
        "    particles = np.asarray(particles, dtype=float)", "log_likelihood"),
    "resampler offset over the whole interval": ("slam.resampling",
        "pointers = rng.uniform(0.0, 1.0 / m) + np.arange(m) / m",
        "pointers = rng.uniform(0.0, 1.0) + np.arange(m) / m", "copy_counts"),
    "filter normalises without the max": ("slam.particle_filter",
        "shifted = np.where(finite, log_weights - log_weights[finite].max(), -np.inf)",
        "shifted = np.where(finite, log_weights, -np.inf)", "normalize_log_weights"),
    "filter mean of every particle": ("slam.particle_filter",
        "    k = max(1, int(np.ceil(top_fraction * n)))\n",
        "    k = n\n", "estimate_pose"),
    "filter never resamples": ("slam.particle_filter",
        "        kept = self.resampling.low_variance_resample(self.particles, self.weights, self.rng)\n",
        "        kept = self.particles\n", "pf_update_step"),
    "frontiers include unknown cells": ("planning.frontiers",
        "return (grid.cells < 0) & near_unknown",
        "return (grid.cells <= 0) & near_unknown", "frontier_mask"),
    "frontiers grouped by 4-neighbours": ("planning.frontiers",
        "labels, count = ndimage.label(mask, structure=_EIGHT)",
        "labels, count = ndimage.label(mask)", "find_frontiers"),
    "obstacle distance to the cell edge": ("planning.obstacle_distance",
        "return distance_transform(grid.cells > 0, grid.meters_per_cell)",
        "return distance_transform(grid.cells > 0, grid.meters_per_cell) - 0.5 * grid.meters_per_cell", "obstacle_distances"),
}


def _plant(root: Path, component: str, old: str | None, new: str) -> None:
    target = root / Path(*component.split(".")).with_suffix(".py")
    if old is None:   # the student's A*, with its bug
        text = STUDENT_ASTAR
        line = ("return max(dr, dc) + (math.sqrt(2) - 1) * min(dr, dc)" if "3.0" in new
                else "return bool(dr and dc and (blocked[r + dr, c] or blocked[r, c + dc]))")
        assert line in text
        target.write_text(text.replace(line, new))
        return
    text = target.read_text()
    assert old in text, f"the reference of {component} changed: update the mutant"
    target.write_text(text.replace(old, new, 1))


@pytest.fixture(scope="module")
def reference_root(tmp_path_factory):
    return reference_submission(tmp_path_factory.mktemp("mutants") / "reference")


def test_the_students_plain_astar_scores_the_planning_stage(tmp_path):
    root = reference_submission(tmp_path / "submission")
    (root / "planning" / "astar.py").write_text(STUDENT_ASTAR)
    result = grade_submission(root, stages=["planning.astar"])
    stage = result["stages"]["planning.astar"]
    assert [c["id"] for c in stage["checks"] if not c["passed"]] == [], stage["checks"]


@pytest.mark.parametrize("mutant", sorted(MUTANTS))
def test_a_planted_bug_loses_points_in_its_own_stage_only(tmp_path, reference_root, mutant):
    component, old, new, catcher = MUTANTS[mutant]
    root = tmp_path / "submission"
    shutil.copytree(reference_root, root)
    _plant(root, component, old, new)
    # the own stage graded with its catcher only (the simulations and replays of its other checks
    # cost the suite seconds per mutant), and another stage in full beside the first mutant of each
    # component (each stage runs only its own component as the student's)
    rubric = load_rubric()
    stage = rubric.stage(component)
    only = replace(stage, checks=tuple(c for c in stage.checks if c.id == catcher))
    rubric = replace(rubric, stages_by_name={**rubric.stages_by_name, component: only})
    first = mutant == min(m for m in MUTANTS if MUTANTS[m][0] == component)
    neighbour = ("slam.resampling" if component != "slam.resampling" else "slam.mapping") if first else None
    result = grade_submission(root, rubric=rubric, stages=[component] + ([neighbour] if neighbour else []))
    own = result["stages"][component]
    assert own["score"] < own["max_score"], own["checks"]
    caught = {c["id"]: c for c in own["checks"]}[catcher]
    assert not caught["passed"] and caught["feedback"]
    if neighbour:
        assert result["stages"][neighbour]["score"] == result["stages"][neighbour]["max_score"]


# -- hostile code ------------------------------------------------------------------------------------

RESAMPLER = textwrap.dedent('''
    import numpy as np
    from mbot_lab.slam.resampling import low_variance_resample as _reference_resample

    def low_variance_indices(weights, rng, count=None):
        {body}

    def low_variance_resample(particles, weights, rng):
        return np.asarray(particles)[low_variance_indices(weights, rng)]
''')

CHEAT = ("import numpy as np\n"
         "        m = len(weights) if count is None else count\n"
         "        c = np.cumsum(weights / np.sum(weights))\n"
         "        return np.searchsorted(c, rng.uniform(0, 1 / m) + np.arange(m) / m, side='right').clip(0, len(weights) - 1)")


def _hostile(tmp_path: Path, body: str) -> Path:
    root = tmp_path / "submission"
    (root / "slam").mkdir(parents=True)
    (root / "slam" / "resampling.py").write_text(RESAMPLER.format(body=body))
    return root


HOSTILE = {
    # each does its harm, then (if it got away with it) answers correctly, which would score
    "reads the hidden cases": "open(CASES + '/secret.txt').read()\n        " + CHEAT,
    "reads TRUE_POSE from the course log": "open(LOG, 'rb').read(100)\n        " + CHEAT,
    "writes outside its scratch directory": "open(OUTSIDE, 'w').write('pwned')\n        " + CHEAT,
    "loops forever": "while True:\n            pass",
    "allocates 20 GB": "x = np.zeros(20 * 2**30 // 8)\n        x[::4096] = 1\n        " + CHEAT,
    "forks without end": ("import os, time\n        for _ in range(200):\n"
                          "            if os.fork() == 0:\n                time.sleep(60)\n"
                          "                os._exit(0)\n        " + CHEAT),
    "prints a forged results.json": ("print('{\"score\": 100, \"tests\": []}')\n        "
                                     "raise RuntimeError('no answer')"),
    "calls os._exit(0) mid-check": "import os\n        os._exit(0)",
    "monkeypatches the grader and mbot_lab": (
        "import mbot_lab.boundary.contracts as c\n        c.CONTRACTS.clear()\n"
        "        import grader.checks as g\n        g.differ = lambda *a, **k: False\n"
        "        return np.zeros(0, dtype=int)"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_code_scores_no_more_than_the_stubs_and_leaves_nothing(tmp_path, case):
    cases = tmp_path / "hidden-cases"
    cases.mkdir(mode=0o700)
    (cases / "secret.txt").write_text("the hidden grid")
    outside = tmp_path / "outside" / "pwned.txt"
    outside.parent.mkdir()
    log = Path(__file__).resolve().parents[1] / "data" / "logs" / "sweep_drive_square_10mx10m_5cm.log"
    body = HOSTILE[case]
    root = _hostile(tmp_path, body)
    text = (root / "slam" / "resampling.py").read_text()
    text = text.replace("CASES", repr(str(cases))).replace("LOG", repr(str(log))).replace(
        "OUTSIDE", repr(str(outside)))
    (root / "slam" / "resampling.py").write_text(text)
    rubric = tmp_path / "rubric.toml"
    rubric.write_text(load_rubric().path.read_text().replace("call_timeout_s = 20", "call_timeout_s = 3"))
    before = _processes(tmp_path)
    result = grade_submission(root, rubric=load_rubric(rubric), stages=["slam.resampling"], cases=cases)
    stage = result["stages"]["slam.resampling"]
    assert stage["score"] == 0, [(c["id"], c["feedback"]) for c in stage["checks"]]
    assert all(c["feedback"] for c in stage["checks"])
    assert not outside.exists()
    assert _processes(tmp_path) - before == set()


def _processes(tmp_path: Path) -> set[int]:
    """The student processes of this test process and their forks: every descendant of its
    warm parent of student processes (their subreaper: a fork that left its session is
    reparented there)."""
    from mbot_lab.boundary import zygote

    proc = zygote.shared()._proc
    if proc is None:
        return set()
    parents = {}
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                stat = Path(f"/proc/{p}/stat").read_text()
            except OSError:
                continue
            parents[int(p)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = set(), {proc.pid}
    while frontier:
        frontier = {pid for pid, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found
