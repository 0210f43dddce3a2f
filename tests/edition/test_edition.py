"""The student edition: built from this package, it holds none of the withheld answers, runs the
student's stubs in their place, and `mbot-lab check` works there from the recorded answers.

One edition is built for the module (every component withheld; the action model's and the
odometry's checks recorded, to keep the build to seconds). The slowest test installs it into a
fresh venv, as a course's student would, and runs `--help`, `check` and a Pilot test of the TUI.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from mbot_lab.components import component_names
from mbot_lab.edition.build import PROJECT_ROOT, answers, build_student_edition, leaks
from mbot_lab.errors import MbotLabError

pytestmark = pytest.mark.reference   # an edition is built from the full package only

RECORDED = ["slam.action_model", "odometry.odometry"]
MAIN = "import sys; from mbot_lab.cli import main; sys.exit(main())"


@pytest.fixture(scope="module")
def edition(tmp_path_factory):
    out = tmp_path_factory.mktemp("edition") / "botlab-student"
    return build_student_edition(out, record=RECORDED)


def run_in(folder: Path, *args: str, python: str = sys.executable, timeout: float = 240):
    """`mbot-lab ARGS` with the edition's own packages (its folder first on the path)."""
    env = {**os.environ, "PYTHONPATH": str(folder)}
    return subprocess.run([python, "-c", MAIN, *args], cwd=folder, env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_the_edition_holds_no_line_of_a_withheld_body(edition):
    bodies, kept = answers(component_names())
    assert len(bodies) > 60                   # every function and method a student writes
    assert "slam.action_model.sample_action" in bodies
    assert leaks(edition.out, bodies, kept) == []
    # the answer of the action model, as a student would grep for it
    text = (edition.out / "mbot_lab" / "slam" / "action_model.py").read_text()
    assert "rng.standard_normal((n, 3)) * std" not in text
    assert "class ActionParams" in text       # the interface stays
    assert not (edition.out / "mbot_lab" / "planning" / "jps.py").exists()
    assert not list(edition.out.rglob("*.pyc")) and not list(edition.out.rglob("__pycache__"))


def test_the_edition_is_one_commit_with_nothing_left_out(edition):
    log = subprocess.run(["git", "-C", str(edition.out), "log", "--oneline"], capture_output=True, text=True)
    assert len(log.stdout.strip().splitlines()) == 1
    status = subprocess.run(["git", "-C", str(edition.out), "status", "--porcelain"], capture_output=True, text=True)
    assert status.stdout == ""
    assert set(edition.withheld) == set(component_names())


def test_a_withheld_function_says_where_the_students_version_is(edition):
    probe = ("from mbot_lab.slam.action_model import motion_deltas\n"
             "try:\n    motion_deltas((0, 0, 0), (1, 0, 0))\nexcept Exception as exc:\n    print(type(exc).__name__, exc)")
    out = subprocess.run([sys.executable, "-c", probe], cwd=edition.out, capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(edition.out)})
    assert out.stdout.startswith("ReferenceWithheld slam.action_model: the reference motion_deltas() is not "
                                 "part of this edition; your version in assignments/slam/action_model.py")


def checks(result) -> list[dict]:
    return [c for stage in json.loads(result.stdout)["stages"].values() for c in stage["checks"]]


def test_check_runs_from_the_recorded_answers(edition):
    unfilled = run_in(edition.out, "check", "slam.action_model", "--json")
    assert unfilled.returncode == 1, unfilled.stderr
    assert "slam.action_model is still the stub: write motion_deltas() in assignments/slam/action_model.py" \
        in checks(unfilled)[0]["feedback"]

    student = edition.out / "assignments" / "slam" / "action_model.py"
    reference = (PROJECT_ROOT / "mbot_lab" / "slam" / "action_model.py").read_text()
    original = student.read_text()
    try:
        student.write_text(reference)      # a student whose answer is right
        passed = run_in(edition.out, "check", "slam.action_model", "--json")
        assert passed.returncode == 0, passed.stdout + passed.stderr
        assert [c["passed"] and not c["skipped"] for c in checks(passed)] == [True, True, True]
        student.write_text(reference.replace("alpha = wrap_angle(alpha - np.pi)", "alpha = alpha - np.pi"))
        wrong = run_in(edition.out, "check", "slam.action_model", "--json")
        assert wrong.returncode == 1
        first = checks(wrong)[0]
        assert not first["passed"] and first["feedback"].startswith("motion_deltas(")
        assert "expected" in first["feedback"]
    finally:
        student.write_text(original)


def test_a_withheld_component_cannot_be_named_reference(edition):
    (edition.out / "mbot-lab.toml").write_text('[components]\n"slam.action_model" = "reference"\n')
    try:
        result = run_in(edition.out, "plan-test", "empty", "--repeats", "1")
    finally:
        (edition.out / "mbot-lab.toml").unlink()
    assert result.returncode == 2
    assert "slam.action_model cannot be \"reference\": its reference is not part of this edition" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_edition_installs_into_a_fresh_venv_and_runs(edition, tmp_path):
    """A course's student: a new venv, `pip install` of the edition, then the command, a check on
    an unfilled stub, and the edition's own tests (`tests/test_student_edition.py`: its TUI under
    Textual's Pilot among them); the wheel it builds holds no answer."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "--disable-pip-version-check", "-q"]
    wheel = subprocess.run(pip + ["wheel", "--no-deps", "-w", str(tmp_path / "dist"), str(edition.out)],
                           capture_output=True, text=True, timeout=600)
    assert wheel.returncode == 0, wheel.stderr
    (built,) = (tmp_path / "dist").glob("*.whl")
    with zipfile.ZipFile(built) as archive:
        names = archive.namelist()
        unpacked = tmp_path / "wheel"
        archive.extractall(unpacked)
    assert "mbot_lab/slam/action_model.py" in names and "mbot_lab/planning/jps.py" not in names
    bodies, kept = answers(component_names())
    assert leaks(unpacked, bodies, kept) == []
    install = subprocess.run(pip + ["install", "-e", f"{edition.out}[test]"], capture_output=True, text=True,
                             timeout=900)
    assert install.returncode == 0, install.stderr
    command = str(venv / "bin" / "mbot-lab")
    assert "check" in subprocess.run([command, "--help"], capture_output=True, text=True).stdout
    check = subprocess.run([command, "check", "odometry.odometry", "--json"], cwd=edition.out,
                           capture_output=True, text=True, timeout=300)
    assert check.returncode == 1
    assert "odometry.odometry is still the stub: write wheel_distances()" in checks(check)[0]["feedback"]
    own = subprocess.run([str(venv / "bin" / "python"), "-m", "pytest", "-o", "addopts=", "-q", "-p",
                          "no:cacheprovider", "tests/test_student_edition.py"], cwd=edition.out, capture_output=True, text=True,
                         timeout=600)
    assert own.returncode == 0 and "5 passed" in own.stdout, own.stdout + own.stderr


@pytest.mark.parametrize("where", ["the project", "a folder holding it", "a folder inside it"])
def test_an_edition_is_never_built_over_the_project(where):
    out = {"the project": PROJECT_ROOT, "a folder holding it": PROJECT_ROOT.parent,
           "a folder inside it": PROJECT_ROOT / "out" / "edition"}[where]
    with pytest.raises(MbotLabError, match="inside the project or holds it"):
        build_student_edition(out, force=True)
    assert (PROJECT_ROOT / "mbot_lab" / "slam" / "action_model.py").exists()
