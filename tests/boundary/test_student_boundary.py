"""The student boundary through the real commands: whatever a student function does, the command
says it in one sentence naming the student's file (and line), exits 2, and never shows a
traceback; prints go to stderr, so --json stays JSON; results equal those of in-process runs."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from mbot_lab.components import Registry, reference_module

# student files that wrap the reference's own functions: the full package only
pytestmark = pytest.mark.reference

LOG = Path(__file__).resolve().parents[1] / "data" / "logs" / "sweep_drive_square_10mx10m_5cm.log"

ACTION_HEADER = """
from mbot_lab.slam.action_model import ActionParams, motion_deltas, robot_moved
from mbot_lab.slam.action_model import sample_action as _reference
CALLS = [0]

def sample_action(particles, prev_odometry, odometry, rng, params=ActionParams()):
    CALLS[0] += 1
    if CALLS[0] >= 3:
        {body}
    return _reference(particles, prev_odometry, odometry, rng, params)
"""


def _submission(tmp_path: Path, body: str, timeout_s: float | None = None) -> Path:
    root = tmp_path / "submission"
    (root / "slam").mkdir(parents=True)
    (root / "slam" / "action_model.py").write_text(ACTION_HEADER.format(body=body))
    if timeout_s is not None:
        (tmp_path / "mbot-lab.toml").write_text(f'[timeouts]\n"slam.action_model" = {timeout_s}\n')
    return root


def _replay(tmp_path: Path, submission: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mbot_lab.cli", "replay", str(LOG), "--mode", "action",
         "--particles", "50", "--student", "slam.action_model", "--submission", str(submission),
         "--json", *extra], capture_output=True, text=True, cwd=tmp_path, timeout=120)


CASES = {
    "raises": ("raise ValueError('odometry went backwards')",
               r"sample_action\(\) in submission/slam/action_model.py:9 raised ValueError: "
               r"odometry went backwards"),
    "sys.exit": ("raise SystemExit(0)", r"sample_action\(\) in submission/slam/action_model.py:9 "
                                        r"called sys.exit\(0\)"),
    "os._exit": ("import os; os._exit(3)", r"sample_action\(\) in submission/slam/action_model.py "
                                           r"ended the student's process with exit status 3"),
    "wrong shape": ("return particles[:, :2]",
                    r"sample_action\(\) in submission/slam/action_model.py:6 returned an array of "
                    r"shape \(50, 2\); the new particles must be \(50, 3\), the shape of particles"),
    "half the particles": ("return particles[: len(particles) // 2]",
                           r"returned an array of shape \(25, 3\); the new particles must be \(50, 3\)"),
    "nan": ("return particles * float('nan')", r"returned the new particles with 150 NaN or "
                                               r"infinite values"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_failing_student_function_is_one_sentence_with_its_file(tmp_path, case):
    body, sentence = CASES[case]
    result = _replay(tmp_path, _submission(tmp_path, body))
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("mbot-lab:")]
    assert len(lines) == 1
    import re
    # replay names the scan where the run stopped, then the boundary's sentence
    assert re.match(r"mbot-lab: stopped at scan \d+ of 125: student component slam.action_model: ",
                    lines[0]), lines[0]
    assert re.search(sentence, lines[0]), lines[0]
    assert result.stdout == ""


def test_a_student_call_that_never_returns_is_stopped_by_name(tmp_path):
    result = _replay(tmp_path, _submission(tmp_path, "while True: pass", timeout_s=1.5))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert ("student component slam.action_model: sample_action() in "
            "submission/slam/action_model.py has been running for 2 s (limit 1.5 s); it was stopped"
            in result.stderr)


def test_student_prints_go_to_stderr_and_json_stays_json(tmp_path):
    result = _replay(tmp_path, _submission(tmp_path, "print('particles:', particles.shape)"))
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    assert data["scans"] > 100
    assert "particles: (50, 3)" in result.stderr


def test_the_student_process_gives_the_same_numbers_as_this_process(tmp_path):
    """A reference copied into a submission, run in its own process and in this one: the
    random draws, the in-place map updates and the returned arrays are the same."""
    root = tmp_path / "submission"
    (root / "slam").mkdir(parents=True)
    for name in ("action_model", "mapping", "resampling"):
        (root / "slam" / f"{name}.py").write_text(
            Path(reference_module(f"slam.{name}").__file__).read_text())
    runs = []
    for isolation in ("process", "in-process"):
        result = subprocess.run(
            [sys.executable, "-m", "mbot_lab.cli", "replay", str(LOG), "--mode", "slam",
             "--particles", "100", "--student", "slam.action_model,slam.mapping,slam.resampling",
             "--submission", str(root), "--json", *(["--in-process"] if isolation == "in-process" else [])],
            capture_output=True, text=True, cwd=tmp_path, timeout=300)
        assert result.returncode == 0, result.stderr
        runs.append(json.loads(result.stdout))
    assert runs[0]["rmse"] == runs[1]["rmse"]
    assert math.isfinite(runs[0]["rmse"]["aligned"]["position"])


def test_an_unfilled_stub_in_the_student_process_names_the_function_to_write(pristine_stubs):
    registry = Registry.from_spec("slam.resampling", submission=pristine_stubs)
    try:
        module = registry.load("slam.resampling")
        with pytest.raises(Exception, match=r"slam.resampling is still the stub: write "
                                            r"low_variance_resample\(\) in .*slam/resampling.py"):
            module.low_variance_resample(np.zeros((4, 3)), np.full(4, 0.25), np.random.default_rng(0))
    finally:
        registry.close()


def test_sys_exit_at_import_is_a_sentence(tmp_path):
    root = tmp_path / "submission"
    (root / "slam").mkdir(parents=True)
    (root / "slam" / "action_model.py").write_text("import sys\nsys.exit(0)\n")
    result = _replay(tmp_path, root)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert ("student component slam.action_model: importing submission/slam/action_model.py:2 "
            "called sys.exit(0)") in result.stderr


def test_project_file_rejects_misspelt_keys(tmp_path):
    from mbot_lab.errors import ConfigError

    (tmp_path / "mbot-lab.toml").write_text('submision = "."\n')
    with pytest.raises(ConfigError, match="unknown key 'submision'; the keys are submission, "
                                          "components, timeouts"):
        Registry.from_spec(None, project_file=tmp_path / "mbot-lab.toml")


def test_plan_test_reports_os_exit_of_a_student_planner(tmp_path):
    root = tmp_path / "submission"
    (root / "planning").mkdir(parents=True)
    (root / "planning" / "astar.py").write_text(textwrap.dedent("""
        from mbot_lab.planning.astar import PlannerParams, PlanResult, plan, plan_cells
        from mbot_lab.planning.astar import Planner as _Reference

        class Planner(_Reference):
            def plan(self, start, goal):
                import os
                os._exit(0)
    """))
    result = subprocess.run([sys.executable, "-m", "mbot_lab.cli", "plan-test", "empty",
                             "--repeats", "1", "--student", "planning.astar", "--submission",
                             str(root), "--json"], capture_output=True, text=True, cwd=tmp_path,
                            timeout=120)
    assert result.returncode == 2
    assert result.stdout == ""
    assert ("mbot-lab: student component planning.astar: Planner.plan() in "
            "submission/planning/astar.py ended the student's process with exit status 0") in result.stderr


PLANNER = textwrap.dedent("""
    import numpy as np
    from mbot_lab.planning.astar import PlannerParams, PlanResult, plan_cells
    from mbot_lab.planning.astar import Planner as _Reference

    class Planner(_Reference):
        def plan(self, start, goal):
            result = _Reference.plan(self, start, goal)
            return PlanResult(result.reason, {change}, result.cells, result.cost)

    def plan(grid, start, goal, params=PlannerParams()):
        return Planner(grid, params).plan(start, goal)
""")


@pytest.mark.parametrize("change, sentence", [
    ("result.poses[:, :2]", r"returned an array of shape \(\d+, 2\); PlanResult.poses must be \(N, 3\)"),
    ("result.poses.T.copy()", r"returned an array of shape \(3, \d+\); PlanResult.poses must be \(N, 3\)"),
    ("result.poses * np.nan", r"returned PlanResult.poses with \d+ NaN or infinite values"),
])
def test_plan_refuses_a_malformed_student_path(tmp_path, change, sentence):
    import re

    root = tmp_path / "submission"
    (root / "planning").mkdir(parents=True)
    (root / "planning" / "astar.py").write_text(PLANNER.replace("{change}", change))
    result = subprocess.run([sys.executable, "-m", "mbot_lab.cli", "plan", str(MAZE), "--start", "0", "0",
                             "--goal", "-1.4", "1.9", "--student", "planning.astar", "--submission",
                             str(root), "--json"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert result.returncode == 2 and result.stdout == ""
    assert "Traceback" not in result.stderr
    assert re.search(r"mbot-lab: student component planning.astar: Planner.plan\(\) in "
                     r"submission/planning/astar.py:\d+ " + sentence, result.stderr), result.stderr


MAZE = Path(__file__).resolve().parents[2] / "worlds" / "astar" / "maze.map"


def test_an_unfilled_stub_names_its_component_through_the_boundary(pristine_stubs):
    """The grader tells "this stage's stub" from "another component this check runs" by the
    error's component, in this process and from the student's."""
    from mbot_lab.components import Registry
    from mbot_lab.errors import StubNotImplemented

    for isolation in ("process", "in-process"):
        registry = Registry.from_spec("slam.resampling", pristine_stubs, project_file="/nonexistent",
                                      isolation=isolation)
        try:
            with pytest.raises(StubNotImplemented) as caught:
                registry.load("slam.resampling").low_variance_indices(np.ones(4) / 4, np.random.default_rng(0))
        finally:
            registry.close()
        assert caught.value.component == "slam.resampling"


def test_a_stub_reached_from_the_students_own_code_is_named_as_that_stub(pristine_stubs, tmp_path):
    """A gyrodometry written on top of the odometry stub: the stub that is still to write is the
    odometry's, and the sentence says so (the grader skips the check until it is written)."""
    import shutil

    from mbot_lab.components import Registry
    from mbot_lab.errors import StubNotImplemented

    submission = tmp_path / "submission"
    shutil.copytree(pristine_stubs, submission)
    gyro = next(submission.rglob("odometry/gyrodometry.py"))
    gyro.write_text(gyro.read_text() + "\n\ndef gyrodometry_step(*args, **kwargs):\n"
                    "    from assignments.odometry.odometry import odometry_step\n"
                    "    return odometry_step(*args, **kwargs)\n")
    for isolation in ("process", "in-process"):
        registry = Registry.from_spec("odometry.gyrodometry,odometry.odometry", submission,
                                      project_file="/nonexistent", isolation=isolation)
        try:
            with pytest.raises(StubNotImplemented) as caught:
                registry.load("odometry.gyrodometry").gyrodometry_step(0.0, 0.0, 0.0, 0.0)
        finally:
            registry.close()
        assert caught.value.component == "odometry.odometry"
        assert "odometry.odometry is still the stub: write odometry_step() in" in str(caught.value)
