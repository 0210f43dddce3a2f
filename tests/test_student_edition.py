"""A student edition's own tests (skipped in the full package, where every reference is present):
the withheld components are the student's everywhere, a withheld reference says which file to
fill instead, and the tools run on the unfilled stubs and say what is missing.

`tests/edition/test_edition.py` builds an edition from the full package and runs it from outside.
"""

from __future__ import annotations

import asyncio
import inspect
import json

import pytest

from mbot_lab.cli import build_parser, main
from mbot_lab.components import Registry, reference_module
from mbot_lab.edition import WITHHELD, ReferenceWithheld
from mbot_lab.paths import ASTAR

pytestmark = pytest.mark.skipif(not WITHHELD, reason="a student edition's own tests")


def test_every_withheld_component_runs_the_students_code():
    assert {name for name, kind in Registry().describe().items() if kind == "student"} == set(WITHHELD)


def test_every_withheld_function_names_the_students_file():
    import assignments  # noqa: F401 - the stubs are what runs instead

    for name in sorted(WITHHELD):
        module = reference_module(name)
        stub = __import__(f"assignments.{name}", fromlist=["_"])
        for attr, obj in vars(stub).items():
            shell = getattr(module, attr, None)
            if not inspect.isfunction(obj) or obj.__module__ != stub.__name__ \
                    or getattr(shell, "__module__", None) != module.__name__:
                continue   # (a helper the stub takes from elsewhere, as the reference does)
            arguments = [None] * sum(p.default is inspect.Parameter.empty and p.kind == p.POSITIONAL_OR_KEYWORD
                                     for p in inspect.signature(shell).parameters.values())
            with pytest.raises(ReferenceWithheld, match=f"your version in assignments/{name.replace('.', '/')}.py"):
                shell(*arguments)


def test_check_on_an_unfilled_stub_names_each_function_to_write(capsys):
    code = main(["check", "odometry.odometry", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 1
    checks = result["stages"]["odometry.odometry"]["checks"]
    assert checks and all("odometry.odometry is still the stub: write" in c["feedback"] for c in checks
                          if not c["skipped"])


def test_plan_test_judges_with_the_recorded_measures(capsys):
    """The path rules' measures ship with the edition: what stops plan-test is the unfilled
    planner, not a missing reference."""
    code = main(["plan-test", "empty", "--repeats", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "planning.astar is still the stub" in err
    assert (ASTAR / "empty_judge.npz").exists()


def test_the_tui_runs_on_the_default_world_and_says_what_the_pico_runs_without():
    from mbot_lab.commands.tui import build_session
    from tui.app import MbotLabApp

    runner = build_session(build_parser().parse_args(["tui", "--seed", "0"]))
    app = MbotLabApp(runner, autostart=False, fps=10)

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            runner.run_for(1.0)
            app.sample()
            await pilot.pause()
            assert runner.snapshot.source == "sim:convex" and runner.snapshot.truth is not None
            await pilot.press("q")
        assert app.return_code == 0

    asyncio.run(scenario())
    said = " ".join(e.text for e in runner.events)
    assert "the simulated Pico runs without its" in said and "is still the stub: write" in said
