"""Every numeric option of every command declares its type and range, and a value outside it is one
sentence naming the option with exit 2, never a traceback: 0, −1, nan and inf through all of them."""

import argparse
import os
import subprocess
import sys

import pytest

from mbot_lab.cli import build_parser, main
from mbot_lab.commands._options import Number
from mbot_lab.paths import ASTAR, CONVEX_LOG

VALUES = ("0", "-1", "nan", "inf")


def _commands(parser: argparse.ArgumentParser, path=()):
    """(command path, parser) for every runnable (sub)command."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
    for sub in subs:
        for name, child in sub.choices.items():
            yield from _commands(child, path + (name,))


def _numeric_options():
    """(command path, option string, nargs) of every option with a numeric type."""
    out = []
    for path, parser in _commands(build_parser()):
        for action in parser._actions:
            if action.option_strings and (isinstance(action.type, Number) or action.type in (int, float)):
                out.append((path, action.option_strings[-1], action.nargs, action.type))
    return out


NUMERIC = _numeric_options()


def _cheap(tmp_path) -> dict:
    """Per command: arguments that make an accepted value a short run (a second or less)."""
    capture = tmp_path / "capture.bin"
    capture.write_bytes(b"")
    return {
        ("bench", "exploration"): ["--time-limit", "1"],
        ("bench", "grade"): ["--stages", "control.pid", "--jobs", "1"],
        ("bench", "planning"): ["--no-peers"],
        ("bench", "sim"): ["--duration", "0.2", "--repeats", "1"],
        ("bench", "slam"): ["--repeats", "1", "--no-replay"],
        ("bench", "slam-datasets"): ["--datasets", "freiburg-101", "--seeds", "0", "--scans", "3",
                                     "--particles", "10", "--out", str(tmp_path / "maps")],
        ("bench", "tui"): ["--no-terminal"],
        ("calibrate",): ["--step", "0.5", "--hold", "0.2", "--out", str(tmp_path / "cal.toml")],
        ("drive-square",): ["--size", "0.25", "--loops", "1"],
        ("grade",): [str(ASTAR), "--stages", "control.pid"],
        ("plan",): [str(ASTAR / "empty.map"), "--start", "0", "0", "--goal", "0.5", "0.5"],
        ("plan-test",): ["empty", "--repeats", "1"],
        ("replay",): [str(CONVEX_LOG), "--particles", "20"],
        ("serial", "emulate"): ["--seconds", "0.05", "--no-lidar", "--kinematic"],
        ("serial", "monitor"): [str(capture)],
        ("sim",): ["--duration", "0.2"],
        ("step-test",): ["--wheel", "0.5", "--duration", "0.6"],
        ("tui",): [],
    }


def test_every_numeric_option_declares_its_range():
    assert len(NUMERIC) > 30
    bare = [(" ".join(path), option) for path, option, _, kind in NUMERIC if not isinstance(kind, Number)]
    assert not bare, f"options with a bare int/float type (use commands._options.number): {bare}"


def test_every_command_with_numeric_options_has_cheap_settings(tmp_path):
    assert {path for path, *_ in NUMERIC} <= set(_cheap(tmp_path))


def _tui_session(argv, capsys):
    """The TUI's session (source, stack, runner) without the screen: an accepted value must build
    and run it for a simulated second."""
    from mbot_lab.commands.tui import build_session

    args = build_parser().parse_args(argv)
    runner = build_session(args)
    try:
        runner.run_for(1.0)
    finally:
        runner.stop()
    return 0


@pytest.mark.reference
def test_zero_negative_nan_and_inf_in_every_numeric_option(tmp_path, capsys):
    cheap = _cheap(tmp_path)
    accepted, refused = [], []
    for path, option, nargs, _ in NUMERIC:
        for value in VALUES:
            given = [value] * (nargs if isinstance(nargs, int) else 1)
            argv = [*path, *cheap[path], option, *given]
            try:
                code = _tui_session(argv, capsys) if path == ("tui",) else main(argv)
            except SystemExit as exc:
                code = exc.code
            except Exception as exc:  # noqa: BLE001 - a traceback is the failure this test is for
                pytest.fail(f"mbot-lab {' '.join(argv)}: {type(exc).__name__}: {exc}")
            out, err = capsys.readouterr()
            assert code in (0, 1, 2), f"mbot-lab {' '.join(argv)} exited {code}"
            assert "Traceback" not in err
            if code == 2:
                lines = err.strip().splitlines()
                assert len(lines) == 1 and option in lines[0], f"mbot-lab {' '.join(argv)}: {err!r}"
                refused.append((path, option, value))
            else:
                accepted.append((path, option, value))
    # every option refuses nan and inf; the ones that take 0 or -1 are the ones that mean something
    assert not [a for a in accepted if a[2] in ("nan", "inf")]
    assert {(" ".join(p), o, v) for p, o, v in accepted} >= {
        ("plan", "--start", "-1"), ("plan", "--robot-radius", "0"), ("replay", "--seed", "0"),
        ("step-test", "--wheel", "-1"), ("tui", "--seed", "0")}


def _run(*args):
    env = dict(os.environ, COLUMNS="80")
    return subprocess.run([sys.executable, "-m", "mbot_lab.cli", *args], capture_output=True, text=True,
                          timeout=120, env=env)


@pytest.mark.parametrize("args, sentence", [
    (("tui", "--particles", "0"), "mbot-lab tui: --particles must be an integer ≥ 1 (got 0)"),
    (("tui", "--speed", "0"), "mbot-lab tui: --speed must be a number in [0.125, 64] (got 0)"),
    (("replay", str(CONVEX_LOG), "--particles", "-5"),
     "mbot-lab replay: --particles must be an integer ≥ 1 (got -5)"),
    (("sim", "--seed", "-1"), "mbot-lab sim: --seed must be an integer ≥ 0 (got -1)"),
    (("bench", "exploration", "--seeds", "-3"),
     "mbot-lab bench exploration: --seeds must be an integer ≥ 0 (got -3)"),
    (("plan", str(ASTAR / "maze.map"), "--start", "nan", "0", "--goal", "1", "1"),
     "mbot-lab plan: --start must be a finite number (got nan)"),
    (("plan", str(ASTAR / "maze.map"), "--start", "0", "0", "--goal", "inf", "1"),
     "mbot-lab plan: --goal must be a finite number (got inf)"),
    (("plan", str(ASTAR / "maze.map"), "--start", "0", "0", "--goal", "1", "1", "--robot-radius", "-0.1"),
     "mbot-lab plan: --robot-radius must be a finite number ≥ 0 (got -0.1)"),
    (("plan-test", "--robot-radius", "nan"),
     "mbot-lab plan-test: --robot-radius must be a finite number ≥ 0 (got nan)"),
    (("sim", "--lidar-rate", "0"), "mbot-lab sim: --lidar-rate must be a number in [1, 20] (got 0)"),
    (("drive-square", "--loops", "1.5"), "mbot-lab drive-square: --loops must be an integer in [1, 100] (got '1.5')"),
    (("drive-square", "--size", "1e6"), "mbot-lab drive-square: --size must be a number in (0, 10] (got 1000000)"),
    (("replay", str(CONVEX_LOG), "--start", "nan,0,0"),
     "mbot-lab: --start must be x,y,theta (finite numbers), 'truth' or 'uniform' (got 'nan,0,0')"),
    (("replay", str(CONVEX_LOG), "--map-size", "1000", "--resolution", "0.005"),
     "mbot-lab: --map-size / --resolution must give 2 to 5000 cells a side (got 1000 m / 0.005 m = 200000)"),
    (("drive-square", "--seeds", "5-2"),
     "mbot-lab drive-square: --seeds must look like 0-9 or 1,2,5 with seeds ≥ 0 (got '5-2')"),
])
def test_a_value_out_of_range_is_one_sentence_naming_the_option(args, sentence):
    result = _run(*args)
    assert result.returncode == 2
    assert result.stderr == sentence + "\n"
    assert result.stdout == ""


def test_an_option_a_command_would_ignore_is_refused():
    result = _run("calibrate", "--gyrodometry")
    assert result.returncode == 2
    assert result.stderr.strip() == "mbot-lab: unrecognized arguments: --gyrodometry (see mbot-lab --help)"
    result = _run("sim", "--task", "explore", "--gyrodometry", "--record", "x.log")
    assert result.returncode == 2
    assert result.stderr.strip() == ("mbot-lab: --task explore runs the simulator's default robot and "
                                     "takes no --record, --gyrodometry")
