"""The MBot serial framing (rosserial style) and an incremental decoder that never raises.

A frame, as the MBot firmware writes it (`comms/src/common.c` ``encode_msg``; the same code in the
F23+ `mbot_firmware` and `mbot_lcm_base/mbot_lcm_serial`)::

    FF  FE  len_lo len_hi  cs(len_lo, len_hi)  topic_lo topic_hi  payload[len]  cs(topic_lo, topic_hi, payload)

with checksum ``cs(bytes) = 255 − (Σ bytes mod 256)``. Header 7 bytes, footer 1 byte.

The firmware's quirk, reproduced byte for byte: the *low* byte of the length and of the topic is
written as ``value mod 255`` (not ``mod 256``) while the high byte is ``value >> 8``; readers rebuild
``value = high·256 + low``. For every value below 255 (all real payload sizes and topic ids) this is
the ordinary little-endian split; from 255 on the reader sees a different value than was written
(255 → 0, 300 → 301). `encode_frame(..., firmware_quirk=False)` writes the correct low byte instead.

`FrameDecoder` is fed arbitrary chunks and returns whole frames. A candidate frame starts at each
0xFF; when it fails a check, the decoder moves on by one byte (not by the whole candidate), so a
valid frame that starts inside garbage or inside a damaged frame is never lost. The outcome
depends only on the byte stream, not on how it was split into chunks.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Mapping

SYNC = 0xFF
VERSION = 0xFE
HEADER_LEN = 7
FOOTER_LEN = 1
OVERHEAD = HEADER_LEN + FOOTER_LEN

ERROR_KINDS = (
    "garbage_bytes",        # bytes skipped while looking for a frame (not a frame count)
    "bad_version",          # 0xFF not followed by the protocol version 0xFE
    "bad_length_checksum",  # header checksum over the two length bytes wrong
    "too_long",             # a length above the decoder's limit (a corrupt header, surely)
    "bad_checksum",         # checksum over topic + payload wrong
    "truncated",            # the input ended inside a frame (see FrameDecoder.flush)
    "overlapped",           # a chance-valid frame that overlaps a real one (the real one wins)
    "unknown_topic",        # a well-formed frame of a topic not in the table
    "wrong_size",           # a well-formed frame whose payload size does not match its topic
)


def checksum(data: bytes | bytearray | memoryview) -> int:
    """rosserial checksum: 255 − (sum of the bytes mod 256)."""
    return 255 - (sum(data) % 256)


def split16(value: int, *, firmware_quirk: bool = True) -> tuple[int, int]:
    """(low, high) bytes of a 16-bit header value as the firmware writes them (low = value mod 255)."""
    low = value % 255 if firmware_quirk else value & 0xFF
    return low & 0xFF, (value >> 8) & 0xFF


def encode_frame(topic: int, payload: bytes, *, firmware_quirk: bool = True) -> bytes:
    """One frame carrying `payload` on `topic`, byte-identical to the firmware's ``encode_msg``."""
    if not 0 <= topic <= 0xFFFF:
        raise ValueError(f"topic id {topic} does not fit in 16 bits")
    if len(payload) > 0xFFFF:
        raise ValueError(f"payload of {len(payload)} bytes does not fit the 16-bit length")
    len_lo, len_hi = split16(len(payload), firmware_quirk=firmware_quirk)
    topic_lo, topic_hi = split16(topic, firmware_quirk=firmware_quirk)
    body = bytes((topic_lo, topic_hi)) + bytes(payload)
    return (bytes((SYNC, VERSION, len_lo, len_hi, checksum((len_lo, len_hi))))
            + body + bytes((checksum(body),)))


@dataclass(frozen=True, slots=True)
class Frame:
    topic: int
    payload: bytes


class FrameDecoder:
    """Incremental decoder: ``feed(chunk)`` returns the frames completed by `chunk`.

    Args:
        sizes: payload size of every known topic. Frames of other topics are counted as
            ``unknown_topic``, frames of the wrong size as ``wrong_size``; both are dropped as soon
            as their header is in (the body is then rescanned for frames). None accepts every
            topic and size.
        max_payload: longer lengths are treated as a corrupt header (``too_long``), so one bad
            header cannot make the decoder wait for kilobytes before it resynchronises.

    ``errors`` counts each kind of problem (see `ERROR_KINDS`); ``frames`` counts good frames.
    """

    def __init__(self, sizes: Mapping[int, int] | None = None, *, max_payload: int = 512) -> None:
        self.sizes = dict(sizes) if sizes is not None else None
        self.max_payload = max_payload
        self.errors: Counter[str] = Counter({kind: 0 for kind in ERROR_KINDS})
        self.frames = 0
        self._buf = bytearray()
        # Bytes still to skip silently: the body of a well-formed frame we dropped (unknown topic,
        # wrong size) is rescanned for frames, but its bytes are not garbage.
        self._quiet = 0

    def feed(self, chunk: bytes | bytearray | memoryview, *, final: bool = False) -> list[Frame]:
        """The frames completed by `chunk`; ``final=True`` at the end of the input (see `flush`)."""
        self._buf += chunk
        out: list[Frame] = []
        buf = self._buf
        pos = 0
        while True:
            start = buf.find(SYNC, pos)
            if start < 0:
                self._skip(len(buf) - pos)
                pos = len(buf)
                break
            self._skip(start - pos)
            pos = start
            if len(buf) - pos < 2:
                if final:
                    self._reject("truncated")
                    pos += 1
                    continue
                break
            if buf[pos + 1] != VERSION:
                self._reject("bad_version")
                pos += 1
                continue
            if len(buf) - pos < HEADER_LEN:
                if final:
                    self._reject("truncated")
                    pos += 1
                    continue
                break
            len_lo, len_hi = buf[pos + 2], buf[pos + 3]
            if checksum((len_lo, len_hi)) != buf[pos + 4]:
                self._reject("bad_length_checksum")
                pos += 1
                continue
            length = len_hi * 256 + len_lo
            if length > self.max_payload:
                self._reject("too_long")
                pos += 1
                continue
            topic = buf[pos + 6] * 256 + buf[pos + 5]
            if self.sizes is not None and self.sizes.get(topic) != length:
                # Known from the header alone: do not wait for a body we would drop anyway (a
                # corrupt header would otherwise hold back the frames behind it).
                self.errors["unknown_topic" if topic not in self.sizes else "wrong_size"] += 1
                self._quiet = HEADER_LEN + length + FOOTER_LEN
                self._skip(1)
                pos += 1
                continue
            end = pos + HEADER_LEN + length + FOOTER_LEN
            if len(buf) < end:
                if final:
                    self._reject("truncated")
                    pos += 1
                    continue
                break
            body = buf[pos + 5:end - 1]
            if checksum(body) != buf[end - 1]:
                self._reject("bad_checksum")
                pos += 1
                continue
            rival = self._rival(buf, pos, end, final)
            if rival is None:
                break  # a frame starting inside this one is not complete yet: wait for it
            if rival:
                self._reject("overlapped")
                pos += 1
                continue
            out.append(Frame(topic, bytes(body[2:])))
            self.frames += 1
            self._quiet = 0
            pos = end
        del buf[:pos]
        return out

    def _rival(self, buf: bytearray, pos: int, end: int, final: bool) -> bool | None:
        """Does a valid frame start inside the frame at [pos, end) and run past its end?

        With a one-byte checksum, 1 in 256 cut-off frames followed by a real frame "validates"
        with the real frame's first bytes as its tail. The real frame is then the one that starts
        inside and ends outside; it wins. None: a candidate rival is still incomplete.
        """
        q = buf.find(b"\xff\xfe", pos + 1, end)
        while q >= 0:
            if len(buf) - q < HEADER_LEN:
                if not final:
                    return None
            elif checksum(buf[q + 2:q + 4]) == buf[q + 4]:
                length = buf[q + 3] * 256 + buf[q + 2]
                topic = buf[q + 6] * 256 + buf[q + 5]
                known = self.sizes is None or self.sizes.get(topic) == length
                q_end = q + HEADER_LEN + length + FOOTER_LEN
                if known and length <= self.max_payload and q_end > end:
                    if q_end > len(buf):
                        if not final:
                            return None
                    elif checksum(buf[q + 5:q_end - 1]) == buf[q_end - 1]:
                        return True
            q = buf.find(b"\xff\xfe", q + 1, end)
        return False

    def flush(self) -> list[Frame]:
        """End of input: give up on a frame still waiting for bytes and decode what follows it."""
        return self.feed(b"", final=True)

    @property
    def pending(self) -> int:
        """Bytes held back waiting for the rest of a frame."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget a partial frame (after the port was reopened)."""
        self._buf.clear()
        self._quiet = 0

    def _reject(self, kind: str) -> None:
        self.errors[kind] += 1
        self._skip(1)

    def _skip(self, n: int) -> None:
        quiet = min(n, self._quiet)
        self._quiet -= quiet
        self.errors["garbage_bytes"] += n - quiet
