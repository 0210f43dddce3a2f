"""Every command that runs the stack says which code ran: a "student components: ..." line in its
text output, "components" in its --json; a --student component the command does not use is a
one-line warning; --submission without a student component is an error that says how to pick."""

from __future__ import annotations

import argparse
import json

import pytest

from mbot_lab.cli import build_parser, main
from mbot_lab.components import component_names
from mbot_lab.paths import ASTAR, CONVEX_LOG

#: command → (cheap arguments, a component it uses, one it does not)
RUNS = {
    ("replay",): ([str(CONVEX_LOG), "--mode", "action", "--particles", "20"], "slam.action_model",
                  "planning.astar"),
    ("plan",): ([str(ASTAR / "maze.map"), "--start", "0", "0", "--goal", "-1.4", "1.9"],
                "planning.astar", "slam.mapping"),
    ("plan-test",): (["empty", "--repeats", "1"], "planning.pruning", "control.pid"),
    ("sim",): (["--duration", "0.3", "--no-lidar"], "control.pid", "planning.astar"),
    ("drive-square",): (["--size", "0.25", "--loops", "1"], "control.motion", "slam.mapping"),
    ("calibrate",): (["--step", "0.5", "--hold", "0.2"], "control.calibration", "control.motion"),
    ("step-test",): (["--wheel", "0.5", "--duration", "0.6"], "control.wheel_speed", "slam.mapping"),
}


@pytest.fixture(scope="module")
def submission(tmp_path_factory):
    from grader.submission import reference_submission

    return reference_submission(tmp_path_factory.mktemp("work") / "submission")


def _argv(path, extra, tmp_path):
    argv = [*path, *extra]
    return argv + ["--out", str(tmp_path / "cal.toml")] if path == ("calibrate",) else argv


@pytest.mark.reference
@pytest.mark.parametrize("path", list(RUNS), ids=" ".join)
def test_each_stack_command_names_the_students_components(path, submission, tmp_path, capsys,
                                                          monkeypatch):
    extra, used, unused = RUNS[path]
    monkeypatch.chdir(submission.parent)
    argv = _argv(path, extra, tmp_path) + ["--submission", "submission", "--in-process"]
    assert main(argv + ["--student", f"{used},{unused}", "--json"]) == 0
    captured = capsys.readouterr()
    kinds = json.loads(captured.out)["components"]
    assert kinds[used] == "student" and unused not in kinds
    assert set(kinds.values()) == {"student", "reference"}
    assert f"mbot-lab: warning: mbot-lab {' '.join(path)} does not use {unused} (--student): " \
           f"it runs " in captured.err
    assert len([line for line in captured.err.splitlines() if "does not use" in line]) == 1

    assert main(argv + ["--student", used]) == 0
    out = capsys.readouterr().out.splitlines()
    expected = f"student components: {used} (submission/{used.replace('.', '/')}.py)"
    assert out.count(expected) == 1


@pytest.mark.reference
@pytest.mark.parametrize("path", [("plan",), ("step-test",)], ids=" ".join)
def test_the_reference_alone_prints_no_components_line_and_reports_every_used_one(path, tmp_path,
                                                                                  capsys):
    extra, used, _ = RUNS[path]
    assert main(_argv(path, extra, tmp_path)) == 0
    assert "student components" not in capsys.readouterr().out
    assert main(_argv(path, extra, tmp_path) + ["--json"]) == 0
    kinds = json.loads(capsys.readouterr().out)["components"]
    assert used in kinds and set(kinds.values()) == {"reference"}


@pytest.mark.reference
def test_student_all_names_only_the_components_the_command_runs(submission, capsys, monkeypatch):
    monkeypatch.chdir(submission.parent)
    extra, _, _ = RUNS[("plan",)]
    assert main(["plan", *extra, "--student", "all", "--submission", "submission", "--in-process"]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[0] == (
        "student components: planning.astar (submission/planning/astar.py), planning.obstacle_distance "
        "(submission/planning/obstacle_distance.py), planning.pruning (submission/planning/pruning.py)")
    assert "warning" not in captured.err


STACK_COMMANDS = [("replay", str(CONVEX_LOG)), ("plan", str(ASTAR / "maze.map"), "--start", "0", "0",
                                                "--goal", "1", "1"),
                  ("plan-test",), ("sim",), ("drive-square",), ("calibrate",), ("step-test", "--wheel", "1"),
                  ("tui",), ("bench", "slam"), ("bench", "exploration"), ("bench", "planning", "--no-peers")]


@pytest.mark.reference
@pytest.mark.parametrize("argv", STACK_COMMANDS, ids=lambda a: " ".join(a[:2]))
def test_submission_without_a_student_component_is_an_error_that_says_how_to_pick(
        argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no mbot-lab.toml here
    assert main([*argv, "--submission", str(tmp_path)]) == 2
    assert capsys.readouterr().err == (
        f"mbot-lab: --submission {tmp_path} names the student's files but no component is the "
        "student's: pick them with --student NAME[,NAME] (or --student all), or a [components] "
        "table in mbot-lab.toml (NAME = \"student\")\n")


@pytest.mark.reference
def test_a_components_table_in_the_project_file_picks_them_for_submission(submission, capsys,
                                                                          monkeypatch):
    monkeypatch.chdir(submission.parent)
    (submission.parent / "mbot-lab.toml").write_text('[components]\n"planning.astar" = "student"\n')
    extra, _, _ = RUNS[("plan",)]
    assert main(["plan", *extra, "--submission", "submission", "--in-process", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["components"]["planning.astar"] == "student"


def test_every_command_with_student_declares_the_components_it_uses():
    """A command that offers --student declares its USES (so a component it never runs is warned
    about), and every name in it is a component."""
    def walk(parser, path=()):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    yield from walk(child, path + (name,))
        if any("--student" in a.option_strings for a in parser._actions):
            yield path, parser.get_default("_uses")

    declared = dict(walk(build_parser()))
    assert {("replay",), ("plan",), ("plan-test",), ("sim",), ("drive-square",), ("calibrate",),
            ("step-test",), ("tui",), ("bench", "slam"), ("bench", "exploration"),
            ("bench", "planning")} <= set(declared)
    for path, uses in declared.items():
        if path in (("check",), ("grade",), ("bench", "grade")):
            continue  # these grade components one by one, they do not run a stack
        assert uses, path
        assert set(uses) <= set(component_names()), path
