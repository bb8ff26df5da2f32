"""A device in its own process for the live-loop tests (run by test_live_helpers, not by pytest).

Why a process: a device thread inside the test process stops whenever that process does (a
full garbage collection of a test session's heap takes 0.1-0.8 s on a slow 2-core VM), and a
device that stops sending is a real gap in its own clock, which the loop's watchdog must trip
on. A real device, like the product's ``footteleop emulate``, runs elsewhere: so does this one.

    python live_child.py raw FRAMES.npz PORT           # crafted datagrams at given offsets
    python live_child.py emulator FORCES.npz KWARGS    # footteleop's Emulator(t, F, **kwargs)

``raw``: FRAMES.npz holds ``offsets`` (s from the start), ``lengths`` and ``blob`` (the
datagrams concatenated) and ``marks`` (frame indices whose send time to record). Sends them to
127.0.0.1:PORT at absolute deadlines, then prints one JSON line {"sent", "marks": {k: t}}.
``emulator``: prints {"epoch", "path", "clock0_us"} once it is sending, then answers stdin
lines: ``stat`` -> {"sent", "dropped", "slips"}; ``stop`` (or EOF) -> stops, prints the same
with "error", exits. Times are ``time.perf_counter()`` (CLOCK_MONOTONIC: one clock for every
process on the machine).
"""

from __future__ import annotations

import gc
import json
import socket
import sys
import time

import numpy as np


def _say(obj) -> None:
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def run_raw(path: str, port: int) -> None:
    z = np.load(path)
    offsets, lengths, blob = z["offsets"], z["lengths"], z["blob"].tobytes()
    marks = {int(k): None for k in z["marks"]}
    frames, pos = [], 0
    for n in lengths.tolist():
        frames.append(blob[pos:pos + n])
        pos += n
    offsets = offsets.tolist()
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gc.disable()                      # nothing here makes cycles; no pause mid-stream
    perf = time.perf_counter
    t0 = perf()
    for k, fr in enumerate(frames):
        remaining = t0 + offsets[k] - perf()
        if remaining > 0:                 # no spin: the loop under test needs the CPU more
            time.sleep(remaining)
        if k in marks:
            marks[k] = perf()
        s.sendto(fr, ("127.0.0.1", port))
    s.close()
    _say({"sent": len(frames), "marks": marks})


def run_emulator(path: str, kwargs: str) -> None:
    from footteleop.input.emulator import Emulator

    z = np.load(path)
    em = Emulator(z["t"], z["forces"], **json.loads(kwargs))
    em.start()
    while em.epoch is None and em.running():
        time.sleep(1e-3)
    _say({"epoch": em.epoch, "path": em.path, "clock0_us": em.clock0_us})

    def stats(**extra):
        return {"sent": em.sent, "dropped": em.dropped, "slips": em.slips, **extra}

    for line in sys.stdin:
        cmd = line.strip()
        if cmd == "stat":
            _say(stats())
        elif cmd == "stop":
            break
    err = None
    try:
        em.stop()
    except Exception as exc:  # noqa: BLE001 - reported to the test, which fails on it
        err = f"{type(exc).__name__}: {exc}"
    _say(stats(error=err))


if __name__ == "__main__":
    mode = sys.argv[1]
    if mode == "raw":
        run_raw(sys.argv[2], int(sys.argv[3]))
    elif mode == "emulator":
        run_emulator(sys.argv[2], sys.argv[3])
    else:
        sys.exit(f"live_child.py: unknown mode {mode!r} (raw | emulator)")
