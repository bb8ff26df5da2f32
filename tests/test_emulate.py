"""End to end over real transports: the emulator into UDP, pty serial (ascii/binary), LSL.

Latency (t_host - send time) is measured and printed (run with -s), never asserted: timing
belongs to benchmarks. Loss over loopback is asserted to be zero.
"""

import os
import threading
import time

import numpy as np
import pytest

from footteleop.cli import main
from footteleop.input import Watchdog, open_input
from footteleop.input.emulator import Emulator
from footteleop.input.replay import resample
from footteleop.recording import Recording, write_recording

FS = 50.0


def synthetic(n=200):
    """Synthetic 50 Hz forces (4 s): pretension plus a slow push on each channel."""
    t = np.arange(n) / FS
    f = np.column_stack([5.6 + (i + 1) * np.sin(2 * np.pi * 0.5 * t) for i in range(8)])
    f[:, 6:] -= 5.6
    return t, f


def drain(src, em, until_idle=0.3):
    """Everything the emulator sends, until it has stopped and nothing came for until_idle s
    (a pause while it still runs is a loaded host, not the end)."""
    got, lat = [], []
    while True:
        s = src.read(until_idle)
        if s is None and em.running():
            continue
        if s is None:
            return got, np.array(lat) * 1e6
        got.append(s)
        lat.append(s.t_host - em.send_time(s.t_device))


def report(name, lat, stats, em):
    print(f"\n{name}: n={lat.size} latency median {np.median(lat):.0f} us, "
          f"p99 {np.percentile(lat, 99):.0f} us, max {lat.max():.0f} us; "
          f"sent {em.sent} dropped {em.dropped} slips {em.slips}; {stats.as_dict()}")


def test_udp_1khz_no_loss_with_wraparound():
    t, f = synthetic()
    with open_input("udp://127.0.0.1:0") as src:
        port = src.address[1]
        # counters start just below 2**32: both wrap during the run
        em = Emulator(t, f, f"udp://127.0.0.1:{port}", rate=1000, duration=2.0,
                      seq0=2**32 - 700, clock0_us=2**32 - 500_000)
        with em:
            got, lat = drain(src, em)
    report("udp 1 kHz", lat, src.stats, em)
    assert em.sent == 2000 and len(got) == 2000
    assert src.stats.lost == 0 and src.stats.rejected == 0
    assert [s.seq for s in got] == list(range(2**32 - 700, 2**32 + 1300))
    assert np.all(np.diff([s.t_device for s in got]) > 0)
    _, ref = resample(t, f, 1000)
    np.testing.assert_allclose(np.array([s.forces for s in got]), ref[:2000], atol=1e-5)


@pytest.mark.parametrize("fmt", ["ascii", "binary"])
def test_pty_serial_1khz(fmt):
    t, f = synthetic()
    em = Emulator(t, f, "pty", rate=1000, duration=1.5, format=fmt).start()
    try:
        with open_input(f"serial://{em.path}?format={fmt}") as src:
            got, lat = drain(src, em)
    finally:
        em.stop()
    lat = lat[20:]                       # the first frames waited in the pty before open
    report(f"pty {fmt} 1 kHz", lat, src.stats, em)
    # frames sent before the port was opened are gone (a pty keeps only a small buffer; on a
    # loaded host opening took 51 ms in CI): from the first frame read on, nothing may be lost
    seqs = [s.seq for s in got]
    assert src.stats.lost == 0 and seqs[0] < 500
    assert set(src.stats.reasons) <= {"truncated"}      # only the partial line/frame at open
    assert seqs == list(range(seqs[0], 1500))
    _, ref = resample(t, f, 1000)
    np.testing.assert_allclose(np.array([s.forces for s in got]), ref[seqs], atol=1e-4)


def test_watchdog_over_a_stream_that_stops_and_restarts():
    t, f = synthetic()
    wd = Watchdog(timeout=0.050)
    with open_input("udp://127.0.0.1:0") as src:
        to = f"udp://127.0.0.1:{src.address[1]}"

        def pump(until, timeout=60.0):
            """Feed the watchdog until ``until()`` (generous timeout: a loaded host)."""
            end = time.perf_counter() + timeout
            while time.perf_counter() < end:
                s = src.read(0.005)
                if s is not None:
                    wd.feed(s.t_host)
                wd.check()
                if until():
                    return True
            return False

        with Emulator(t, f, to, rate=1000, duration=0.3) as em:
            assert pump(lambda: wd.ready_to_reengage)
            assert wd.reengage() and not wd.tripped
            assert pump(lambda: not em.running() and wd.tripped)   # the stream ends at 0.3 s
        # (a host stall of > 50 ms may add a trip during the stream)
        assert wd.tripped and wd.trips >= 1 and not wd.ready_to_reengage
        with Emulator(t, f, to, rate=1000, duration=0.5):   # a restarted device (seq from 0)
            assert pump(lambda: wd.ready_to_reengage)
            assert wd.tripped                                 # stream back, hold kept
            assert wd.reengage() and not wd.tripped
        assert src.stats.restarts == 1 and src.stats.lost == 0


def test_serial_reopens_after_replug(tmp_path):
    t, f = synthetic()
    link = tmp_path / "ttyFOOT"
    em = Emulator(t, f, "pty", rate=1000, duration=None, loop=True, link=link).start()
    with open_input(f"serial://{link}?format=binary") as src:
        first = [src.read(0.5) for _ in range(100)]
        assert all(s is not None for s in first)
        em.stop()                                     # unplugged: the pty disappears
        while src.read(0.1) is not None:             # frames still buffered drain first
            pass
        assert not src.port_open
        em2 = Emulator(t, f, "pty", rate=1000, duration=None, loop=True, link=link).start()
        try:
            assert os.readlink(link) == em2.path        # same path, maybe a new pts number
            s = src.read(3.0)                         # reopened by the retry loop inside read
            more = [src.read(0.5) for _ in range(100)]
        finally:
            em2.stop()
    assert s is not None and all(m is not None for m in more)
    assert src.stats.reconnects == 1 and src.stats.restarts == 0   # tracking reset on reopen
    assert src.stats.lost == 0


def test_cli_emulate_udp(tmp_path, capsys):
    t, f = synthetic(50)
    csv = tmp_path / "synthetic.csv"
    write_recording(csv, Recording(t, f, None, None, None, meta={"synthetic": "true"}))
    with open_input("udp://127.0.0.1:0") as src:
        rc = []
        th = threading.Thread(target=lambda: rc.append(main(
            ["emulate", "--replay", str(csv), "--to", f"udp://127.0.0.1:{src.address[1]}",
             "--rate", "500", "--duration", "0.4"])))
        th.start()
        got = []
        while (s := src.read(1.0)) is not None:
            got.append(s)
        th.join()
    assert rc == [0] and len(got) == 200 and src.stats.lost == 0
    assert "sent 200" in capsys.readouterr().err


def test_cli_emulate_errors(capsys):
    assert main(["emulate", "--replay", "nope.csv", "--to", "pty"]) == 2
    assert main(["emulate", "--sim", "nobody", "--to", "pty"]) == 2
    assert main(["emulate", "--replay", "x.csv", "--to", "tcp://127.0.0.1:1"]) == 2
    assert main(["emulate", "--sim", "--to", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err
    assert "recording not found" in err and "unknown subject" in err and "--to" in err


def test_lsl_end_to_end():
    pylsl = pytest.importorskip("pylsl")
    t = np.arange(1000) / FS                          # 20 s ramp: every sample is distinct
    f = 5.6 + np.outer(t, np.arange(1, 9))
    name = f"footteleop-test-{os.getpid()}"
    em = Emulator(t, f, f"lsl://{name}", rate=1000, duration=None, loop=True).start()
    try:
        with open_input(f"lsl://{name}", resolve_timeout=5.0) as src:
            got = [src.read(2.0) for _ in range(1000)]
    finally:
        em.stop()
    assert all(s is not None for s in got)
    lat = np.array([s.t_host - s.t_device for s in got[500:]]) * 1e6   # steady state
    report("lsl 1 kHz", lat, src.stats, em)
    _, ref = resample(t, f, 1000)
    # each received sample equals one of the emulator's, in order
    idx = [int(np.argmin(np.abs(ref - s.forces).sum(1))) for s in got]
    assert np.all(np.diff(idx) == 1)                  # in order, none lost
