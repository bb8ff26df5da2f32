"""Recording format v1: round trip, streaming = full reader, one-line errors for bad files."""

from __future__ import annotations

import numpy as np
import pytest

from footteleop.errors import RecordingError
from footteleop.recording import (
    COLUMNS,
    Recording,
    RecordingWriter,
    iter_recording,
    open_stream,
    read_recording,
    write_recording,
)


def _rec(n=120, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 50.0
    forces = np.round(5.6 + rng.normal(0, 1, (n, 8)), 4)
    block = np.array(["single1"] * (n // 2) + ["single2"] * (n - n // 2), dtype=object)
    target = np.array(["home" if i % 20 < 8 else "LTU" for i in range(n)], dtype=object)
    trial = np.where(target == "home", 0, 1 + (np.arange(n) // 20) % 3)
    meta = {"subject": "s7", "sample_rate_hz": "50.0", "synthetic": "true"}
    return Recording(t, forces, block, trial, target, meta)


def test_round_trip(tmp_path):
    rec = _rec()
    p = write_recording(tmp_path / "r.csv", rec)
    back = read_recording(p)
    np.testing.assert_allclose(back.t, rec.t, atol=1e-9)
    np.testing.assert_allclose(back.forces, rec.forces, atol=1e-9)
    assert list(back.block) == list(rec.block)
    assert list(back.target) == list(rec.target)
    assert list(back.trial) == list(rec.trial)
    assert back.subject == "s7" and back.synthetic and back.sample_rate_hz == 50.0
    assert back.meta["footteleop-recording"] == "1"
    assert back.blocks() == ["single1", "single2"]
    s1 = back.select(block="single1")
    assert len(s1) == 60 and set(s1.block) == {"single1"}
    # writing what was read gives the same bytes
    p2 = write_recording(tmp_path / "r2.csv", back)
    assert p.read_bytes() == p2.read_bytes()


def test_stream_equals_full_reader(tmp_path):
    p = write_recording(tmp_path / "r.csv", _rec(seed=3))
    full = read_recording(p)
    rows = list(iter_recording(p))
    assert len(rows) == len(full)
    for i, s in enumerate(rows):
        assert s.t == full.t[i]
        assert np.array_equal(s.forces, full.forces[i])
        assert (s.block, s.trial, s.target) == (full.block[i], full.trial[i], full.target[i])
    meta, it = open_stream(p)
    assert meta["subject"] == "s7" and sum(1 for _ in it) == len(full)


def test_live_recording_without_labels(tmp_path):
    p = tmp_path / "live.csv"
    p.write_text("t," + ",".join(f"f{i}" for i in range(1, 9)) + "\n"
                 "0.0,1,2,3,4,5,6,7,8\n0.02,1,2,3,4,5,6,7,8.5\n")
    rec = read_recording(p)
    assert len(rec) == 2 and not rec.labelled and rec.subject == "live"
    assert rec.sample_rate_hz == pytest.approx(50.0)


def test_writer_flushes_each_row_and_validates(tmp_path):
    p = tmp_path / "cap.csv"
    with RecordingWriter(p, {"subject": "live1", "sample_rate_hz": 50}) as w:
        w.write(0.0, np.full(8, 5.6))
        w.write(0.02, np.full(8, 5.7), target="F", block="single1", trial=1)
        # before close: what is on disk is readable (a crash would lose nothing)
        on_disk = read_recording(p)
        assert len(on_disk) == 2 and on_disk.target[1] == "F"
        with pytest.raises(RecordingError):
            w.write(0.01, np.full(8, 5.6))
        with pytest.raises(RecordingError):
            w.write(0.04, np.array([1, 2, 3, np.nan, 5, 6, 7, 8]))
    assert read_recording(p).subject == "live1"


HEADER = ",".join(COLUMNS)
GOOD = "0.00,1,2,3,4,5,6,7,8,single1,,home"


@pytest.mark.parametrize(
    "body, line, fault",
    [
        ("t,f1,f2,f3,f4,f5,f6,f7,block,trial,target\n0,1,2,3,4,5,6,7,single1,,home\n", 1, "f8"),
        (f"{HEADER}\n{GOOD}\n0.02,1,2,nan,4,5,6,7,8,single1,,home\n", 3, "finite"),
        (f"{HEADER}\n{GOOD}\n0.00,1,2,3,4,5,6,7,8,single1,,home\n", 3, "increasing"),
        (f"{HEADER}\n{GOOD}\n0.02,1,2,3,4,5,6,7,8,single1,1,XX\n", 3, "direction code"),
        (f"{HEADER}\n{GOOD}\n0.02,1,2,3,4,5,6,7,8,single9,1,F\n", 3, "block"),
        (f"{HEADER}\n{GOOD}\n0.02,1,2,3,4,5,6,7,8,single1,4,F\n", 3, "trial"),
        (f"{HEADER}\n{GOOD}\n0.02,1,2,abc,4,5,6,7,8,single1,1,F\n", 3, "not a number"),
        (f"{HEADER}\n{GOOD}\n0.02,1,2\n", 3, "fields"),
        (f"# subject: x\n{HEADER}\n", 2, "no samples"),
        ("# footteleop-recording: 2\n" + f"{HEADER}\n{GOOD}\n", None, "version"),
    ],
)
def test_bad_files_one_line(tmp_path, body, line, fault):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(RecordingError) as ei:
        read_recording(p)
    msg = str(ei.value)
    assert "\n" not in msg and str(p) in msg and fault in msg
    if line is not None:
        assert f"{p}:{line}:" in msg
    with pytest.raises(RecordingError):  # the streaming reader fails the same way
        list(iter_recording(p))


def test_binary_empty_absent(tmp_path):
    b = tmp_path / "junk.csv"
    b.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    e = tmp_path / "empty.csv"
    e.write_bytes(b"")
    for p, fault in ((b, "binary"), (e, "empty")):
        with pytest.raises(RecordingError, match=fault) as ei:
            read_recording(p)
        assert "\n" not in str(ei.value) and str(p) in str(ei.value)
    with pytest.raises(RecordingError, match="not found"):
        read_recording(tmp_path / "absent.csv")
    utf = tmp_path / "latin.csv"
    utf.write_bytes(HEADER.encode() + b"\n0,1,2,3,4,5,6,7,8,single1,,home\xe9\n")
    with pytest.raises(RecordingError, match=r"latin.csv:2: not UTF-8"):
        read_recording(utf)


def test_torn_last_row_of_a_cut_capture_is_dropped_not_fatal(tmp_path):
    """A capture cut mid-row (crash, power loss) keeps every complete row before the cut."""
    from footteleop.recording import RecordingWriter, read_recording

    p = tmp_path / "cut.csv"
    with RecordingWriter(p, {"subject": "s"}) as w:
        for k in range(5):
            w.write(0.02 * k, [5.6] * 6 + [0.0, 0.0])
    text = p.read_text()
    p.write_text(text + "0.100000,5.6000,5.6")  # the torn row: no newline, too few fields
    rec = read_recording(p)
    assert len(rec) == 5 and rec.meta["torn_last_row"] == "dropped"
    # the same damage in the middle of a file is still an error that names the line
    p.write_text(text.replace("0.040000", "0.04x", 1))
    import pytest

    from footteleop.errors import RecordingError

    with pytest.raises(RecordingError, match=r"cut\.csv:\d+"):
        read_recording(p)
