"""The warm parent of the student processes: a forked student process starts as a freshly started
one did (its session, descriptors, directory and environment), and a parent that dies is replaced."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

from mbot_lab.boundary import zygote
from mbot_lab.boundary.client import StudentProcess
from mbot_lab.boundary.sandbox import Limits

# the student file re-exports the reference's functions: the full package only
pytestmark = pytest.mark.reference

WHAT_IT_SEES = """
import json, os, sys
print(json.dumps({"fds": sorted(int(fd) for fd in os.listdir("/proc/self/fd")),
                  "cwd": os.getcwd(), "home": os.environ.get("HOME"),
                  "tmpdir": os.environ.get("TMPDIR"), "keys": sorted(os.environ),
                  "session": os.getsid(0) == os.getpid(), "parent": os.getppid(),
                  "stdin": os.readlink("/proc/self/fd/0")}), flush=True)
from mbot_lab.slam.action_model import *  # noqa: F401,F403
"""


def _seen(tmp_path: Path, limits: Limits = Limits()) -> tuple[dict, StudentProcess]:
    root = tmp_path / "submission"
    (root / "slam").mkdir(parents=True, exist_ok=True)
    (root / "slam" / "action_model.py").write_text(WHAT_IT_SEES)
    output = tmp_path / "prints.txt"
    output.unlink(missing_ok=True)
    process = StudentProcess(frozenset({"slam.action_model"}), root, limits, output=output)
    process.load("slam.action_model")
    return json.loads(output.read_text().splitlines()[-1]), process


def test_a_forked_student_process_starts_as_a_fresh_one(tmp_path, monkeypatch):
    monkeypatch.setenv("MBOT_LAB_SECRET", "the grader's")
    seen, process = _seen(tmp_path)
    try:
        scratch = str(process.scratch)
        assert seen["cwd"] == scratch and seen["home"] == scratch and seen["tmpdir"] == scratch
        assert "MBOT_LAB_SECRET" not in seen["keys"]
        # stdin, the output twice, its two pipe ends and the descriptor listing /proc/self/fd
        assert len(seen["fds"]) == 6 and seen["fds"][:3] == [0, 1, 2]
        assert seen["stdin"] == os.devnull
        assert seen["session"]
        assert seen["parent"] == zygote.shared()._proc.pid
    finally:
        process.close()


def test_a_parent_that_died_is_replaced(tmp_path):
    first, process = _seen(tmp_path)
    process.close()
    os.kill(first["parent"], signal.SIGKILL)
    second, process = _seen(tmp_path)
    try:
        assert second["parent"] != first["parent"]
        assert second["parent"] == zygote.shared()._proc.pid
    finally:
        process.close()


def test_how_a_student_process_ended_comes_back(tmp_path):
    root = tmp_path / "submission"
    (root / "slam").mkdir(parents=True)
    (root / "slam" / "action_model.py").write_text("import os\nos._exit(7)\n")
    process = StudentProcess(frozenset({"slam.action_model"}), root, Limits())
    with pytest.raises(Exception, match="exit status 7"):
        process.load("slam.action_model")
    assert process.peak_rss is not None and process.peak_rss > 10 * 2 ** 20
    process.close()


def test_the_parent_kills_only_a_student_process_it_has_not_reaped(tmp_path):
    # the parent reaps its children, so it alone knows a pid is still the student's: a second
    # kill of an ended (reaped, perhaps reused) pid is refused, not sent
    _, process = _seen(tmp_path)
    pid = process._pid
    try:
        status, peak = zygote.shared().end(pid, 5.0)
        assert status == -signal.SIGKILL and peak is not None and peak > 0
        with pytest.raises(OSError, match="has stopped"):
            zygote.shared().end(pid, 5.0)
    finally:
        process._pid = None          # ended above: close() has only the scratch directory left
        for fd in (process._write, process._read):
            os.close(fd)
        process.close()
