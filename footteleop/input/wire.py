"""Wire formats of the foot interface (docs/wire-formats.md): encoders, decoders, stream parsers.

Three formats, all little-endian, all carrying ``seq`` (u32, +1 per sample, wraps), ``t_us``
(u32 device microseconds, wraps every 71.6 min) and the eight forces f1..f8 in N:

* ASCII line (serial): ``seq,t_us,f1,f2,f3,f4,f5,f6,f7,f8\\n`` (``\\r\\n`` accepted).
* Binary frame (serial), 47 bytes: ``A5 5A | len u8 = 40 | seq u32 | t_us u32 | 8 x f32 | crc u32``
  with ``crc = CRC-32/ISO-HDLC`` (``zlib.crc32``) over ``len`` through the last force byte.
* UDP datagram, 48 bytes: ``"FT" | version u8 = 1 | n u8 = 8 | seq u32 | t_us u32 | 8 x f32 |
  crc u32`` with the same CRC over everything before it.

Each format has a compatible second form that also carries ``session`` (u32, the device's boot
id: a new random value at every power-up/restart), the only signal by which the host accepts a
sequence that starts over (base.SequenceTracker): ASCII ``seq,t_us,session,f1,...,f8`` (11
fields), binary ``len = 0x80 | 44`` (bit 7: a session u32 follows t_us), UDP ``version = 2``
(52 bytes, session after t_us). Version-1 frames stay valid (session None).

The byte-stream parsers (:class:`AsciiParser`, :class:`BinaryParser`) are incremental: feed
them whatever the port returned, in any chunking; they resync after any fault and count every
dropped line/frame in an :class:`~footteleop.input.base.InputStats` under its reason.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Iterable

import numpy as np

from .base import N_CHANNELS, U32, Frame, InputStats

# ---------------------------------------------------------------------------------- CRC
def crc32(data: bytes) -> int:
    """CRC-32/ISO-HDLC: poly 0x04C11DB7 (reflected 0xEDB88320), init and xorout 0xFFFFFFFF,
    reflected in and out; check value crc32(b"123456789") == 0xCBF43926."""
    return zlib.crc32(data) & 0xFFFFFFFF


# ---------------------------------------------------------------------------------- binary (serial)
SYNC = b"\xa5\x5a"
_BODY = struct.Struct("<II8f")        # seq, t_us, f1..f8 = 40 bytes
_BODY_S = struct.Struct("<III8f")     # seq, t_us, session, f1..f8 = 44 bytes
#: bit 7 of the len byte: the body carries a session u32 after t_us (len & 0x7F = 12 + 4 n)
SESSION_FLAG = 0x80
_CRC = struct.Struct("<I")
BODY_LEN = _BODY.size                 # 40, the value of the len byte
FRAME_LEN = len(SYNC) + 1 + BODY_LEN + _CRC.size   # 47
#: The len byte must be 8 + 4 n for n in 1..MAX_CHANNELS, else the frame is "bad_length".
MAX_CHANNELS = 32


def encode_binary(seq: int, t_us: int, forces, session: int | None = None) -> bytes:
    """One 47-byte serial frame (51 bytes with a ``session`` id). ``seq``, ``t_us`` and
    ``session`` are taken modulo 2**32."""
    if session is None:
        body = bytes([BODY_LEN]) + _BODY.pack(seq % U32, t_us % U32, *_f32(forces))
    else:
        body = bytes([SESSION_FLAG | _BODY_S.size]) + _BODY_S.pack(
            seq % U32, t_us % U32, session % U32, *_f32(forces))
    return SYNC + body + _CRC.pack(crc32(body))


def _f32(forces) -> list[float]:
    f = np.asarray(forces, dtype=np.float64).reshape(-1)
    if f.shape != (N_CHANNELS,):
        raise ValueError(f"expected {N_CHANNELS} forces, got {f.shape[0]}")
    return [float(v) for v in f]


def _valid_forces(values: Iterable[float], stats: InputStats) -> np.ndarray | None:
    f = np.fromiter(values, dtype=np.float64, count=N_CHANNELS)
    if not np.all(np.isfinite(f)):
        stats.reject("non_finite")
        return None
    return f


class BinaryParser:
    """Incremental parser of binary serial frames; ``feed(bytes) -> list[Frame]``.

    Hunts for ``A5 5A``; bytes skipped while hunting are counted once per run as "garbage".
    A len byte that is not 8 + 4 n is "bad_length"; a CRC mismatch is "truncated" when another
    sync pair starts inside the frame (the frame was cut short and the next one began), else
    "bad_crc"; both resync one byte after the failed sync. A well-formed frame with n != 8 is
    "bad_channel_count"; NaN/inf forces "non_finite". ``flush()`` counts a partial tail as
    "truncated" (call it on disconnect).
    """

    def __init__(self, stats: InputStats):
        self.stats = stats
        self._buf = bytearray()
        self._skipping = False   # inside a run of skipped bytes already counted

    def _skip(self) -> None:
        if not self._skipping:
            self.stats.reject("garbage")
            self._skipping = True

    def _fault(self, reason: str) -> None:
        self.stats.reject(reason)
        self._skipping = True    # the failed frame's own bytes are not garbage again

    def feed(self, data: bytes) -> list[Frame]:
        buf = self._buf
        buf += data
        out: list[Frame] = []
        st = self.stats
        i = 0
        n = len(buf)
        while True:
            j = buf.find(SYNC, i)
            if j < 0:
                # keep a trailing A5 that may be the first half of a sync pair
                keep = 1 if n > i and buf[n - 1] == SYNC[0] else 0
                if n - keep > i:
                    self._skip()
                i = n - keep
                break
            if j > i:
                self._skip()
                i = j
            if n - i < 3:
                break
            flag = buf[i + 2] & SESSION_FLAG
            ln = buf[i + 2] & ~SESSION_FLAG & 0xFF
            head = 12 if flag else 8            # seq, t_us (, session)
            if ln < head + 4 or (ln - head) % 4 or (ln - head) // 4 > MAX_CHANNELS:
                self._fault("bad_length")
                i += 1
                continue
            end = i + 3 + ln + 4
            if n < end:
                break
            body = bytes(buf[i + 2:i + 3 + ln])
            (crc,) = _CRC.unpack_from(buf, i + 3 + ln)
            if crc != crc32(body):
                cut = buf.find(SYNC, i + 1, end - 1) >= 0
                self._fault("truncated" if cut else "bad_crc")
                i += 1
                continue
            i = end
            self._skipping = False
            nch = (ln - head) // 4
            if nch != N_CHANNELS:
                st.reject("bad_channel_count")
                continue
            if flag:
                seq, t_us, session, *vals = _BODY_S.unpack_from(body, 1)
            else:
                (seq, t_us, *vals), session = _BODY.unpack_from(body, 1), None
            f = _valid_forces(vals, st)
            if f is not None:
                out.append(Frame(seq, t_us, f, session))
        del buf[:i]
        return out

    def flush(self) -> None:
        """Drop what is left at the end of the stream: a partial frame is "truncated"."""
        if self._buf.startswith(SYNC):
            self.stats.reject("truncated")
        elif self._buf:
            self._skip()
        self._buf.clear()
        self._skipping = False


# ---------------------------------------------------------------------------------- ASCII (serial)
#: Longest accepted line (bytes, without newline); longer runs are "line_too_long".
MAX_LINE = 256
_N_FIELDS = 2 + N_CHANNELS


def encode_ascii(seq: int, t_us: int, forces, decimals: int = 4,
                 session: int | None = None) -> bytes:
    """``seq,t_us,f1,...,f8\\n`` as an Arduino/HX711-class board prints it (``decimals`` digits);
    with a ``session`` id: ``seq,t_us,session,f1,...,f8\\n``."""
    fs = ",".join(f"{v:.{decimals}f}" for v in _f32(forces))
    sid = "" if session is None else f"{session % U32},"
    return f"{seq % U32},{t_us % U32},{sid}{fs}\n".encode("ascii")


class AsciiParser:
    """Incremental parser of ASCII lines; ``feed(bytes) -> list[Frame]``.

    Resyncs at every newline. With ``sync_on_start`` (default) the bytes before the first newline
    are dropped as "truncated": a port opened mid-line would otherwise turn the tail of a line
    (``2,1000,...`` from ``12,1000,...``) into a wrong but well-formed sample. Faults: a line that
    is not ASCII digits/sign/point/exponent/comma is "garbage" (so ``5_6``, which Python's
    float() reads as 56, never parses); a field count other than 10 (11 with a session id)
    "bad_channel_count"; an unparseable number, a negative or out-of-range seq/t_us "bad_field";
    nan/inf "non_finite"; more than MAX_LINE bytes without a newline "line_too_long". Empty lines
    are ignored.
    """

    _ALLOWED = frozenset(b"0123456789+-.eE,\r \tnaifNAIFty")

    def __init__(self, stats: InputStats, sync_on_start: bool = True):
        self.stats = stats
        self._buf = bytearray()
        self._synced = not sync_on_start
        self._overlong = False

    def feed(self, data: bytes) -> list[Frame]:
        buf = self._buf
        buf += data
        out: list[Frame] = []
        start = 0
        while True:
            k = buf.find(b"\n", start)
            if k < 0:
                break
            line = bytes(buf[start:k])
            start = k + 1
            if self._overlong:
                self._overlong = False
                continue
            if not self._synced:
                self._synced = True
                if line.strip():
                    self.stats.reject("truncated")
                continue
            f = self._parse(line)
            if f is not None:
                out.append(f)
        del buf[:start]
        if len(buf) > MAX_LINE:
            if not self._overlong:
                self.stats.reject("line_too_long")
            self._overlong = True   # swallow the rest of this line up to its newline
            self._synced = True
            buf.clear()
        return out

    def _parse(self, line: bytes) -> Frame | None:
        st = self.stats
        line = line.strip()
        if not line:
            return None
        if not self._ALLOWED.issuperset(line):
            st.reject("garbage")
            return None
        parts = line.split(b",")
        if len(parts) not in (_N_FIELDS, _N_FIELDS + 1):
            st.reject("bad_channel_count")
            return None
        k = len(parts) - N_CHANNELS          # 2: seq, t_us; 3: seq, t_us, session
        try:
            ints = [int(p) for p in parts[:k]]
            vals = [float(p) for p in parts[k:]]
        except ValueError:
            st.reject("bad_field")
            return None
        if not all(0 <= v < U32 for v in ints):
            st.reject("bad_field")
            return None
        seq, t_us = ints[0], ints[1]
        session = ints[2] if k == 3 else None
        if not all(math.isfinite(v) for v in vals):
            st.reject("non_finite")
            return None
        return Frame(seq, t_us, np.array(vals, dtype=np.float64), session)

    def flush(self) -> None:
        """Drop a partial line left at the end of the stream (counted "truncated")."""
        if self._buf.strip() and not self._overlong:
            self.stats.reject("truncated")
        self._buf.clear()
        self._overlong = False


# ---------------------------------------------------------------------------------- UDP
MAGIC = b"FT"
VERSION = 1
VERSION_SESSION = 2                           # version 2: a session u32 follows t_us
_DGRAM_HEAD = struct.Struct("<2sBBII")       # magic, version, n, seq, t_us = 12 bytes
_DGRAM_HEAD_S = struct.Struct("<2sBBIII")    # ... , session = 16 bytes
DATAGRAM_LEN = _DGRAM_HEAD.size + 4 * N_CHANNELS + _CRC.size   # 48 (52 in version 2)


def encode_datagram(seq: int, t_us: int, forces, session: int | None = None) -> bytes:
    """One 48-byte UDP datagram (version 1), or 52 bytes (version 2) with a ``session`` id."""
    if session is None:
        head = _DGRAM_HEAD.pack(MAGIC, VERSION, N_CHANNELS, seq % U32, t_us % U32)
    else:
        head = _DGRAM_HEAD_S.pack(MAGIC, VERSION_SESSION, N_CHANNELS, seq % U32, t_us % U32,
                                  session % U32)
    payload = head + struct.pack("<8f", *_f32(forces))
    return payload + _CRC.pack(crc32(payload))


def decode_datagram(data: bytes, stats: InputStats) -> Frame | None:
    """A datagram -> Frame, or None with the fault counted: "bad_length" (shorter than a header,
    or size != 16 + 4 n), "bad_magic", "bad_version", "bad_crc", "bad_channel_count",
    "non_finite". Checks run in that order, so the CRC guards every field it covers."""
    if len(data) < _DGRAM_HEAD.size + _CRC.size:
        stats.reject("bad_length")
        return None
    magic, version, n, seq, t_us = _DGRAM_HEAD.unpack_from(data)
    if magic != MAGIC:
        stats.reject("bad_magic")
        return None
    if version not in (VERSION, VERSION_SESSION):
        stats.reject("bad_version")
        return None
    head = _DGRAM_HEAD.size if version == VERSION else _DGRAM_HEAD_S.size
    if len(data) < head + _CRC.size or len(data) != head + 4 * n + _CRC.size:
        stats.reject("bad_length")
        return None
    (crc,) = _CRC.unpack_from(data, len(data) - 4)
    if crc != crc32(data[:-4]):
        stats.reject("bad_crc")
        return None
    if n != N_CHANNELS:
        stats.reject("bad_channel_count")
        return None
    session = None if version == VERSION else _DGRAM_HEAD_S.unpack_from(data)[5]
    f = _valid_forces(struct.unpack_from("<8f", data, head), stats)
    return None if f is None else Frame(seq, t_us, f, session)


def make_parser(fmt: str, stats: InputStats):
    """The byte-stream parser for a serial ``format`` ("ascii" or "binary")."""
    if fmt == "ascii":
        return AsciiParser(stats)
    if fmt == "binary":
        return BinaryParser(stats)
    raise ValueError(f"unknown serial format {fmt!r}")
