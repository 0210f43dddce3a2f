"""The help screen (`?`): every key and what it does."""

from __future__ import annotations

from rich.table import Table
from textual.app import ComposeResult
from textual.binding import Binding
from textual.screen import ModalScreen
from textual.widgets import Static

DESCRIPTIONS = {
    "teleop(1, 0)": "drive forward faster (↑ or w)",
    "teleop(-1, 0)": "drive backward faster (↓ or x)",
    "teleop(0, 1)": "turn left faster (← or a)",
    "teleop(0, -1)": "turn right faster (→ or d)",
    "halt": "stop the robot and cancel the path, square or exploration",
    "goal_mode": "set a goal: then click on the map to plan there with A* and drive",
    "explore": "start or stop frontier exploration (returns home when done)",
    "square": "drive the 1 m square with the motion controller",
    "cycle_mode": "SLAM mode: slam → localization → mapping → action",
    "zoom(1)": "zoom in", "zoom(-1)": "zoom out",
    "center": "centre on the robot and follow it",
    "pan(-1, 0)": "pan the map (shift + arrows)",
    "record": "start / stop recording an LCM log",
    "pause": "pause / resume",
    "speed(0.5)": "replay or simulate slower (< or ,)",
    "speed(2)": "replay or simulate faster (> or .)",
    "seek(-5)": "replay: back 5 s ([)", "seek(5)": "replay: forward 5 s (])",
    "plots": "plots: wheel speeds, pose error, filter update time",
    "help": "this help", "quit": "quit",
}


class HelpScreen(ModalScreen):
    """Keys and what they do; any key closes it."""

    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > Static { width: auto; max-width: 78; height: auto; max-height: 22;
                          border: round $accent; background: $surface; padding: 0 1; }
    """
    BINDINGS = [Binding("escape,q,question_mark", "dismiss", "close")]

    def __init__(self, bindings: list[Binding]):
        super().__init__()
        self.bindings_shown = bindings
        self.rows: list[tuple[str, str]] = []
        """(key, what it does) as shown."""

    def compose(self) -> ComposeResult:
        table = Table.grid(padding=(0, 2))
        table.add_column(style="bold cyan", no_wrap=True)
        table.add_column()
        seen = set()
        for binding in self.bindings_shown:
            text = DESCRIPTIONS.get(binding.action)
            if text is None or text in seen or binding.action in ("pan(1, 0)", "pan(0, 1)", "pan(0, -1)"):
                continue
            seen.add(text)
            key = binding.key_display or binding.key.split(",")[0]
            self.rows.append((key.replace("_", " "), text))
            table.add_row(*self.rows[-1])
        yield Static(table)

    def on_key(self, event) -> None:
        event.stop()
        self.dismiss()
