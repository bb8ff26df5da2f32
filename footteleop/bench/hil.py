"""``hil_udp_us``: device emulator -> loopback UDP -> Pipeline -> joint command, at 1 kHz."""

from __future__ import annotations

import time

import numpy as np

from .inputs import DT, _keep_engaged, make_pipeline
from .stats import summarize


def _emulate(conn, t, F, port: int, rate: float, duration: float) -> None:
    """Child process: run footteleop.input's Emulator to 127.0.0.1:port, report its epoch."""
    from footteleop.input.emulator import Emulator

    emu = Emulator(t, F, f"udp://127.0.0.1:{port}", rate=rate, duration=duration, loop=True)
    emu.start()
    while emu.epoch is None and emu.running():
        time.sleep(1e-4)
    conn.send(emu.epoch)
    emu.wait()
    sent, slips = emu.sent, emu.slips
    emu.stop()
    conn.send((sent, slips))


def bench_udp(n: int, warmup: int = 500) -> dict:
    """``hil_udp_us``: footteleop.input's Emulator, in its own process (as a device would be),
    sends subject01's forces resampled to 1 kHz as binary datagrams to a UdpSource on 127.0.0.1;
    the receiving loop blocks on each datagram and runs Pipeline.command_step on it (its
    ``account`` after the command, as the live loop). Latency = joint command out minus the emulator's send time of that sample (its epoch + device clock; both
    processes read the same CLOCK_MONOTONIC through perf_counter, Linux).

    The emulator runs in a separate process because in a thread its 0.5 ms spin-wait holds the
    GIL against the receiving loop, which then measures GIL hand-over, not the pipeline.
    Lost datagrams are counted, not timed.

    The receiver treats a backlog as the live loop does (teleop/loop.py, "latest value wins"):
    datagrams already waiting behind the one just read are drained and only the newest is
    stepped and timed; the others are counted as ``superseded``. Stepping every datagram would
    time a queue: on a host where one step costs more than the 1 ms period the backlog, and
    with it the "latency", grows without bound (482 ms median seen on a slow VM).
    """
    import multiprocessing as mp

    from footteleop.input.udp import UdpSource

    pipe, rec, label = make_pipeline(1.0 / DT)
    src = UdpSource("udp://127.0.0.1:0", port=0)
    src.connect()
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    t = np.asarray(rec.t, float)
    keep = t <= t[0] + (n + warmup) * DT + 1.0
    proc = ctx.Process(target=_emulate, daemon=True,
                       args=(child, t[keep], np.asarray(rec.forces, float)[keep], src.address[1],
                             1.0 / DT, (n + warmup) * DT))
    lat = np.empty(n, dtype=np.float64)
    wire = np.empty(n, dtype=np.float64)
    timed = 0
    try:
        proc.start()
        if not parent.poll(30.0):
            raise RuntimeError("the emulator process did not start within 30 s")
        epoch = parent.recv()
        perf = time.perf_counter
        from footteleop.teleop.realtime import enter_realtime, leave_realtime

        rt = enter_realtime()              # as the paced rows: gc frozen, pinned, SCHED_FIFO
        try:
            timed, superseded = _receive(src, pipe, n, warmup, epoch, lat, wire, perf)
        finally:
            granted = {k: v for k, v in rt.items() if not k.startswith("_")}
            leave_realtime(rt)
        sent, slips = parent.recv() if parent.poll(5.0) else (None, None)
        stats = src.stats.as_dict()
    finally:
        src.disconnect()
        proc.join(5.0)
        if proc.is_alive():
            proc.terminate()      # our own child, by handle
            proc.join()
    if timed == 0:
        raise RuntimeError("no datagram arrived on the loopback socket")
    return {**summarize(lat[:timed], scale=1e6).as_dict(), "input": label,
            "send_to_receive_us": summarize(wire[:timed], scale=1e6).as_dict(),
            "emulator_hz": 1.0 / DT, "sent": sent, "received": stats["received"],
            "lost": stats["lost"], "rejected": stats["rejected"], "emulator_slips": slips,
            "superseded": superseded,
            "superseded_fraction": superseded / max(1, stats["received"]),
            "emulator": "separate process", "realtime": granted}


def _receive(src, pipe, n, warmup, epoch, lat, wire, perf) -> tuple[int, int]:
    """The receiving loop: block on a datagram, drain what waits behind it (newest wins), step
    the pipeline on the newest, time it. The first ``warmup`` datagrams (stepped or superseded)
    are not timed, the emulator sends ``n + warmup``. Returns (timed steps, superseded
    datagrams after the warm-up)."""
    seen = timed = superseded = 0
    while seen < n + warmup:
        s = src.read(timeout=0.5)
        if s is None:
            break                                       # the emulator stopped (or stalled)
        seen += 1
        while seen < n + warmup and (nxt := src.read(timeout=0.0)) is not None:
            s = nxt
            superseded += seen >= warmup
            seen += 1
        o = pipe.command_step(s.forces, (seen - 1) * DT)   # the newest sample's time
        t_out = perf()                                   # the joint command is out
        pipe.account()
        _keep_engaged(pipe, o)
        if seen > warmup:
            lat[timed] = t_out - (epoch + s.t_device)
            wire[timed] = s.t_host - (epoch + s.t_device)
            timed += 1
    return timed, superseded


# --------------------------------------------------------------------------- the run
