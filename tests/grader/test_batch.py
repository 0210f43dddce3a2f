"""A batch: a JSON per submission written atomically, resumable, in parallel, never stopped by one."""

from __future__ import annotations

import csv
import json
import threading
from pathlib import Path

import pytest

from grader.batch import grade_batch, is_complete, write_atomically
from grader.submission import Submission


def _subs(tmp_path, names):
    return [Submission(n, tmp_path / n) for n in names]


def test_every_submission_gets_its_json_and_one_that_crashes_gets_its_error(tmp_path, make_result):
    graded = []

    def grade_one(sub):
        graded.append(sub.name)
        if sub.name == "bob":
            raise RuntimeError("stage slam.mapping blew up")
        return make_result(str(sub.directory))

    subs = _subs(tmp_path, ["alice", "bob", "carol"]) + [Submission("dave", None, "dave.zip: bad")]
    results = grade_batch(subs, tmp_path / "out", jobs=1, grade_one=grade_one)
    assert graded == ["alice", "bob", "carol"]
    assert list(results) == ["alice", "bob", "carol", "dave"]
    bob = json.loads((tmp_path / "out" / "bob.json").read_text())
    assert bob["error"] == "the grader stopped with RuntimeError: stage slam.mapping blew up"
    assert bob["score"] == 0.0 and bob["stages"] == {}
    assert json.loads((tmp_path / "out" / "dave.json").read_text())["error"] == "dave.zip: bad"
    assert json.loads((tmp_path / "out" / "carol.json").read_text())["score"] == 6.5
    rows = list(csv.DictReader((tmp_path / "out" / "scores.csv").open()))
    assert [(r["submission"], r["score"]) for r in rows] == [("alice", "6.5"), ("bob", "0"),
                                                             ("carol", "6.5"), ("dave", "0")]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["submissions"] == 4 and summary["graded"] == 2
    assert (tmp_path / "out" / "summary.csv").read_text().startswith("stage,check,name,graded")
    assert not list((tmp_path / "out").glob(".*tmp"))


def test_a_rerun_grades_only_what_is_missing_incomplete_or_failed(tmp_path, make_result):
    out = tmp_path / "out"
    calls, failed = [], set()

    def grade_one(sub):
        calls.append(sub.name)
        if sub.name == "bob" and not failed:
            failed.add(sub.name)
            raise MemoryError()
        return make_result(sub.name)

    subs = _subs(tmp_path, ["alice", "bob", "carol"])
    grade_batch(subs, out, jobs=1, grade_one=grade_one)
    (out / "carol.json").write_text('{"submission": "carol", "score": 1')   # cut short
    calls.clear()
    results = grade_batch(subs, out, jobs=1, grade_one=grade_one, stages=["planning.astar"])
    assert calls == ["bob", "carol"]
    assert all(r["error"] is None for r in results.values())
    calls.clear()
    grade_batch(subs, out, jobs=1, grade_one=grade_one, stages=["control.pid"])  # a stage not graded
    assert calls == ["alice", "bob", "carol"]


def test_jobs_grade_submissions_at_the_same_time(tmp_path, make_result):
    barrier = threading.Barrier(2, timeout=10)

    def grade_one(sub):
        barrier.wait()       # both must be running at once, or this times out
        return make_result(sub.name)

    results = grade_batch(_subs(tmp_path, ["a", "b", "c", "d"]), tmp_path / "out", jobs=2,
                          grade_one=grade_one)
    assert all(r["error"] is None for r in results.values()) and len(results) == 4


def test_is_complete_wants_a_whole_result_without_error(tmp_path, make_result):
    path = tmp_path / "x.json"
    assert not is_complete(path)
    write_atomically(path, json.dumps(make_result()))
    assert is_complete(path) and is_complete(path, ["slam.action_model"])
    assert not is_complete(path, ["slam.mapping"])
    write_atomically(path, json.dumps({**make_result(), "error": "bad"}))
    assert not is_complete(path)
    write_atomically(path, json.dumps({"score": 1}))
    assert not is_complete(path)


def test_an_atomic_write_that_fails_leaves_the_old_file(tmp_path):
    path = tmp_path / "r.json"
    write_atomically(path, "old")

    class Boom:
        def __str__(self):
            raise KeyboardInterrupt

    with pytest.raises(TypeError):
        write_atomically(path, Boom())
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["r.json"]
