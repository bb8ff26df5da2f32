"""``footteleop teleop`` as a subprocess: emulator over loopback UDP, report, --record, kill -9.

Synthetic forces. The in-process Emulator plays the device; the CLI is the host.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from footteleop.device import FootInterface
from footteleop.input.emulator import Emulator
from footteleop.recording import read_recording

from test_live_helpers import free_udp_port, profile

X = 0.012


def start_teleop(port, tmp_path, *extra):
    cmd = [sys.executable, "-m", "footteleop", "teleop", "--input", f"udp://127.0.0.1:{port}",
           "--no-viewer", "--no-keys", "--auto-engage", "100",
           "--record", str(tmp_path / "rec.csv"), *extra]
    p = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    # wait until the socket is bound (the banner is printed after open)
    end = time.monotonic() + 300            # generous: a loaded host starts slowly
    lines = []
    while time.monotonic() < end:
        line = p.stderr.readline()
        lines.append(line)
        if "arm held until engaged" in line:
            return p, lines
        if not line and p.poll() is not None:
            break
    p.kill()
    pytest.fail("teleop did not start: " + "".join(lines))


@pytest.fixture(scope="module")
def forces():
    dev = FootInterface.default()
    return profile(dev, [(0.9, (0, 0, 0, 0)), (0.8, (X, 0, 0, 0)), (0.8, (X, 0, 0, 0))])


def test_cli_udp_report_and_recording(tmp_path, forces):
    t, F = forces
    port = free_udp_port()
    # the stream lasts 2.5 s; --duration leaves a loaded host time to drain it
    p, _ = start_teleop(port, tmp_path, "--duration", "8", "--report", str(tmp_path / "r.json"))
    em = Emulator(t, F, f"udp://127.0.0.1:{port}", rate=1000.0)
    em.start()
    em.wait(10)
    em.stop()
    _, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    rep = json.loads((tmp_path / "r.json").read_text())
    print("\nCLI UDP report:", {k: rep[k] for k in ("input", "watchdog_trips", "latency_us")},
          rep["loop"])
    assert rep["input"]["received"] == em.sent == len(t)
    assert rep["input"]["lost"] == 0 and rep["input"]["rejected"] == 0
    assert rep["latency_us"]["p50"] > 0 and rep["latency_us"]["p99"] >= rep["latency_us"]["p50"]
    assert rep["watchdog_trips"] >= 1                      # the stream ended before --duration
    assert rep["mapping"]["method"] == "kinematic" and "theoretical" in rep["mapping"]["source"]
    assert rep["pipeline"]["cycles"] > 0
    rec = read_recording(tmp_path / "rec.csv")
    assert len(rec) == len(t)
    assert np.allclose(rec.forces, F, atol=1e-3)           # raw stream, 0.1 mN / float32


def test_cli_record_survives_kill_9(tmp_path, forces):
    t, F = forces
    t, F = np.arange(4000) / 1000.0, np.resize(F, (4000, 8))
    port = free_udp_port()
    p, _ = start_teleop(port, tmp_path)
    em = Emulator(t, F, f"udp://127.0.0.1:{port}", rate=1000.0)
    em.start()
    time.sleep(2.0)
    sent = em.sent
    os.kill(p.pid, signal.SIGKILL)
    p.wait(10)
    em.stop()
    rec = read_recording(tmp_path / "rec.csv")             # parses: no torn last row
    print(f"\nkill -9 after {sent} sent: {len(rec)} rows on disk")
    # all but the last moments (what the killed process had not yet read from its socket;
    # a loaded host lags more)
    assert sent - 1000 <= len(rec) <= em.sent and len(rec) > 0
    assert np.allclose(rec.forces, F[: len(rec)], atol=1e-3)


def test_cli_ctrl_c_writes_report(tmp_path, forces):
    t, F = forces
    port = free_udp_port()
    p, _ = start_teleop(port, tmp_path, "--report", str(tmp_path / "r.json"))
    em = Emulator(t, F, f"udp://127.0.0.1:{port}", rate=1000.0)
    em.start()
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    em.stop()
    assert p.returncode == 130, err                     # one convention: interrupted -> 130
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["loop"]["ended"] == "interrupted"
    assert rep["recording"]["samples"] == len(read_recording(tmp_path / "rec.csv"))
