"""LCM event logs: the real W18 logs read completely, written logs read back, damage is skipped
and reported, and reading resumes after it."""

import struct
import subprocess
import tempfile
import warnings
from pathlib import Path

import lcm
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbot_lab.errors import LogFormatError
from mbot_lab.logs.eventlog import HEADER, LogDamageWarning, LogWriter, read_events
from mbot_lab.logs.info import summarize
from mbot_lab.paths import CONVEX_LOG, DRIVE_SQUARE_LOG

# The first 300 events of the drive-square log, for damage drawn by hypothesis.
PREFIX = list(read_events(DRIVE_SQUARE_LOG))[:300]
PREFIX_BYTES = DRIVE_SQUARE_LOG.read_bytes()[:PREFIX[-1].offset + HEADER.size + len(PREFIX[-1].channel)
                                             + len(PREFIX[-1].data)]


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
    assert summary.healthy and not summary.damage.sentences()


def test_every_botlab_channel_decodes_with_its_fingerprint():
    for log in (CONVEX_LOG, DRIVE_SQUARE_LOG):
        summary = summarize(log)
        for name, channel in summary.channels.items():
            assert channel.damaged == 0, name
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
    cut_at = full[1000].offset + 17  # inside the header of event 1000
    damaged = _damaged_copy(tmp_path, lambda data: data[:cut_at])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        events = list(read_events(damaged))
    assert len(events) == 1000
    assert events[-1].data == full[999].data
    damage = [w for w in caught if issubclass(w.category, LogDamageWarning)]
    assert len(damage) == 1
    assert str(damage[0].message) == (f"{damaged}: the last 17 bytes, from byte {full[1000].offset}, are "
                                      "not a complete event (a header cut short, 17 of 28 bytes) and "
                                      "were skipped")


def test_truncated_payload_is_reported_where_the_event_starts(tmp_path):
    full = list(read_events(DRIVE_SQUARE_LOG))
    size = DRIVE_SQUARE_LOG.stat().st_size
    damaged = _damaged_copy(tmp_path, lambda data: data[:size - 5])
    stretches = []
    events = list(read_events(damaged, on_damage=stretches.append))
    assert len(events) == len(full) - 1
    assert [(s.offset, s.tail, s.events_lost) for s in stretches] == [(full[-1].offset, True, None)]
    assert f"from byte {full[-1].offset}" in str(stretches[0])


def test_offsets_are_where_each_header_starts():
    full = list(read_events(DRIVE_SQUARE_LOG))
    ends = [e.offset + HEADER.size + len(e.channel) + len(e.data) for e in full]
    assert full[0].offset == 0 and [e.offset for e in full[1:]] == ends[:-1]
    assert ends[-1] == DRIVE_SQUARE_LOG.stat().st_size


def test_a_corrupt_sync_word_loses_only_its_event(tmp_path):
    full = list(read_events(DRIVE_SQUARE_LOG))
    first = full[1].offset

    def corrupt(data):
        return data[:first] + b"\x00\x00\x00\x00" + data[first + 4:]

    stretches = []
    events = list(read_events(_damaged_copy(tmp_path, corrupt), on_damage=stretches.append))
    assert [e.number for e in events] == [0] + list(range(2, len(full)))
    assert [(s.offset, s.length, s.reason, s.events_lost) for s in stretches] == \
           [(first, full[2].offset - first, "no sync word", 1)]


def test_a_damaged_length_is_caught_by_the_header_after_it(tmp_path):
    """A data length grown by exactly the next three events would swallow them unseen; the event
    number of the header it lands on does not follow, and the reader finds them inside."""
    full = list(read_events(DRIVE_SQUARE_LOG))
    k = 2000
    grown = full[k + 4].offset - full[k].offset - HEADER.size - len(full[k].channel)

    def corrupt(data):
        data = bytearray(data)
        struct.pack_into(">I", data, full[k].offset + 24, grown)
        return bytes(data)

    stretches = []
    events = list(read_events(_damaged_copy(tmp_path, corrupt), on_damage=stretches.append))
    assert [e.number for e in events] == [n for n in range(len(full)) if n != k]
    assert [(s.offset, s.length, s.events_lost) for s in stretches] == \
           [(full[k].offset, full[k + 1].offset - full[k].offset, 1)]
    assert stretches[0].reason == "an event length is damaged"


@settings(max_examples=60)
@given(start=st.integers(0, len(PREFIX_BYTES) - 1), flips=st.binary(min_size=1, max_size=300))
def test_damage_anywhere_loses_only_the_events_it_touches(start, flips):
    """XOR any bytes anywhere into the first 300 events: reading never raises, and every event
    whose bytes were not touched comes back unchanged, in order."""
    data = bytearray(PREFIX_BYTES)
    stop = min(start + len(flips), len(data))
    for i in range(start, stop):
        data[i] ^= flips[i - start] or 0xFF
    if data[:4] != PREFIX_BYTES[:4]:
        return  # the file no longer starts as an LCM log: a LogFormatError, tested elsewhere
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "damaged.log"
        path.write_bytes(bytes(data))
        stretches = []
        events = [(e.offset, e.number, e.channel, e.data)
                  for e in read_events(path, on_damage=stretches.append)]
    untouched = [(e.offset, e.number, e.channel, e.data) for e in PREFIX
                 if e.offset + HEADER.size + len(e.channel) + len(e.data) <= start or e.offset >= stop]
    assert set(untouched) <= set(events)
    assert [e[0] for e in events] == sorted(e[0] for e in events)
    skipped = sum(s.length for s in stretches)
    assert skipped + sum(HEADER.size + len(e[2].encode()) + len(e[3]) for e in events) == len(data)


@pytest.mark.parametrize("content", [b"", b"hello, this is not a log", b"\xed\xa1"])
def test_a_file_that_is_not_a_log_is_one_clear_error(tmp_path, content):
    path = tmp_path / "not.log"
    path.write_bytes(content)
    with pytest.raises(LogFormatError, match="not an LCM log|empty"):
        list(read_events(path))


def test_a_missing_log_is_a_clear_error(tmp_path):
    with pytest.raises(LogFormatError, match="no such log file"):
        list(read_events(tmp_path / "missing.log"))
