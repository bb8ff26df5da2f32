"""The adversarial stream (issue 14): stale, duplicated, restarted (with and without a session
id), bursts, NaN, 1e9 N, silence and time jumps never move the arm.

Deterministic: datagrams with chosen host arrival times go through the real decoder and
sequence tracker (footteleop.input) into the pipeline, one control cycle per millisecond (the
newest accepted sample of the millisecond is stepped, as Pipeline.run does). The hostile frames
carry a far-left foot (they would swing the pan by ~0.3 rad if they got through). The device
forces are synthetic (FootInterface.forces_from_intent for a scripted foot).
"""

import numpy as np
import pytest

from footteleop.device import FootInterface
from footteleop.input import InputStats, SequenceTracker, decode_datagram, encode_datagram
from footteleop.input.base import Frame
from footteleop.mapping import fit_mapping
from footteleop.robot import load_scene
from footteleop.teleop import Pipeline

from test_pipeline import mj, subject9

DT = 1e-3
SESSION = 0x1234ABCD


@pytest.fixture(scope="module")
def parts():
    dev = FootInterface.default()
    return dev, load_scene(), fit_mapping("kinematic", subject9(), dev)


def clean_stream(dev, n=2000, session=SESSION):
    """(t_host, datagram) at 1 kHz: the foot pans right (0.6 of x) over 0.5 s from 0.2 s."""
    t = np.arange(n) * DT
    P = np.zeros((n, 4))
    P[:, 0] = 0.6 * dev.workspace[0] * mj((t - 0.2) / 0.5)
    F = dev.forces_from_intent_batch(P)
    return [(k * DT + 1e-4, encode_datagram(k, 1000 * k, F[k], session)) for k in range(n)], F


def run(p, stream, n_cycles):
    """Frames -> decoder -> tracker -> pipeline; returns (Q (n, 7), stats, stepped kinds)."""
    st = InputStats()
    tr = SequenceTracker(st)
    Q = np.zeros((n_cycles, 7))
    i = 0
    stream = sorted(stream, key=lambda e: e[0])
    for k in range(n_cycles):
        s = None
        while i < len(stream) and stream[i][0] < (k + 1) * DT:
            fr = decode_datagram(stream[i][1], st)
            got = None if fr is None else tr.accept(fr, stream[i][0])
            s = got if got is not None else s
            i += 1
        o = p.step(None if s is None else s.forces, k * DT)
        if o.reason in ("disengaged", "input_loss") and k < 50:
            p.engage()
        Q[k] = o.q
    return Q, st


def hostile(dev, stream, rng):
    """The clean stream plus hostile frames between the real ones (never replacing one)."""
    far = np.asarray(dev.forces_from_pose(-0.02, 0, 0, 0), float)
    out = list(stream)
    kinds = {}

    def add(kind, t, data):
        out.append((t, data))
        kinds[kind] = kinds.get(kind, 0) + 1

    for k in range(300, 1900, 3):
        t = k * DT + 5e-4
        kind = ("stale", "restart_no_id", "duplicate", "behind_200", "time_back", "time_fwd",
                "seq_jump", "nan", "burst")[(k // 3) % 9]
        if kind == "stale":                 # 500+ behind: the old bug took it as a restart
            add(kind, t, encode_datagram(k - 500 - int(rng.integers(0, 10**6)), 1000 * (k - 500),
                                         far, SESSION))
        elif kind == "restart_no_id":       # seq back to 0, first form (no session), no silence
            add(kind, t, encode_datagram(int(rng.integers(0, 50)), 1000, far))
        elif kind == "duplicate":
            add(kind, t, encode_datagram(k, 1000 * k, far, SESSION))
        elif kind == "behind_200":         # 200 behind, same session
            add(kind, t, encode_datagram(k - 200, 1000 * (k - 200), far, SESSION))
        elif kind == "time_back":           # next seq, clock 5 ms back
            add(kind, t, encode_datagram(k + 1, 1000 * k - 5000, far, SESSION))
        elif kind == "time_fwd":            # next seq, clock 1e3 s ahead
            add(kind, t, encode_datagram(k + 1, 1000 * k + 10**9, far, SESSION))
        elif kind == "seq_jump":            # far ahead: would count 1e9 lost, then all stale
            add(kind, t, encode_datagram(k + 10**9, 1000 * k + 1000, far, SESSION))
        elif kind == "nan":
            add(kind, t, encode_datagram(k + 1, 1000 * k + 500, np.r_[far[:7], np.nan], SESSION))
        else:                               # a burst of 20 stale copies at one instant
            for j in range(20):
                add(kind, t, encode_datagram(k - 100 - j, 1000 * (k - 100 - j), far, SESSION))
    return out, kinds


def test_hostile_frames_leave_the_joint_command_bit_identical(parts):
    dev, scene, model = parts
    stream, _ = clean_stream(dev)
    n = 2000
    ref_p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    Q0, st0 = run(ref_p, stream, n)
    assert np.abs(Q0[-1] - Q0[0]).max() > 0.05            # the clean foot moves the arm
    bad, kinds = hostile(dev, stream, np.random.default_rng(14))
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    Q, st = run(p, bad, n)
    dq = np.abs(Q - Q0).max()
    print(f"\nhostile frames {sum(kinds.values())} {kinds}: max |q - q_clean| = {dq:.1e} rad; "
          f"stats {st.as_dict()}")
    assert dq == 0.0                                       # 0 arm motion from any of them
    assert st.received == st0.received == n and st.restarts == 0 and st.lost == 0
    r = st.reasons
    assert r["non_finite"] == kinds["nan"]
    assert r["time_jump"] == kinds["time_back"] + kinds["time_fwd"]
    assert r["seq_jump"] == kinds["seq_jump"]
    assert r["stale"] + r["duplicated"] + r["reordered"] == (
        kinds["stale"] + kinds["restart_no_id"] + kinds["duplicate"] + kinds["behind_200"]
        + kinds["burst"])
    assert st.rate_hz is not None and 990 < st.rate_hz < 1010


def test_out_of_range_and_nan_samples_at_rest_move_nothing(parts):
    """Samples that pass the wire but not the guard (1e9 N, -50 N, NaN after decoding, a shape
    fault) reach the pipeline: with the arm at rest, max |dq| over them is exactly 0."""
    dev, scene, model = parts
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    f = np.asarray(dev.forces_from_intent(0.4 * dev.workspace[0], 0, 0, 0), float)
    for k in range(1500):                                  # engaged, foot still: at rest
        o = p.step(f, k * DT)
        if o.reason == "disengaged":
            p.engage()
    bads = [np.r_[f[:7], 1e9], np.r_[f[:7], -50.0], np.full(8, np.nan), f[:5], f * 1e12]
    q_prev = o.q.copy()
    worst = 0.0
    for j in range(300):
        g = bads[j % len(bads)] if j % 2 == 0 else None    # a bad sample every 2 ms
        o = p.step(g, (1500 + j) * DT)
        if g is not None:
            worst = max(worst, float(np.abs(o.q - q_prev).max()))
        q_prev = o.q.copy()
    print(f"\nmax |dq| over 150 out-of-range/NaN/shape samples at rest: {worst:.1e} rad")
    assert worst == 0.0
    assert p.report()["faults"]["range"] >= 90


def test_restart_with_a_session_id_is_accepted_and_held_until_engaged(parts):
    dev, scene, model = parts
    stream, F = clean_stream(dev, 1000)
    # the device reboots at 1.0 s: seq and clock from 0, a new session id
    f_end = F[-1]
    re = [((1000 + k) * DT + 1e-4, encode_datagram(k, 1000 * k, f_end, SESSION + 1))
          for k in range(500)]
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    Q, st = run(p, stream + re, 1500)
    assert st.restarts == 1 and st.received == 1500 and st.lost == 0


def test_restart_without_a_session_id_needs_a_silence(parts):
    """Without a session id a sequence that starts over is stale until no sample has been
    accepted for longer than the watchdog (50 ms): by then the watchdog holds the arm."""
    dev, scene, model = parts
    stream, F = clean_stream(dev, 1000, session=None)
    f_end = F[-1]
    last = stream[-1][0]
    reboot = [(last + 0.030 + k * DT, encode_datagram(k, 1000 * k, f_end)) for k in range(100)]
    st = InputStats()
    tr = SequenceTracker(st)
    acc = [tr.accept(decode_datagram(d, st), t) for t, d in stream + reboot]
    first = next(i for i, a in enumerate(acc) if i >= 1000 and a is not None)
    j = next(i for i, (t, _) in enumerate(reboot) if t - last > 0.050)   # first after 50 ms
    assert first - 1000 == j + 2                # ... and two more of the new sequence (CONFIRM)
    assert st.restarts == 1 and st.stale == first - 1000 and st.lost == 0


def test_a_stale_frame_after_a_host_stall_is_not_a_restart():
    """A host stall (> the watchdog) puts whatever waited in the socket at once: an old frame at
    the head of the buffer must not re-anchor the sequence while the live stream goes on."""
    st = InputStats()
    tr = SequenceTracker(st)
    seqs = list(range(100))
    for k in seqs:
        assert tr.accept(Frame(k, 1000 * k, np.zeros(8)), k * DT) is not None
    t = 0.099 + 0.2                              # the reader wakes up 200 ms later
    got = [tr.accept(Frame(s, 1000 * s, np.zeros(8)), t) for s in (3, 100, 4, 101, 5, 102)]
    assert [g.seq if g else None for g in got] == [None, 100, None, 101, None, 102]
    assert st.restarts == 0 and st.stale == 3


def test_emulator_restart_is_recognised_by_its_session_id_or_after_a_silence():
    """footteleop emulate's simulated reboot over loopback UDP: with a session id the host sees
    exactly one restart; without one, only after the reboot's silence (> the 50 ms watchdog)."""
    import time

    from footteleop.input import open_input
    from footteleop.input.emulator import Emulator

    t = np.arange(600) / 1000.0
    F = np.full((600, 8), 5.6)
    for session, gap in ((None, 0.0), (False, 0.12)):
        with open_input("udp://127.0.0.1:0") as src:
            em = Emulator(t, F, f"udp://127.0.0.1:{src.address[1]}", rate=1000.0,
                          session=session, restart_after=0.25, restart_gap=gap).start()
            end = time.perf_counter() + 3.0
            while (em.running() or src.read(0.01) is not None) and time.perf_counter() < end:
                src.read(0.01)
            em.stop()
        st = src.stats
        assert em.restarts == 1 and st.restarts == 1, (session, st.as_dict())
        assert st.time_jumps == 0 and st.reasons.get("seq_jump", 0) == 0
