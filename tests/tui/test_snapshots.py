"""SVG snapshots of the UI at 80×24 and 160×48 on the default world with a fixed seed.

Update them after an intended change of the screen with ``pytest tests/tui --snapshot-update``.
"""

import pytest

from mbot_lab.cli import build_parser
from mbot_lab.commands.tui import build_session
from tui.app import MbotLabApp


def _app():
    runner = build_session(build_parser().parse_args(["tui", "--seed", "0"]))
    return MbotLabApp(runner, autostart=False, fps=10)


@pytest.mark.reference
@pytest.mark.parametrize("size", [(80, 24), (160, 48)], ids=["80x24", "160x48"])
def test_default_world_after_a_drive(snap_compare, size):
    app = _app()

    async def drive(pilot):
        await pilot.press("w", "w", "a")
        app.runner.run_for(4.0)
        app.sample()
        await pilot.pause()

    assert snap_compare(app, terminal_size=size, run_before=drive)
