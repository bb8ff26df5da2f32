"""Shared helpers for the live-loop tests: force profiles, a hand-rolled UDP device, loop runner.

All forces are synthetic (the device model's readings at given poses).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from footteleop.input.wire import encode_datagram


def profile(dev, segments, rate=1000.0):
    """(t, forces) at ``rate``: ``segments`` = [(seconds, (x, y, phi, theta)), ...]; each pose is
    reached by a linear ramp of the forces over the segment's first half, then held."""
    F = []
    cur = np.asarray(dev.forces_from_pose(0.0, 0.0, 0.0, 0.0), float)
    for dur, pose in segments:
        tgt = np.asarray(dev.forces_from_pose(*pose), float)
        n = int(round(dur * rate))
        ramp = max(1, n // 2)
        a = np.minimum(np.arange(1, n + 1) / ramp, 1.0)[:, None]
        F.append(cur + a * (tgt - cur))
        cur = tgt
    F = np.vstack(F)
    return np.arange(len(F)) / rate, F


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Trace:
    """on_cycle callback: per cycle (t_host, joint command out q_cmd, reason, engaged, fresh
    sample?, RCM target r_target)."""

    def __init__(self):
        self.rows = []

    def __call__(self, loop, out, sample):
        self.rows.append((time.perf_counter(), loop.q_cmd.copy(), out.reason, loop.engaged,
                          sample is not None, out.r_target.copy()))

    def q(self):
        return np.array([r[1] for r in self.rows])

    def t(self):
        return np.array([r[0] for r in self.rows])

    def r_target(self):
        return np.array([r[5] for r in self.rows])

    def reasons(self):
        return np.array([r[2] for r in self.rows], dtype=object)

    def engaged(self):
        return np.array([r[3] for r in self.rows], dtype=bool)


_CHILD = Path(__file__).with_name("live_child.py")
_CHILDREN: list = []                          # device processes, killed after each test


def _child_env() -> dict:
    """The child imports the footteleop this test imports (a worktree's, not the install's)."""
    import footteleop

    env = dict(os.environ)
    root = str(Path(footteleop.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


class RawUdpDevice:
    """Sends ``frames`` (a list of bytes, or of (t_offset s, bytes)) to 127.0.0.1:port, plain
    ones ``rate`` per second (absolute deadlines), from its own process (live_child.py: a
    device that pauses whenever the test process does would be a real stream gap). ``marks``
    records perf_counter at chosen frame indices (available after :meth:`join`)."""

    def __init__(self, port, frames, rate=1000.0, marks=()):
        self.port = int(port)
        offs, data = [], []
        for k, fr in enumerate(frames):
            dt, fr = fr if isinstance(fr, tuple) else (k / rate, fr)
            offs.append(dt)
            data.append(bytes(fr))
        self._tmp = tempfile.NamedTemporaryFile(suffix=".npz", delete=False)
        self._tmp.close()
        np.savez(self._tmp.name, offsets=np.asarray(offs, float),
                 lengths=np.array([len(d) for d in data], np.int64),
                 blob=np.frombuffer(b"".join(data), np.uint8),
                 marks=np.asarray(list(marks), np.int64))
        self.marks = {int(k): None for k in marks}
        self.proc = None

    def start(self):
        self.proc = subprocess.Popen([sys.executable, str(_CHILD), "raw", self._tmp.name,
                                      str(self.port)], stdout=subprocess.PIPE, text=True,
                                     env=_child_env())
        _CHILDREN.append(self.proc)
        return self

    def join(self, timeout=None):
        try:
            out, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        finally:
            os.unlink(self._tmp.name)
        assert self.proc.returncode == 0, f"live_child.py raw exited {self.proc.returncode}"
        res = json.loads(out.strip().splitlines()[-1])
        self.marks = {int(k): v for k, v in res["marks"].items()}


class ProcEmulator:
    """footteleop's :class:`~footteleop.input.emulator.Emulator` in its own process (see
    live_child.py), with the attributes the live tests use: ``start()`` (returns self, once it
    sends), ``stop()``, ``sent``, ``dropped``, ``path`` (a pty's), ``send_time(t_device)``."""

    def __init__(self, t, forces, to, **kwargs):
        self._tmp = tempfile.NamedTemporaryFile(suffix=".npz", delete=False)
        self._tmp.close()
        np.savez(self._tmp.name, t=np.asarray(t, float), forces=np.asarray(forces, float))
        self._args = [sys.executable, str(_CHILD), "emulator", self._tmp.name,
                      json.dumps(dict(kwargs, to=to))]
        self.proc = None
        self.epoch = self.path = None
        self.clock0_us = int(kwargs.get("clock0_us", 0))
        self._final = None

    def start(self):
        self.proc = subprocess.Popen(self._args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, env=_child_env())
        _CHILDREN.append(self.proc)
        first = self.proc.stdout.readline()
        assert first, f"live_child.py emulator died at start (exit {self.proc.wait()})"
        hello = json.loads(first)
        self.epoch, self.path = hello["epoch"], hello["path"]
        return self

    def _ask(self, cmd):
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def stats(self) -> dict:
        if self._final is not None:
            return self._final
        if self.proc is None:
            return {"sent": 0, "dropped": 0, "slips": 0}
        return self._ask("stat")

    @property
    def sent(self) -> int:
        return self.stats()["sent"]

    @property
    def dropped(self) -> int:
        return self.stats()["dropped"]

    def send_time(self, t_device: float) -> float:
        return self.epoch + t_device - self.clock0_us * 1e-6

    def stop(self) -> None:
        if self._final is not None or self.proc is None:
            return
        self._final = self._ask("stop")
        self.proc.stdin.close()
        self.proc.wait(60)
        self.proc.stdout.close()
        os.unlink(self._tmp.name)
        assert self._final.get("error") is None, f"emulator failed: {self._final['error']}"


def datagrams(F, seq0=0, rate=1000.0):
    return [encode_datagram(seq0 + k, int(k * 1e6 / rate), f) for k, f in enumerate(F)]


#: loops started by run_in_thread and not yet stopped (stop_leftover_loops ends them)
_RUNNING: list = []


def run_in_thread(loop, duration):
    box = {}
    th = threading.Thread(target=lambda: box.setdefault("report", loop.run(duration)),
                          daemon=True)
    th.start()
    _RUNNING.append((loop, th))
    return th, box


def stop_leftover_loops(timeout: float = 30.0) -> int:
    """Stop every loop a test left running (an assertion that failed before ``loop.stop()``):
    otherwise its thread reads a closed source at 1 kHz for the rest of its duration, holds the
    GIL and starves the next tests (one failure then cascades). Returns how many were running."""
    n = 0
    while _RUNNING:
        loop, th = _RUNNING.pop()
        if th.is_alive():
            n += 1
            loop.stop()
            th.join(timeout)
    return n


@pytest.fixture(autouse=True)
def no_loop_outlives_its_test():
    """Autouse in the modules that import it: a failed assertion must not leave a 1 kHz loop
    thread running into the next test."""
    yield
    stop_leftover_loops()
    while _CHILDREN:                         # device processes a failed test left running
        proc = _CHILDREN.pop()
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def wait_until(cond, timeout: float = 60.0, poll: float = 0.005) -> bool:
    """Wait for a condition (generously: the machine may be loaded) instead of a fixed sleep;
    returns whether it came true. Never a timed assertion: only the condition is checked."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(poll)
    return bool(cond())


def wait_settled(cond, count, timeout: float = 60.0, idle: float = 1.0) -> bool:
    """Wait until ``cond()`` or until ``count()`` has not changed for ``idle`` s (nothing more is
    coming), at most ``timeout`` s. Returns cond()."""
    deadline = time.monotonic() + timeout
    last, since = count(), time.monotonic()
    while time.monotonic() < deadline and not cond():
        time.sleep(0.01)
        n = count()
        if n != last:
            last, since = n, time.monotonic()
        elif time.monotonic() - since > idle:
            break
    return bool(cond())


def loop_state(loop, src=None, em=None) -> dict:
    """What a live test needs to say when the arm did not move: the loop's clutch and tare, the
    pipeline's hold, refusal, watchdog and guard state, the input's counters (diagnostics only)."""
    p = loop.pipeline
    out = loop.out
    cl = p.command.clutch
    st = {"cycles": loop.cycles, "n_samples": loop.n_samples, "tared": loop.tared,
          "f0": None if loop.f0 is None else np.round(loop.f0, 3).tolist(),
          "engaged": loop.engaged, "engages": loop.engages,
          "engage_refusals": getattr(loop, "refusals", 0), "back_since": loop._back_since,
          "watchdog": {"tripped": loop.watchdog.tripped, "trips": loop.watchdog.trips},
          "pipeline_holds": dict(loop.pipeline_holds),
          "reason": None if out is None else out.reason,
          "hold": None if out is None else out.hold,
          "engage_refusal": p.engage_refusal(), "clutch_holds": dict(cl.holds),
          "guard_faults": dict(p.guard.faults), "brakes": p.holds.brakes,
          "braking": p.holds.braking, "monitor_tripped": p.holds.monitor.tripped,
          "r_target": None if out is None else np.round(out.r_target, 4).tolist(),
          "last_forces": None if loop._last_forces is None else
          np.round(loop._last_forces, 3).tolist(),
          "stale_skipped": loop.stale_skipped, "coalesced": loop.coalesced}
    if src is not None:
        st["input"] = src.stats.as_dict()
    if em is not None:
        st["emulator"] = {"sent": em.sent, "dropped": em.dropped}
    return st
