"""open_input by URI, the replay source, resampling, clear errors for unusable URIs."""

import sys

import numpy as np
import pytest

from footteleop.errors import FootTeleopError, InputError
from footteleop.input import open_input
from footteleop.input.replay import ReplaySource, resample
from footteleop.input.serial_source import SerialSource
from footteleop.input.udp import UdpSource
from footteleop.recording import Recording, write_recording


def synthetic_recording(path, n=50, fs=50.0):
    """A small synthetic recording (labelled synthetic) with distinct values per sample."""
    t = np.arange(n) / fs
    f = 5.6 + np.outer(np.sin(2 * np.pi * t), np.arange(1, 9))
    f[:, 6:] -= 5.6
    write_recording(path, Recording(t, f, None, None, None,
                                    meta={"synthetic": "true", "model": "sine", "seed": 0}))
    return t, f


def test_uri_dispatch():
    assert isinstance(open_input("udp://127.0.0.1:0"), UdpSource)
    s = open_input("serial:///dev/ttyUSB0?baud=115200&format=binary")
    assert isinstance(s, SerialSource) and (s.port, s.baud, s.format) == ("/dev/ttyUSB0", 115200, "binary")
    with pytest.raises(InputError, match="no host"):             # strict: udp://HOST:PORT
        open_input("udp://:9999")
    assert open_input("serial:///dev/ttyX", format="binary").format == "binary"   # kwargs override


@pytest.mark.parametrize("uri", ["tcp://x", "replay:", "serial://", "serial:///dev/x?format=hex",
                                 "serial:///dev/x?baud=fast", "replay:/nonexistent.csv",
                                 "sim:bob", "sim:?seed=x", "sim:?colour=red", "lsl://"])
def test_bad_uris_raise_named_errors(uri):
    with pytest.raises(FootTeleopError):   # InputError, or RecordingError for a missing file
        open_input(uri)


def test_serial_missing_port_is_clear():
    with pytest.raises(InputError, match="cannot open serial port"):
        open_input("serial:///dev/does-not-exist").connect()


def test_lsl_without_pylsl(monkeypatch):
    monkeypatch.setitem(sys.modules, "pylsl", None)
    with pytest.raises(InputError, match="pip install"):
        open_input("lsl://foot").connect()


def test_replay_fast_gives_every_sample(tmp_path):
    t, f = synthetic_recording(tmp_path / "r.csv")
    with open_input(f"replay:{tmp_path / 'r.csv'}?rate=fast") as src:
        got = list(src)
        assert src.exhausted and src.read(0) is None
    assert [s.seq for s in got] == list(range(len(t)))
    np.testing.assert_allclose([s.t_device for s in got], t)
    np.testing.assert_allclose(np.array([s.forces for s in got]), f, atol=1e-4)
    assert src.stats.received == len(t)


def test_replay_realtime_waits_for_due_samples(tmp_path):
    synthetic_recording(tmp_path / "r.csv")
    with open_input(f"replay:{tmp_path / 'r.csv'}") as src:
        assert src.read(0.5).seq == 0
        assert src.read(0.0) is None          # the next one is due 20 ms later
        assert src.read(0.5).seq == 1
        assert src.read(0.5).t_host > 0


def test_replay_loop_and_resample(tmp_path):
    t, f = synthetic_recording(tmp_path / "r.csv", n=5)
    src = open_input(f"replay:{tmp_path / 'r.csv'}?rate=fast&loop=1&resample=100")
    with src:
        got = [src.read(0) for _ in range(20)]
    assert [s.seq for s in got] == list(range(20))
    assert len(src.t) == 9                                  # 0.08 s at 100 Hz: 9 points
    np.testing.assert_allclose(got[9].forces, got[0].forces)  # second lap starts over
    assert got[9].t_device == pytest.approx(0.09)           # device time keeps running


def test_resample_is_linear_interpolation():
    t = np.array([0.0, 0.02, 0.04])
    f = np.column_stack([np.array([0.0, 1.0, 3.0])] * 8)
    tn, fn = resample(t, f, 100.0)
    np.testing.assert_allclose(tn, [0, 0.01, 0.02, 0.03, 0.04])
    np.testing.assert_allclose(fn[:, 3], [0, 0.5, 1, 2, 3])


def test_replay_rejects_bad_rate():
    with pytest.raises(InputError):
        ReplaySource("replay:x", np.arange(3.0), np.zeros((3, 8)), rate="slow")


def test_sim_streams_a_virtual_subject():
    with open_input("sim:subject09?rate=fast") as src:
        got = [src.read(0) for _ in range(100)]
    assert src.meta["synthetic"] == "true" and src.meta["subject"] == "subject09"
    assert [s.seq for s in got] == list(range(100))
    np.testing.assert_allclose(np.diff([s.t_device for s in got]), 1 / 50)   # the paper's 50 Hz
    f = np.array([s.forces for s in got])
    assert np.all(np.isfinite(f)) and 4 < np.median(f[:, :6]) < 7           # ~5.6 N pretension


def test_udp_source_counts_bad_datagrams_over_a_real_socket():
    import socket

    from footteleop.input import encode_datagram

    f = np.full(8, 5.6)
    with open_input("udp://127.0.0.1:0") as src, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for d in [encode_datagram(0, 0, f), b"junk", encode_datagram(1, 1000, f),
                  encode_datagram(1, 1000, f), encode_datagram(3, 3000, f),
                  encode_datagram(2, 2000, f), encode_datagram(4, 4000, f)[:-1] + b"\x00",
                  encode_datagram(5, 5000, f)]:
            tx.sendto(d, src.address)
        got = []
        while (s := src.read(0.2)) is not None:
            got.append(s.seq)
    assert got == [0, 1, 3, 5]
    st = src.stats
    assert st.reasons == {"bad_length": 1, "duplicated": 1, "reordered": 1, "bad_crc": 1}
    assert st.lost == 2 and st.received == 4          # 2 late, 4 corrupt


def test_serial_source_resyncs_on_garbage_over_a_pty():
    import os
    import tty

    from footteleop.input import encode_binary

    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        f = np.full(8, 5.6)
        with open_input(f"serial://{os.ttyname(slave)}?format=binary") as src:
            os.write(master, encode_binary(0, 0, f) + b"\xa5\x5a\xff noise" + encode_binary(1, 1000, f)[:30]
                     + encode_binary(2, 2000, f) + encode_binary(3, 3000, f))
            got = []
            while (s := src.read(0.2)) is not None:
                got.append(s.seq)
    finally:
        os.close(master)
        os.close(slave)
    assert got == [0, 2, 3]
    assert src.stats.lost == 1 and src.stats.reasons["truncated"] == 1
    assert src.stats.reasons["bad_length"] == 1
