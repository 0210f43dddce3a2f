"""The terminal UI driven like a user: Textual's Pilot presses keys and clicks on the map."""

import asyncio
import math

import pytest

from mbot_lab.cli import build_parser
from mbot_lab.commands.tui import build_session
from tui.app import MbotLabApp
from tui.help import HelpScreen
from tui.map_view import MapView


def make_app(*argv, autostart=False):
    args = build_parser().parse_args(["tui", "--seed", "0", *argv])
    runner = build_session(args)
    return MbotLabApp(runner, autostart=autostart, fps=10), runner


async def settle(app, pilot, runner, seconds=0.0):
    if seconds:
        runner.run_for(seconds)
    app.sample()
    await pilot.pause()


def test_starts_on_the_default_world_and_quits_cleanly():
    app, runner = make_app()

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot, runner, 1.0)
            assert runner.snapshot.source == "sim:convex"
            assert runner.snapshot.truth is not None
            await pilot.press("q")
        assert app.return_code == 0

    asyncio.run(scenario())


@pytest.mark.reference
def test_drive_keys_move_the_simulated_robot():
    app, runner = make_app()

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot, runner, 0.5)
            before = runner.snapshot.truth
            await pilot.press("w", "w")
            await settle(app, pilot, runner, 2.0)
            moved = runner.snapshot.truth
            assert math.hypot(moved.x - before.x, moved.y - before.y) > 0.2
            await pilot.press("a")
            await settle(app, pilot, runner, 1.0)
            turned = runner.snapshot.truth
            assert abs(math.remainder(turned.theta - moved.theta, math.tau)) > 0.2
            await pilot.press("space")
            await settle(app, pilot, runner, 1.5)
            stopped = runner.snapshot.truth
            await settle(app, pilot, runner, 1.0)
            assert math.hypot(runner.snapshot.truth.x - stopped.x, runner.snapshot.truth.y - stopped.y) < 0.01

    asyncio.run(scenario())


@pytest.mark.reference
def test_goal_click_plans_a_path_and_the_robot_drives_it():
    app, runner = make_app()

    async def scenario():
        async with app.run_test(size=(100, 30)) as pilot:
            await settle(app, pilot, runner, 2.0)   # a first map from a few scans
            map_view = app.query_one(MapView)
            start = runner.snapshot.slam
            await pilot.press("g")
            # click 0.6 m ahead of the robot (the start faces +x in the convex world)
            view, size = map_view.view, map_view.size
            col = int((start.x + 0.6 - view.center_x) / view.meters_per_pixel + size.width / 2)
            row = int(((view.center_y - start.y) / view.meters_per_pixel + size.height) / 2)
            await pilot.click(MapView, offset=(col, row))
            await settle(app, pilot, runner, 0.1)
            assert runner.snapshot.path is not None and len(runner.snapshot.path) >= 2
            assert runner.snapshot.task == "goal"
            await settle(app, pilot, runner, 8.0)
            end = runner.snapshot.truth
            assert math.hypot(end.x - start.x, end.y - start.y) > 0.3

    asyncio.run(scenario())


BROKEN = {
    "raises": ("def sample_action(particles, *args, **kwargs):\n"
               "    return particles[:, :2]  # forgot theta\n"
               "def robot_moved(*args, **kwargs):\n"
               "    raise ValueError('odometry pose must be (3,)')\n", "raised ValueError"),
    "hangs": ("def sample_action(particles, *args, **kwargs):\n"
              "    while True:\n"
              "        pass\n", "has been running for 1 s (limit 1 s)"),
    "exits": ("def sample_action(particles, *args, **kwargs):\n"
              "    import os\n"
              "    os._exit(3)\n", "ended the student's process with exit status 3"),
}


@pytest.mark.reference
@pytest.mark.parametrize("submission", [None, *BROKEN])
def test_a_student_stub_that_raises_is_shown_and_the_app_keeps_running(tmp_path, monkeypatch,
                                                                       pristine_stubs, submission):
    argv = ["--student", "slam.action_model", "--record-dir", str(tmp_path)]
    if submission is None:
        argv += ["--submission", str(pristine_stubs)]
    if submission:  # a filled-in stub with a bug, rather than the unfilled one in assignments/
        stub = tmp_path / "slam" / "action_model.py"
        stub.parent.mkdir()
        stub.write_text("from mbot_lab.slam.action_model import *  # noqa: F403\n" + BROKEN[submission][0])
        argv += ["--submission", str(tmp_path)]
        (tmp_path / "mbot-lab.toml").write_text('[timeouts]\n"slam.action_model" = 1\n')
        monkeypatch.chdir(tmp_path)
    app, runner = make_app(*argv)

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.press("w")
            await settle(app, pilot, runner, 2.0)
            errors = [e.text for e in runner.events if e.level == "error"]
            assert len(errors) == 1, errors
            assert "slam.action_model" in errors[0] and "action_model.py" in errors[0]
            assert ("still the stub" in errors[0]) == (submission is None)
            if submission:
                assert BROKEN[submission][1] in errors[0]
            assert runner.snapshot.task == "stopped"
            assert runner.snapshot.students == ("slam.action_model",)
            await pilot.press("w")   # the UI and the rest of the stack still work
            await settle(app, pilot, runner, 1.0)
            assert runner.snapshot.command.trans_v > 0
            await pilot.press("q")
        assert app.return_code == 0

    asyncio.run(scenario())


def test_help_screen_lists_the_keys():
    app, runner = make_app()

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.press("question_mark")
            await pilot.pause()
            assert isinstance(app.screen, HelpScreen)
            keys = dict(app.screen.rows)
            assert "square" in keys["s"] and "exploration" in keys["e"] and "goal" in keys["g"]
            assert keys["q"] == "quit"
            await pilot.press("escape")
            await pilot.pause()
            assert app.screen is app.screen_stack[0]

    asyncio.run(scenario())


@pytest.mark.reference
def test_replay_pauses_changes_speed_and_seeks():
    from mbot_lab.paths import DRIVE_SQUARE_LOG

    app, runner = make_app("--replay", str(DRIVE_SQUARE_LOG))

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot, runner, 3.0)
            assert runner.snapshot.source.startswith("replay:") and runner.snapshot.slam is not None
            await pilot.press("p")
            assert runner.paused
            await pilot.press("p", "full_stop")
            assert not runner.paused and runner.speed == 2.0
            before = runner.source.utime
            await pilot.press("right_square_bracket")
            runner.step_once()
            assert runner.source.utime - before >= 5_000_000
            assert 0.0 < runner.source.progress < 1.0

    asyncio.run(scenario())


def test_a_narrow_terminal_gives_the_map_the_whole_width_and_plots_toggle():
    app, runner = make_app()

    async def scenario():
        async with app.run_test(size=(60, 20)) as pilot:
            await settle(app, pilot, runner, 1.0)
            assert app.side.has_class("hidden")
            assert app.map_view.size.width == 60
            await pilot.press("v")
            await settle(app, pilot, runner, 1.0)
            assert app.map_view.has_class("hidden") and not app.plot_view.has_class("hidden")
            await pilot.press("v")
            await pilot.pause()
            assert not app.map_view.has_class("hidden")

    asyncio.run(scenario())


@pytest.mark.reference
def test_m_cycles_the_slam_modes_and_r_records_a_log(tmp_path):
    from mbot_lab.logs.info import summarize

    app, runner = make_app("--record-dir", str(tmp_path))

    async def scenario():
        async with app.run_test(size=(80, 24)) as pilot:
            await settle(app, pilot, runner, 1.0)
            await pilot.press("r", "w")
            seen = []
            for _ in range(4):
                await pilot.press("m")
                await settle(app, pilot, runner, 1.0)
                seen.append(runner.snapshot.mode)
                assert runner.snapshot.slam is not None
            assert seen == ["localization", "mapping", "action", "slam"]
            truth, slam = runner.snapshot.truth, runner.snapshot.slam
            assert math.hypot(truth.x - slam.x, truth.y - slam.y) < 0.1
            await pilot.press("r")
            await settle(app, pilot, runner)

    asyncio.run(scenario())
    logs = list(tmp_path.glob("mbot-lab-*.log"))
    assert len(logs) == 1
    channels = summarize(logs[0]).channels
    for name in ("LIDAR", "MBOT_ENCODERS", "ODOMETRY", "TRUE_POSE", "SLAM_POSE", "MBOT_MOTOR_COMMAND"):
        assert channels[name].count > 0 and channels[name].damaged == 0, name


def test_a_message_the_recording_cannot_encode_is_counted_and_shown(tmp_path):
    from mbot_lab.geometry import Pose2D
    from mbot_lab.messages import TRUE_POSE

    _, runner = make_app("--record-dir", str(tmp_path))
    runner.toggle_recording()
    runner.step_once()                                  # the request runs on the worker's turn
    for _ in range(2):
        runner.bus.publish(TRUE_POSE, Pose2D(None, 0.0))   # x is not a number: no LCM message
    runner.run_for(0.0)                                 # a new snapshot, no step
    assert runner.snapshot.unrecorded == 2
    warnings = [e.text for e in runner.events if e.level == "warning"]
    assert sum("cannot encode TRUE_POSE" in t for t in warnings) == 1   # said once, then counted
    runner.stop()
    assert "(2 could not be encoded)" in runner.events[-1].text
