import json
import socket
import time

import numpy as np
import pytest

from footteleop.errors import InputError
from footteleop.hands import CsvHands, ScriptedHands, open_hands


def test_scripted_starts_at_home_and_is_continuous():
    h = ScriptedHands()
    p0 = h.poses(0.0)
    assert all(np.allclose(v, 0) for v in p0.values())
    ts = np.arange(0, 8, 1e-3)
    r = np.array([h.poses(t)["right"] for t in ts])
    assert np.max(np.abs(np.diff(r, axis=0))) < 1e-3  # no jumps at 1 kHz
    assert np.ptp(r[:, 0]) > 0.05  # it actually moves
    left = np.array([h.poses(t)["left"] for t in ts[4000:]])
    assert not np.allclose(left, r[4000:])  # the hands are out of phase


def test_csv_source_and_bad_files(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("t,arm,pan,tilt,insertion,roll\n0,left,0.1,0,0,0\n1,left,0.2,0,0,0\n")
    h = CsvHands(p)
    assert h.poses(0.5)["left"][0] == pytest.approx(0.1)
    assert h.poses(1.5)["left"][0] == pytest.approx(0.2)
    assert np.allclose(h.poses(0.5)["right"], 0)
    for text, fault in [
        ("t,arm,pan\n", "missing column"),
        ("t,arm,pan,tilt,insertion,roll\n0,middle,0,0,0,0\n", "unknown arm"),
        ("t,arm,pan,tilt,insertion,roll\n0,left,nan,0,0,0\n", "NaN"),
        ("t,arm,pan,tilt,insertion,roll\n1,left,0,0,0,0\n0,left,0,0,0,0\n", "not increasing"),
    ]:
        p.write_text(text)
        with pytest.raises(InputError, match=fault):
            CsvHands(p)
    with pytest.raises(InputError, match="not found"):
        CsvHands(tmp_path / "absent.csv")


def test_udp_source_binds_loopback_and_rejects_junk():
    h = open_hands("udp://127.0.0.1:0")
    try:
        assert h.address[0] == "127.0.0.1"
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.sendto(b"\xff\x00junk", h.address)
        s.sendto(json.dumps({"arm": "right", "r": [0.1, 0.2, 0.01, 0.3]}).encode(), h.address)
        s.sendto(json.dumps({"arm": "right", "r": [1, 2]}).encode(), h.address)
        s.close()
        deadline = time.time() + 2
        while h.received + h.rejected < 3 and time.time() < deadline:
            h.poses(0.0)
            time.sleep(0.01)
        assert np.allclose(h.poses(0.0)["right"], [0.1, 0.2, 0.01, 0.3])
        assert h.rejected == 2
    finally:
        h.close()


def test_unknown_spec():
    with pytest.raises(InputError, match="unknown hand source"):
        open_hands("joystick")
