"""Frames on a pipe: frames written back to back come out whole and in order, and a broken or
silent peer is an error, never a hang."""

import os
import struct
import time

import numpy as np
import pytest

from mbot_lab.boundary.wire import Codec, FrameReader, WireError, send


def _codec():
    return Codec(on_unknown=lambda value: None, on_tag={})


def test_frames_sent_back_to_back_arrive_whole_and_in_order():
    r, w = os.pipe()
    codec, frames = _codec(), []
    for k in range(3):
        buffers: list[bytes] = []
        tree = codec.encode({"k": k, "a": np.arange(5.0) * k, "t": (1, float("nan"))}, buffers)
        send(w, {"value": tree}, buffers)
        frames.append(k)
    reader = FrameReader(r)
    for k in frames:
        header, buffers = reader.receive(time.monotonic() + 1)
        value = codec.decode(header["value"], buffers)
        assert value["k"] == k and np.array_equal(value["a"], np.arange(5.0) * k)
        assert value["t"][0] == 1 and np.isnan(value["t"][1])
    os.close(w)
    with pytest.raises(EOFError):
        reader.receive()
    os.close(r)


def test_a_silent_peer_times_out_and_a_garbage_header_is_a_wire_error():
    r, w = os.pipe()
    reader = FrameReader(r)
    with pytest.raises(TimeoutError):
        reader.receive(time.monotonic() + 0.05)
    os.write(w, struct.pack(">I", 5) + b"nope!")
    with pytest.raises(WireError, match="not JSON"):
        reader.receive(time.monotonic() + 1)
    os.write(w, struct.pack(">I", 1 << 31))
    with pytest.raises(WireError, match="size limit"):
        reader.receive(time.monotonic() + 1)
    os.close(w)
    os.close(r)
