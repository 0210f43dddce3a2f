"""`mbot-lab tui`: the map, the poses and what the robot is doing, in a terminal.

The app only draws: a `StackRunner` runs the source and the stack in a worker thread and the app
samples its snapshot at a capped frame rate (10 fps, 5 over SSH). Keys are sent to the worker as
requests, so a slow terminal never slows the robot.
"""

from __future__ import annotations

import os

from rich.text import Text
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Footer, RichLog

from tui.help import HelpScreen
from tui.map_view import MapScene, MapView
from tui.panels import PosePanel
from tui.plots import PlotView
from tui.runtime import StackRunner

TELEOP_STEP_V = 0.1   # [m/s] per key press
TELEOP_STEP_W = 0.5   # [rad/s] per key press
LEVEL_STYLE = {"info": "", "warning": "yellow", "error": "bold red"}


def default_fps() -> float:
    return 5.0 if os.environ.get("SSH_CONNECTION") else 10.0


class MbotLabApp(App):
    """The MBot terminal UI."""

    TITLE = "mbot-lab"
    CSS = """
    #main { height: 1fr; }
    #side { width: 36; }
    #side.hidden, PlotView.hidden, MapView.hidden { display: none; }
    RichLog { height: 1fr; border-top: solid $secondary; scrollbar-size-vertical: 1; }
    """

    BINDINGS = [
        Binding("up,w", "teleop(1, 0)", "fwd", show=False),
        Binding("down,x", "teleop(-1, 0)", "back", show=False),
        Binding("left,a", "teleop(0, 1)", "left", show=False),
        Binding("right,d", "teleop(0, -1)", "right", show=False),
        Binding("space", "halt", "stop"),
        Binding("g", "goal_mode", "goal"),
        Binding("e", "explore", "explore"),
        Binding("s", "square", "square"),
        Binding("m", "cycle_mode", "mode"),
        Binding("plus,equals_sign", "zoom(1)", "zoom+", key_display="+"),
        Binding("minus", "zoom(-1)", "zoom-", key_display="-"),
        Binding("c", "center", "centre"),
        Binding("shift+left", "pan(-1, 0)", "pan", show=False),
        Binding("shift+right", "pan(1, 0)", "pan", show=False),
        Binding("shift+up", "pan(0, 1)", "pan", show=False),
        Binding("shift+down", "pan(0, -1)", "pan", show=False),
        Binding("r", "record", "rec"),
        Binding("p", "pause", "pause"),
        Binding("less_than_sign,comma", "speed(0.5)", "slower", show=False),
        Binding("greater_than_sign,full_stop", "speed(2)", "faster", show=False),
        Binding("left_square_bracket", "seek(-5)", "back 5 s", show=False),
        Binding("right_square_bracket", "seek(5)", "fwd 5 s", show=False),
        Binding("v", "plots", "plots"),
        Binding("question_mark", "help", "help", key_display="?"),
        Binding("q", "quit", "quit"),
    ]

    def __init__(self, runner: StackRunner, *, ascii: bool = False, fps: float | None = None,
                 autostart: bool = True):
        """Args:
            runner: the worker that owns the source and the stack.
            ascii: draw the map with plain ASCII.
            fps: screen refreshes per second (default 10, 5 when SSH_CONNECTION is set).
            autostart: start the worker thread on mount (tests step the runner themselves).
        """
        super().__init__()
        self.runner = runner
        self.ascii = ascii
        self.fps = fps or default_fps()
        self.autostart = autostart
        self.goal_armed = False
        self._events_shown = 0
        self._fitted = False
        self._frame = 0

    def compose(self) -> ComposeResult:
        with Horizontal(id="main"):
            yield MapView(ascii=self.ascii, id="map")
            yield PlotView(classes="hidden", id="plots")
            with Vertical(id="side"):
                yield PosePanel(id="pose")
                yield RichLog(id="log", wrap=True, markup=False, max_lines=300, min_width=20)
        yield Footer()

    def on_mount(self) -> None:
        # Kept, because queries go to the active screen and the help screen may be on top.
        self.map_view = self.query_one(MapView)
        self.plot_view = self.query_one(PlotView)
        self.pose_panel = self.query_one(PosePanel)
        self.event_log = self.query_one(RichLog)
        self.side = self.query_one("#side")
        self.side.set_class(self.size.width < 70, "hidden")
        self.runner.log(f"{self.runner.source.name}: ? shows the keys")
        if self.autostart:
            self.runner.start()
        self.set_interval(1.0 / self.fps, self.sample)
        self.call_after_refresh(self.sample)  # once the widgets have their sizes

    def on_resize(self, event) -> None:
        # Below 70 columns the map gets the whole width; the panel returns when there is room.
        side = getattr(self, "side", None)
        if side is not None:
            side.set_class(event.size.width < 70, "hidden")

    async def on_unmount(self) -> None:
        self.runner.stop()

    # -- sampling the stack ----------------------------------------------------------------------

    def sample(self) -> None:
        snap = self.runner.snapshot
        self._frame += 1
        map_view = self.map_view
        if not self._fitted and snap.grid is not None and map_view.size.width:
            map_view.scene = MapScene(grid=snap.grid)
            map_view.fit_grid()
            self._fitted = True
        if not map_view.has_class("hidden"):
            map_view.show(MapScene(grid=snap.grid, grid_version=snap.grid_version, slam=snap.slam,
                                   odometry=snap.odometry, truth=snap.truth,
                                   particles=snap.particles, path=snap.path, goal=snap.goal,
                                   frontiers=snap.frontiers))
        # The panel changes every frame while driving; half the map's rate keeps the bytes down.
        if self._frame % 2 == 0 or snap.paused:
            self.pose_panel.snapshot = snap
        plots = self.plot_view
        if not plots.has_class("hidden") and self._frame % 3 == 0:
            plots.show(snap)
        self._show_events()

    def _show_events(self) -> None:
        runner = self.runner
        new = runner.event_count - self._events_shown
        if new <= 0:
            return
        log = self.event_log
        for event in list(runner.events)[-min(new, len(runner.events)):]:
            seconds = (event.utime - runner.start_utime) / 1e6
            log.write(Text(f"{seconds:5.1f} {event.text}", style=LEVEL_STYLE[event.level]))
        self._events_shown = runner.event_count

    # -- actions ---------------------------------------------------------------------------------

    def action_teleop(self, dv: int, dw: int) -> None:
        self.runner.submit(lambda: self.runner.stack.teleop_nudge(dv * TELEOP_STEP_V,
                                                                  dw * TELEOP_STEP_W))

    def action_halt(self) -> None:
        self.runner.submit(self.runner.stack.stop)

    def action_goal_mode(self) -> None:
        self.goal_armed = True
        self.notify("click on the map to set the goal", timeout=3)

    def on_map_view_clicked(self, message: MapView.Clicked) -> None:
        if self.goal_armed:
            self.goal_armed = False
            x, y = message.x, message.y
            self.runner.submit(lambda: self.runner.stack.set_goal(x, y))

    def action_explore(self) -> None:
        self.runner.submit(self.runner.stack.toggle_exploration)

    def action_square(self) -> None:
        self.runner.submit(lambda: self.runner.stack.drive_square(1.0))

    def action_cycle_mode(self) -> None:
        self.runner.submit(self.runner.stack.cycle_mode)

    def action_zoom(self, direction: int) -> None:
        self.map_view.zoom_in() if direction > 0 else self.map_view.zoom_out()

    def action_center(self) -> None:
        self.map_view.center_on_robot()

    def action_pan(self, dx: int, dy: int) -> None:
        self.map_view.pan(dx, dy)

    def action_record(self) -> None:
        self.runner.toggle_recording()

    def action_pause(self) -> None:
        self.runner.toggle_pause()

    def action_speed(self, factor: float) -> None:
        self.runner.change_speed(factor)

    def action_seek(self, seconds: float) -> None:
        source = self.runner.source
        if hasattr(source, "seek"):
            self.runner.submit(lambda: source.seek(source.utime + int(seconds * 1e6)))

    def action_plots(self) -> None:
        for widget in (self.map_view, self.plot_view):
            widget.toggle_class("hidden")

    def action_help(self) -> None:
        self.push_screen(HelpScreen(self.BINDINGS))
