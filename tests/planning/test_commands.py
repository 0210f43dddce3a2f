import json
import sys
import types
from pathlib import Path

import pytest

from mbot_lab.cli import main
from mbot_lab.paths import ASTAR, MOVINGAI
from mbot_lab.planning import astar


@pytest.mark.reference
def test_plan_test_json_has_passed_total_and_both_tables(capsys):
    assert main(["plan-test", "maze", "narrow", "--repeats", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] == report["total"] == 9
    assert set(report["successful"]) == set(report["failed"]) == {"maze", "narrow"}
    row = report["successful"]["maze"]
    assert row["attempts"] == 8 and row["min"] <= row["median"] <= row["max"]
    assert report["failed"]["maze"] is None and report["failed"]["narrow"]["attempts"] == 6


@pytest.mark.reference
def test_plan_test_text_prints_the_two_tables(capsys):
    assert main(["plan-test", "convex", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "Successful planning attempts (µs)" in out and "Failed planning attempts (µs)" in out
    assert "4/4 cases passed" in out


@pytest.mark.reference
def test_plan_one_path_and_no_path_exit_codes(capsys):
    assert main(["plan", str(ASTAR / "maze.map"), "--start", "0", "0", "--goal", "-1.4", "1.9",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] and out["poses"][0][:2] == [0.0, 0.0] and out["poses"][-1][:2] == [-1.4, 1.9]
    assert main(["plan", str(ASTAR / "narrow.map"), "--start", "0", "-5", "--goal", "0", "5"]) == 1
    assert "cannot be reached" in capsys.readouterr().out
    assert main(["plan-test", "nowhere"]) == 2


@pytest.mark.reference
def test_bench_runs_without_the_optional_peers(monkeypatch):
    from mbot_lab.bench import planning as bench

    for name in ("tcod", "tcod.path", "networkx"):
        monkeypatch.setitem(sys.modules, name, None)   # import now raises ImportError
    assert set(bench.available_peers()) == {"heapq"}
    result = bench.peer_benchmark(ASTAR, repeats=1, slow_repeats=1)
    assert result["skipped_peers"] == ["tcod", "networkx"]
    assert result["ours_matches_should_exist"] and result["cases"] == 23
    assert result["planners"]["heapq"]["max_length_difference_to_ours"] < 1e-9
    assert result["targets"]["found_2x_faster_than_heapq"]
    assert set(bench.available_peers(types.SimpleNamespace())) == set()   # a planner without a_star


@pytest.mark.reference
def test_bench_planning_runs_the_students_planner(tmp_path, capsys):
    # the reference, but its planner never finds a path: the bench measures the student's planner
    (tmp_path / "planning").mkdir()
    (tmp_path / "planning" / "astar.py").write_text(
        Path(astar.__file__).read_text() + "\nPlanner.plan = lambda self, start, goal: PlanResult(UNREACHABLE)\n")
    assert main(["bench", "planning", "--no-peers", "--student", "planning.astar",
                 "--submission", str(tmp_path), "--in-process"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["components"]["planning.astar"] == "student"
    assert out["movingai"]["scenarios"] == 591 and out["movingai"]["optimal"] == 0


@pytest.mark.reference
def test_bench_movingai_reports_every_scenario_optimal():
    from mbot_lab.bench.planning import movingai_benchmark

    result = movingai_benchmark(MOVINGAI)
    assert result["scenarios"] == result["optimal"] == 591 and result["all_optimal"]
