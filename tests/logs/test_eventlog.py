"""LCM event logs: the real W18 logs read completely, written logs read back, damage is reported."""

import subprocess
import warnings
from pathlib import Path

import lcm
import pytest

from mbot_lab.errors import LogFormatError
from mbot_lab.logs.eventlog import HEADER, LogDamageWarning, LogWriter, read_events
from mbot_lab.logs.info import summarize
from mbot_lab.paths import CONVEX_LOG, DRIVE_SQUARE_LOG


def test_convex_log_counts_match_the_course_log():
    summary = summarize(CONVEX_LOG)
    counts = {name: c.count for name, c in summary.channels.items()}
    assert summary.events == 8573
    assert counts["LIDAR"] == 133
    assert counts["MBOT_ENCODERS"] == 662
    assert counts["ODOMETRY"] == 1324
    assert counts["SLAM_POSE"] == 124
    assert counts["TRUE_POSE"] == 2543
    assert summary.duration_s == pytest.approx(26.6, abs=0.1)
    assert summary.damage is None


def test_every_botlab_channel_decodes_with_its_fingerprint():
    for log in (CONVEX_LOG, DRIVE_SQUARE_LOG):
        summary = summarize(log)
        for name, channel in summary.channels.items():
            assert channel.bad_fingerprints == 0, name
            if name.startswith("LCM_"):
                assert channel.type is None  # LCM_SELF_TEST, LCM_TUNNEL_INTROSPECT: listed, skipped
            else:
                assert channel.type is not None, name


def test_drive_square_rates():
    channels = summarize(DRIVE_SQUARE_LOG).channels
    assert channels["MBOT_ENCODERS"].rate_hz == pytest.approx(25, rel=0.05)
    assert channels["ODOMETRY"].rate_hz == pytest.approx(50, rel=0.05)
    assert channels["LIDAR"].rate_hz == pytest.approx(5, rel=0.1)


def test_written_log_reads_back_identically(tmp_path):
    events = list(read_events(DRIVE_SQUARE_LOG))[:500]
    out = tmp_path / "copy.log"
    with LogWriter(out) as writer:
        for event in events:
            writer.write(event.channel, event.timestamp, event.data)
    again = list(read_events(out))
    assert [(e.channel, e.timestamp, e.data) for e in again] == \
           [(e.channel, e.timestamp, e.data) for e in events]
    assert [e.number for e in again] == list(range(500))


def test_lcm_logplayer_accepts_a_written_log(tmp_path):
    events = list(read_events(DRIVE_SQUARE_LOG))[:50]
    out = tmp_path / "played.log"
    with LogWriter(out) as writer:
        for event in events:
            writer.write(event.channel, event.timestamp, event.data)
    player = Path(lcm.LCM_BIN_DIR) / "lcm-logplayer"
    result = subprocess.run([str(player), "-v", "-s", "1000", "-l", "memq://", str(out)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    played = [line for line in result.stdout.splitlines() if " Channel " in line]
    assert len(played) == 50


def _damaged_copy(tmp_path, cut):
    data = DRIVE_SQUARE_LOG.read_bytes()
    out = tmp_path / "damaged.log"
    out.write_bytes(cut(data))
    return out


def test_truncated_log_yields_complete_events_then_one_warning(tmp_path):
    full = list(read_events(DRIVE_SQUARE_LOG))
    offsets, offset = [], 0
    for event in full:
        offsets.append(offset)
        offset += HEADER.size + len(event.channel) + len(event.data)
    cut_at = offsets[1000] + 17  # inside the header of event 1000
    damaged = _damaged_copy(tmp_path, lambda data: data[:cut_at])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        events = list(read_events(damaged))
    assert len(events) == 1000
    assert events[-1].data == full[999].data
    damage = [w for w in caught if issubclass(w.category, LogDamageWarning)]
    assert len(damage) == 1
    assert f"byte {offsets[1000]}" in str(damage[0].message)


def test_truncated_payload_is_reported_where_the_event_starts(tmp_path):
    full = list(read_events(DRIVE_SQUARE_LOG))
    size = sum(HEADER.size + len(e.channel) + len(e.data) for e in full)
    damaged = _damaged_copy(tmp_path, lambda data: data[:size - 5])
    messages = []
    events = list(read_events(damaged, on_damage=messages.append))
    assert len(events) == len(full) - 1
    last_start = size - HEADER.size - len(full[-1].channel) - len(full[-1].data)
    assert len(messages) == 1 and f"byte {last_start}" in messages[0]


def test_corrupt_sync_word_stops_at_the_damage(tmp_path):
    full = list(read_events(DRIVE_SQUARE_LOG))
    first = HEADER.size + len(full[0].channel) + len(full[0].data)

    def corrupt(data):
        return data[:first] + b"\x00\x00\x00\x00" + data[first + 4:]

    messages = []
    events = list(read_events(_damaged_copy(tmp_path, corrupt), on_damage=messages.append))
    assert len(events) == 1
    assert "corrupt" in messages[0] and f"byte {first}" in messages[0]


@pytest.mark.parametrize("content", [b"", b"hello, this is not a log", b"\xed\xa1"])
def test_a_file_that_is_not_a_log_is_one_clear_error(tmp_path, content):
    path = tmp_path / "not.log"
    path.write_bytes(content)
    with pytest.raises(LogFormatError, match="not an LCM log|empty"):
        list(read_events(path))


def test_a_missing_log_is_a_clear_error(tmp_path):
    with pytest.raises(LogFormatError, match="no such log file"):
        list(read_events(tmp_path / "missing.log"))
