"""The terminal UI on damaged or incomplete logs: it replays what survives and says, in its log
pane, what it skipped and what it does instead. Logs are made in tmp_path from the drive-square log."""

import asyncio
import struct

import pytest

from mbot_lab import messages as m
from mbot_lab.cli import build_parser
from mbot_lab.commands.tui import build_session
from mbot_lab.logs.eventlog import HEADER, LogWriter, read_events
from mbot_lab.paths import DRIVE_SQUARE_LOG
from tui.app import MbotLabApp

EVENTS = list(read_events(DRIVE_SQUARE_LOG))


def pane_text(app) -> str:
    """The log pane's text without whitespace (it wraps long paths anywhere)."""
    return "".join("".join(line.text for line in app.event_log.lines).split())


def squeezed(sentence: str) -> str:
    return "".join(sentence.split())


def replay_and_read_the_pane(log, seconds: float) -> tuple[str, list[str]]:
    args = build_parser().parse_args(["tui", "--replay", str(log)])
    runner = build_session(args)
    app = MbotLabApp(runner, autostart=False, fps=10)
    errors: list[str] = []

    async def scenario():
        async with app.run_test(size=(120, 40)) as pilot:
            runner.run_for(seconds)
            app.sample()
            await pilot.pause()
            errors.extend(e.text for e in runner.events if e.level == "error")
            text = pane_text(app)
            await pilot.press("q")
        assert app.return_code == 0
        return text

    return asyncio.run(scenario()), errors


@pytest.mark.reference
def test_a_damaged_lidar_payload_is_said_in_the_log_pane_and_the_replay_goes_on(tmp_path):
    scan = [e for e in EVENTS if e.channel == m.LIDAR][10]  # 2 s into the log
    data = bytearray(DRIVE_SQUARE_LOG.read_bytes())
    struct.pack_into(">i", data, scan.offset + HEADER.size + len(scan.channel) + 16, 1_000_000)
    log = tmp_path / "damaged.log"
    log.write_bytes(bytes(data))
    text, errors = replay_and_read_the_pane(log, 4.0)
    assert squeezed(f"{log}: 1 LIDAR message does not decode and was skipped: event {scan.number} at "
                    f"byte {scan.offset} (lidar_t payload of {len(scan.data)} bytes is cut short or "
                    "has an impossible count") in text
    assert errors == []


def _without(tmp_path, channel):
    log = tmp_path / f"no-{channel}.log"
    with LogWriter(log) as writer:
        for event in EVENTS:
            if event.channel != channel:
                writer.write(event.channel, event.timestamp, event.data)
    return log


def test_a_log_without_lidar_says_so(tmp_path):
    log = _without(tmp_path, m.LIDAR)
    text, errors = replay_and_read_the_pane(log, 1.0)
    assert squeezed(f"{log} has no LIDAR messages: nothing is mapped or localised, only the log's "
                    "own poses move") in text
    assert errors == []


@pytest.mark.reference
def test_a_log_without_odometry_names_the_fallback(tmp_path):
    log = _without(tmp_path, m.ODOMETRY)
    text, errors = replay_and_read_the_pane(log, 1.0)
    assert squeezed(f"{log} has no ODOMETRY messages: the action model integrates MBOT_ENCODERS "
                    "with the MBOT_IMU gyro instead") in text
    assert errors == []
