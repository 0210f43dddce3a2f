"""The rosserial-style framing: exact bytes, the mod-255 quirk, and a decoder that never gives up."""

import numpy as np
from hypothesis import given, strategies as st

from mbot_lab.link.frames import ERROR_KINDS, FrameDecoder, checksum, encode_frame, split16
from mbot_lab.link.topics import CLASSIC, LEGACY


def test_checksum_is_255_minus_sum_mod_256():
    assert checksum(b"") == 255
    assert checksum(bytes([20, 0])) == 235
    assert checksum(bytes([200, 100])) == 255 - (300 % 256)


def test_frame_bytes_match_the_firmware_layout():
    payload = bytes(range(8))
    frame = encode_frame(201, payload)
    assert frame[:7] == bytes([0xFF, 0xFE, 8, 0, 247, 201, 0])
    assert frame[7:15] == payload
    assert frame[15] == 255 - ((201 + sum(payload)) % 256)
    assert len(frame) == 8 + 8


def test_low_byte_is_mod_255_like_the_firmware():
    # 300 = 0x012C: the firmware writes low = 300 % 255 = 45, high = 300 >> 8 = 1.
    assert split16(300) == (45, 1)
    assert split16(300, firmware_quirk=False) == (0x2C, 1)
    assert split16(255) == (0, 0)                 # 255 collapses to zero on the wire
    assert split16(254) == split16(254, firmware_quirk=False) == (254, 0)
    frame = encode_frame(201, bytes(300))
    assert frame[2:4] == bytes([45, 1])
    # A reader rebuilds high·256 + low = 301, so the firmware's own frame does not decode...
    dec = FrameDecoder()
    assert dec.feed(frame) == []
    # ... while the corrected encoding does.
    good = encode_frame(201, bytes(300), firmware_quirk=False)
    assert [f.payload for f in FrameDecoder().feed(good)] == [bytes(300)]


def _all_topics():
    return [(t.id, t.size) for t in CLASSIC] + [(t.id, t.size) for t in LEGACY]


frames_st = st.lists(
    st.sampled_from(_all_topics()).flatmap(
        lambda ts: st.tuples(st.just(ts[0]), st.binary(min_size=ts[1], max_size=ts[1]))),
    min_size=1, max_size=8)


@given(frames_st)
def test_encode_decode_round_trip(frames):
    stream = b"".join(encode_frame(t, p) for t, p in frames)
    out = FrameDecoder().feed(stream)
    assert [(f.topic, f.payload) for f in out] == frames


@given(frames_st, st.lists(st.integers(min_value=0, max_value=10_000), max_size=12),
       st.binary(max_size=40))
def test_any_split_decodes_the_same(frames, cuts, garbage):
    stream = garbage + b"".join(encode_frame(t, p) + garbage for t, p in frames)
    whole = FrameDecoder(CLASSIC.sizes)
    expected = whole.feed(stream)
    dec = FrameDecoder(CLASSIC.sizes)
    got = []
    points = sorted({c % (len(stream) + 1) for c in cuts} | {0, len(stream)})
    for a, b in zip(points, points[1:]):
        got += dec.feed(stream[a:b])
    assert got == expected
    assert dec.flush() == whole.flush()
    assert dec.errors == whole.errors


# Garbage as it occurs on a real link: random bytes, lone sync bytes, and the beginnings of frames
# cut short (a Pico reset mid-frame), which make the decoder wait for bytes that never come.
_cut_frame = st.tuples(st.sampled_from([t for t in CLASSIC]), st.integers(1, 80)).map(
    lambda tc: encode_frame(tc[0].id, bytes(tc[0].size))[:tc[1] % (tc[0].size + 7) + 1])
garbage_st = st.lists(st.one_of(st.binary(max_size=20), _cut_frame,
                                st.just(b"\xff"), st.just(b"\xff\xfe")),
                      max_size=3).map(b"".join)


@given(st.lists(st.tuples(st.sampled_from([t.id for t in CLASSIC]), st.binary(max_size=30)),
                min_size=1, max_size=6),
       st.lists(garbage_st, min_size=7, max_size=7))
def test_garbage_between_frames_loses_no_frame(choices, garbages):
    frames = [(t, bytes(CLASSIC.by_id[t].size)) if not p else
              (t, (p * CLASSIC.by_id[t].size)[:CLASSIC.by_id[t].size]) for t, p in choices]
    stream = b"".join(g + encode_frame(t, p) for g, (t, p) in zip(garbages, frames)) + garbages[-1]
    dec = FrameDecoder(CLASSIC.sizes)
    out = dec.feed(stream) + dec.flush()  # the end of the input releases a frame still waited for
    got = [(f.topic, f.payload) for f in out]
    # Garbage may itself contain a well-formed frame of a known size; every real frame must be
    # there, in order.
    it = iter(got)
    assert all(any(g == f for g in it) for f in frames)


@given(st.binary(max_size=2000))
def test_never_raises_on_wire_input(data):
    dec = FrameDecoder(CLASSIC.sizes)
    for i in range(0, len(data), 37):
        dec.feed(data[i:i + 37])
    assert set(dec.errors) == set(ERROR_KINDS)


def test_each_error_kind_is_counted_and_the_next_frame_survives():
    good = encode_frame(221, bytes(48))
    cases = {
        "garbage_bytes": b"\x01\x02\x03",
        "bad_version": bytes([0xFF, 0x00]),
        "bad_length_checksum": bytearray(good),
        "too_long": bytes([0xFF, 0xFE, 0x00, 0x10, checksum([0x00, 0x10]), 1, 1]),
        "bad_checksum": bytearray(good),
        "unknown_topic": encode_frame(199, bytes(8)),
        "wrong_size": encode_frame(221, bytes(47)),
    }
    cases["bad_length_checksum"][4] ^= 0x55
    cases["bad_checksum"][-1] ^= 0x01
    for kind, bad in cases.items():
        dec = FrameDecoder(CLASSIC.sizes)
        out = dec.feed(bytes(bad) + good)
        assert [f.topic for f in out] == [221], kind
        assert dec.errors[kind] >= 1, kind
        others = {k: v for k, v in dec.errors.items() if v and k not in (kind, "garbage_bytes")}
        assert not others, (kind, others)


def test_dropped_well_formed_frame_is_not_counted_as_garbage():
    dec = FrameDecoder(CLASSIC.sizes)
    dec.feed(encode_frame(199, bytes(8)) + encode_frame(201, bytes(8)))
    assert dec.errors["unknown_topic"] == 1
    assert dec.errors["garbage_bytes"] == 0


def test_split_frame_waits_for_the_rest():
    frame = encode_frame(210, bytes(20))
    dec = FrameDecoder(CLASSIC.sizes)
    for byte in frame[:-1]:
        assert dec.feed(bytes([byte])) == []
    assert dec.pending == len(frame) - 1
    assert [f.topic for f in dec.feed(frame[-1:])] == [210]
    assert dec.pending == 0


def test_frame_hidden_in_a_damaged_frame_is_found():
    # A truncated frame followed by a whole one: the decoder must not swallow the second frame
    # while waiting for the first one's missing bytes.
    first = encode_frame(220, bytes(76))[:30]
    second = encode_frame(221, np.arange(48, dtype=np.uint8).tobytes())
    third = encode_frame(201, bytes(8))
    out = FrameDecoder(CLASSIC.sizes).feed(first + second + third)
    assert [f.topic for f in out] == [221, 201]


def test_end_of_input_releases_a_frame_behind_a_cut_one():
    cut = encode_frame(220, bytes(76))[:20]          # header says 76 bytes follow; they never do
    last = encode_frame(201, bytes(8))
    dec = FrameDecoder(CLASSIC.sizes)
    assert dec.feed(cut + last) == []                 # still waiting: more bytes may come
    assert [f.topic for f in dec.flush()] == [201]
    assert dec.errors["truncated"] == 1 and dec.errors["bad_checksum"] == 0
    dec.feed(b"\xff\xfe\x14")
    dec.flush()
    assert dec.errors["truncated"] == 2
    assert dec.pending == 0


def test_wrong_size_header_does_not_hold_back_the_next_frame():
    bad_header = encode_frame(221, bytes(47))[:7]     # a 47-byte ENCODERS header, body lost
    out = FrameDecoder(CLASSIC.sizes).feed(bad_header + encode_frame(201, bytes(8)))
    assert [f.topic for f in out] == [201]


def test_chance_valid_frame_made_of_garbage_does_not_eat_the_real_one():
    # Found by hypothesis: a cut-off ODOMETRY frame whose missing tail, taken from the real frame
    # behind it, happens to satisfy the one-byte checksum (1 chance in 256).
    cut = b"\xff\xfe\x14\x00\xeb\xd2" + bytes(18)
    real = encode_frame(221, bytes(48))
    dec = FrameDecoder(CLASSIC.sizes)
    assert [f.topic for f in dec.feed(cut + real)] == [221]
    assert dec.errors["overlapped"] == 1
