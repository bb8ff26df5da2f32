"""``replay:`` of XDF files as LSL's LabRecorder writes them (pyxdf); tests/xdf_writer.py makes them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from footteleop.cli import main
from footteleop.errors import FootTeleopError, RecordingError
from footteleop.input import open_input
from footteleop.input.replay import load_forces
from footteleop.input.xdf import load_xdf_forces
from xdf_writer import write_xdf

pytest.importorskip("pyxdf")


@pytest.fixture(scope="module")
def seg():
    t, F = load_forces("subject09.csv")
    return t[:400], F[:400]


def _write(path, seg, extra=(), name="foot", typ="Force", offset=5000.0):
    t, F = seg
    write_xdf(path, [*extra, dict(name=name, type=typ, t=t + offset, values=F, srate=50)])
    return path


def test_xdf_force_stream_is_found_among_others(tmp_path, seg):
    markers = dict(name="markers", type="Markers", t=seg[0][::40] + 5000.0,
                   values=np.zeros((10, 1)), srate=0)
    eeg = dict(name="eeg", type="EEG", t=seg[0] + 5000.0, values=np.ones((400, 4)), srate=50)
    p = _write(tmp_path / "s.xdf", seg, extra=(markers, eeg))
    t, F, meta = load_xdf_forces(p)
    assert meta["stream"] == "foot" and len(t) == 400
    assert np.allclose(F, seg[1], atol=1e-5)             # float32 on disk
    assert np.allclose(np.diff(t), np.diff(seg[0]), atol=1e-9)


def test_replay_xdf_gives_every_sample_in_order(tmp_path, seg):
    p = _write(tmp_path / "s.xdf", seg)
    with open_input(f"replay:{p}?rate=fast") as src:
        got = list(src)
    assert len(got) == 400 and [s.seq for s in got] == list(range(400))
    assert np.allclose(np.array([s.forces for s in got]), seg[1], atol=1e-5)


def test_stream_by_name_and_errors(tmp_path, seg):
    other = dict(name="foot2", type="Force", t=seg[0] + 5000.0, values=seg[1], srate=50)
    p = _write(tmp_path / "two.xdf", seg, extra=(other,))
    with pytest.raises(RecordingError, match=r"2 streams .*\?stream=NAME"):
        open_input(f"replay:{p}")
    assert open_input(f"replay:{p}?stream=foot2").t.size == 400
    with pytest.raises(RecordingError, match="no stream named 'nope'"):
        open_input(f"replay:{p}?stream=nope")
    bad = tmp_path / "bad.xdf"
    bad.write_bytes(b"XDF:garbage")
    with pytest.raises(FootTeleopError):
        open_input(f"replay:{bad}")
    with pytest.raises(FootTeleopError, match="unknown option 'stream'"):
        open_input("replay:subject09.csv?stream=foot")   # CSV has no streams


def test_teleop_cli_replays_an_xdf(tmp_path, seg, capsys):
    p = _write(tmp_path / "s.xdf", seg)
    rc = main(["teleop", "--input", f"replay:{p}", "--no-viewer", "--no-keys", "--auto-engage",
               "--report", str(tmp_path / "r.json")])
    assert rc == 0
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["input"]["received"] == 400 and rep["loop"]["ended"] == "stream_end"
    assert rep["mapping"]["method"] == "kinematic"       # no protocol labels in an XDF file
