"""Wire formats: round trips, the documented worked frames, every fault under its reason, fuzz."""

import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from footteleop.input import (AsciiParser, BinaryParser, InputStats, crc32, decode_datagram,
                              encode_ascii, encode_binary, encode_datagram)
from footteleop.input.wire import DATAGRAM_LEN, FRAME_LEN

DOC = Path(__file__).resolve().parents[1] / "docs" / "wire-formats.md"
F = np.array([5.6, 5.6, 5.6, 5.6, 5.6, 5.6, 0.25, 0.0])


def forces(seed=0):
    return 5.6 + np.random.default_rng(seed).normal(0, 2, 8)


def parse(parser_cls, data, chunks=None, **kw):
    stats = InputStats()
    p = parser_cls(stats, **kw)
    out = []
    if chunks is None:
        out += p.feed(data)
    else:
        for i in range(0, len(data), chunks):
            out += p.feed(data[i:i + chunks])
    return out, stats


def test_crc_is_crc32_iso_hdlc():
    assert crc32(b"123456789") == 0xCBF43926


@pytest.mark.parametrize("seq,t_us", [(0, 0), (1, 1000), (2**32 - 1, 2**32 - 1), (2**32 + 3, 7)])
def test_round_trips(seq, t_us):
    f = forces(seq % 97)
    f32 = np.array(f, dtype=np.float32).astype(np.float64)
    (fr,), st_ = parse(BinaryParser, encode_binary(seq, t_us, f))
    assert (fr.seq, fr.t_us) == (seq % 2**32, t_us % 2**32) and np.array_equal(fr.forces, f32)
    fr = decode_datagram(encode_datagram(seq, t_us, f), st_)
    assert (fr.seq, fr.t_us) == (seq % 2**32, t_us % 2**32) and np.array_equal(fr.forces, f32)
    (fr,), st_ = parse(AsciiParser, encode_ascii(seq, t_us, f), sync_on_start=False)
    assert (fr.seq, fr.t_us) == (seq % 2**32, t_us % 2**32)
    np.testing.assert_allclose(fr.forces, f, atol=5e-5)
    assert st_.rejected == 0


def test_sizes():
    assert len(encode_binary(0, 0, F)) == FRAME_LEN == 47
    assert len(encode_datagram(0, 0, F)) == DATAGRAM_LEN == 48


def _doc_hex(title):
    text = DOC.read_text()
    block = text[text.index(title):].split("```")[1]
    # each line: hex byte pairs first, then a comment
    return bytes.fromhex(" ".join(re.match(r"((?:[0-9A-F]{2}\s+)*)", ln + " ").group(1)
                                  for ln in block.splitlines()))


def test_documented_examples_match_encoders():
    assert _doc_hex("Worked example (seq 1") == encode_binary(1, 1000, F)
    assert _doc_hex("Worked example (same sample") == encode_datagram(1, 1000, F)
    assert b"1,1000,5.6000,5.6000,5.6000,5.6000,5.6000,5.6000,0.2500,0.0000\n" == encode_ascii(1, 1000, F)


@pytest.mark.parametrize("cls,enc", [(BinaryParser, encode_binary), (AsciiParser, encode_ascii)])
def test_chunking_does_not_matter(cls, enc):
    data = b"\n" + b"".join(enc(k, 1000 * k, forces(k)) for k in range(50))
    whole, s1 = parse(cls, data)
    for n in (1, 3, 46, 47, 64):
        parts, s2 = parse(cls, data, chunks=n)
        assert [f.seq for f in parts] == [f.seq for f in whole] == list(range(50))
        assert s2.reasons == s1.reasons


# ------------------------------------------------------------------ binary faults
def good(k):
    return encode_binary(k, 1000 * k, forces(k))


def frame_with(nch, vals=None):
    vals = list(forces()) if vals is None else vals
    body = bytes([8 + 4 * nch]) + struct.pack(f"<II{nch}f", 5, 5000, *vals[:nch])
    return b"\xa5\x5a" + body + struct.pack("<I", crc32(body))


@pytest.mark.parametrize("bad,reason", [
    (b"hello garbage", "garbage"),
    (good(1)[:20], "truncated"),                                          # cut short by frame 2
    (good(1)[:-1] + bytes([good(1)[-1] ^ 0xFF]), "bad_crc"),
    (good(1)[:10] + bytes([good(1)[10] ^ 0x01]) + good(1)[11:], "bad_crc"),
    (b"\xa5\x5a\x07" + bytes(20), "bad_length"),
    (frame_with(6), "bad_channel_count"),
    (frame_with(8, [5.6] * 7 + [math.nan]), "non_finite"),
    (frame_with(8, [math.inf] + [5.6] * 7), "non_finite"),
])
def test_binary_faults_counted_and_dropped(bad, reason):
    frames, st_ = parse(BinaryParser, good(0) + bad + good(2) + good(3))
    assert [f.seq for f in frames] == [0, 2, 3]
    assert st_.reasons[reason] >= 1
    assert all(np.all(np.isfinite(f.forces)) for f in frames)


def test_binary_truncated_tail_on_flush():
    st_ = InputStats()
    p = BinaryParser(st_)
    assert [f.seq for f in p.feed(good(0) + good(1)[:30])] == [0]
    p.flush()
    assert st_.reasons == {"truncated": 1}


# ------------------------------------------------------------------ ascii faults
def line(k, f=None):
    return encode_ascii(k, 1000 * k, forces(k) if f is None else f)


@pytest.mark.parametrize("bad,reason", [
    (b"\x00\xff\xfegarbage!\n", "garbage"),
    (b"3,3000,5.6,5.6,5.6\n", "bad_channel_count"),
    (b"3,3000," + b"5.6," * 9 + b"5.6\n", "bad_channel_count"),
    (b"3,3000,5.6,5.6,5.6,5.6,5.6,5.6,5..6,5.6\n", "bad_field"),
    (b"-3,3000,5.6,5.6,5.6,5.6,5.6,5.6,5.6,5.6\n", "bad_field"),
    (b"3,4294967296,5.6,5.6,5.6,5.6,5.6,5.6,5.6,5.6\n", "bad_field"),
    (b"3,3000,5.6,5.6,nan,5.6,5.6,5.6,5.6,5.6\n", "non_finite"),
    (b"3,3000,5.6,5.6,5.6,5.6,5.6,5.6,5.6,-inf\n", "non_finite"),
    (b"7" * 300 + b"\n", "line_too_long"),
    (line(1)[:25] + line(2), "bad_channel_count"),                        # line cut by the next
])
def test_ascii_faults_counted_and_dropped(bad, reason):
    frames, st_ = parse(AsciiParser, line(0) + bad + line(5) + line(6), chunks=7)
    # the first line is dropped as possibly partial ("truncated")
    assert [f.seq for f in frames] == [5, 6]
    assert st_.reasons[reason] >= 1
    assert st_.reasons["truncated"] >= 1


def test_ascii_partial_first_line_never_becomes_a_sample():
    data = line(12)[1:] + line(13)          # port opened mid-line: "2,12000,..." is well formed
    frames, st_ = parse(AsciiParser, data)
    assert [f.seq for f in frames] == [13] and st_.reasons == {"truncated": 1}


def test_ascii_crlf_and_blank_lines():
    data = b"\r\n" + line(1).replace(b"\n", b"\r\n") + b"\n\n" + line(2)
    frames, st_ = parse(AsciiParser, data)
    assert [f.seq for f in frames] == [1, 2] and st_.rejected == 0


# ------------------------------------------------------------------ udp faults
def dgram(k=1):
    return encode_datagram(k, 1000 * k, forces(k))


def resign(d):
    return d[:-4] + struct.pack("<I", crc32(d[:-4]))


@pytest.mark.parametrize("bad,reason", [
    (b"", "bad_length"),
    (dgram()[:20], "bad_length"),
    (dgram() + b"\x00", "bad_length"),
    (b"XX" + dgram()[2:], "bad_magic"),
    (resign(dgram()[:2] + b"\x03" + dgram()[3:]), "bad_version"),
    (dgram()[:-1] + b"\x00", "bad_crc"),
    (dgram()[:20] + b"\x01" + dgram()[21:], "bad_crc"),
    (resign(b"FT\x01\x06" + dgram()[4:36] + b"\x00" * 4), "bad_channel_count"),
    (resign(dgram()[:12] + struct.pack("<f", math.nan) + dgram()[16:]), "non_finite"),
])
def test_datagram_faults(bad, reason):
    st_ = InputStats()
    assert decode_datagram(bad, st_) is None
    assert st_.reasons == {reason: 1} and st_.rejected == 1


# ------------------------------------------------------------------ fuzz
FUZZ = settings(max_examples=300, deadline=None)


def _finite(frames):
    return all(f.forces.shape == (8,) and np.all(np.isfinite(f.forces)) for f in frames)


@FUZZ
@given(st.binary(max_size=600), st.integers(1, 64))
def test_fuzz_stream_parsers_never_raise(data, chunk):
    for cls in (AsciiParser, BinaryParser):
        frames, _ = parse(cls, data, chunks=chunk)
        assert _finite(frames)


@FUZZ
@given(st.binary(max_size=120))
def test_fuzz_datagram_never_raises(data):
    fr = decode_datagram(data, InputStats())
    assert fr is None or np.all(np.isfinite(fr.forces))


@FUZZ
@given(st.lists(st.binary(max_size=80), min_size=1, max_size=6), st.integers(1, 50))
def test_fuzz_binary_recovers_frames_embedded_in_junk(junks, chunk):
    data, expected = b"", []
    for k, junk in enumerate(junks):
        data += junk + good(k)
        expected.append(k)
    frames, _ = parse(BinaryParser, data, chunks=chunk)
    # junk may itself contain a sync and a length that swallows the next frame, so recovered
    # frames are a subsequence; without sync bytes in the junk every frame is recovered
    seqs = [f.seq for f in frames]
    assert set(seqs) <= set(expected) and seqs == sorted(seqs)
    if not any(b"\xa5" in j for j in junks):
        assert seqs == expected


@FUZZ
@given(st.lists(st.binary(max_size=80).map(lambda b: b.replace(b"\n", b"")), min_size=1,
                max_size=6), st.integers(1, 50))
def test_fuzz_ascii_recovers_lines_after_junk_lines(junks, chunk):
    data, expected = b"", []
    for k, junk in enumerate(junks):
        data += junk + b"\n" + line(k)
        expected.append(k)
    frames, st_ = parse(AsciiParser, data, chunks=chunk)
    assert [f.seq for f in frames] == expected
    assert _finite(frames)


# ------------------------------------------------------------------ session id (issue 14)
def test_session_forms_round_trip_and_first_forms_stay_valid():
    f = forces(3)
    f32 = np.array(f, dtype=np.float32).astype(np.float64)
    for sid in (None, 1, 2**32 - 1):
        st_ = InputStats()
        d = encode_datagram(7, 7000, f, sid)
        assert len(d) == (48 if sid is None else 52)
        fr = decode_datagram(d, st_)
        assert (fr.seq, fr.t_us, fr.session) == (7, 7000, sid) and np.array_equal(fr.forces, f32)
        b = encode_binary(7, 7000, f, session=sid)
        assert len(b) == (47 if sid is None else 51)
        (fr,) = BinaryParser(st_).feed(b)
        assert (fr.seq, fr.t_us, fr.session) == (7, 7000, sid) and np.array_equal(fr.forces, f32)
        a = encode_ascii(7, 7000, f, session=sid)
        (fr,) = AsciiParser(st_, sync_on_start=False).feed(a)
        assert (fr.seq, fr.t_us, fr.session) == (7, 7000, sid)
        assert st_.rejected == 0
    # a v2 datagram with a bad CRC is still bad_crc; an underscore in ASCII is garbage
    st_ = InputStats()
    d = bytearray(encode_datagram(7, 7000, f, 5))
    d[14] ^= 1
    assert decode_datagram(bytes(d), st_) is None and st_.reasons == {"bad_crc": 1}
    assert AsciiParser(st_, sync_on_start=False).feed(b"1,1000,5_6,5.6,5.6,5.6,5.6,5.6,0,0\n") == []
    assert st_.reasons["garbage"] == 1
