"""``footteleop bench latency``: every latency row in one run, on one machine.

Rows (each a Summary of perf_counter_ns samples, or ``{"error": ...}`` if a stage broke):

- ``floor_us``: Pinocchio forward kinematics + one frame Jacobian + one Ruckig update (4 DOF),
  the least any foot-to-arm cycle must do; the cycle goal is p50 <= 4x this floor.
- ``cycle_us`` (1 kHz paced) and ``cycle_unpaced_us``: sample in -> joint command out through
  ``footteleop.teleop.Pipeline.step``.
- ``scene_cycle_us``: the three arms in one cycle.
- ``ik_us`` / ``peer_pink_us``: one IK step, ours and Pink's (daqp), same targets, same limits.
- ``step_delay_ms`` / ``rest_jitter``: ours vs the paper's moving average of 9 at 50 Hz.
- ``hil_udp_us``: emulator send -> joint command over loopback UDP at 1 kHz.
"""

from __future__ import annotations

import dataclasses
import functools
import time
import traceback

import numpy as np
import pinocchio as pin

from .models import BenchArm, bench_arm
from .rate import RateLimiter
from .stats import summarize

#: Sample counts: (full, quick). The issue asks >= 60,000 paced cycles.
COUNTS = {
    "floor": (60_000, 2_000),
    "cycle": (60_000, 1_000),
    "scene": (20_000, 500),
    "ik": (20_000, 500),
    "udp": (20_000, 500),
}

DT = 1e-3  # s, the 1 kHz control period


def n_of(key: str, quick: bool) -> int:
    return COUNTS[key][1 if quick else 0]


# --------------------------------------------------------------------------- targets
def circle_targets(home: pin.SE3, n: int, radius: float = 0.02, freq: float = 0.5,
                   dt: float = DT) -> list[pin.SE3]:
    """SE(3) targets: ``home`` translated along a horizontal circle (radius m, freq Hz).

    A smooth moving target that exercises the IK the way a foot command does: every step
    has a fresh target a few um away.
    """
    t = np.arange(n) * dt
    out = []
    for ti in t:
        p = home.translation + radius * np.array(
            [np.cos(2 * np.pi * freq * ti) - 1.0, np.sin(2 * np.pi * freq * ti), 0.0])
        out.append(pin.SE3(home.rotation, p))
    return out


# --------------------------------------------------------------------------- floor
def bench_floor(n: int, arm: BenchArm | None = None) -> dict:
    """FK + frame Jacobian (LOCAL_WORLD_ALIGNED) + one 4-DOF Ruckig update per sample.

    ``computeFrameJacobian`` runs the forward pass over the frame's support (it fills
    ``data.oMi``), ``updateFramePlacement`` then gives the tool pose: the least work that yields
    pose and Jacobian. Ruckig tracks a target that moves every cycle, so it replans every call,
    as the trajectory stage does while the foot moves.
    """
    import ruckig

    arm = arm or bench_arm()
    model, data, fid = arm.model, arm.data, arm.frame_id
    rng = np.random.default_rng(0)
    qs = arm.q_home + 0.05 * rng.standard_normal((256, model.nq))
    otg = ruckig.Ruckig(4, DT)
    inp, out = ruckig.InputParameter(4), ruckig.OutputParameter(4)
    inp.max_velocity = [0.05, 0.05, 1.0, 1.0]
    inp.max_acceleration = [1.0, 1.0, 10.0, 10.0]
    inp.max_jerk = [50.0, 50.0, 500.0, 500.0]
    targets = 0.01 * np.sin(np.arange(n)[:, None] * 2e-3 + np.arange(4)[None, :])
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    samples = np.empty(n, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(n):
        q = qs[i & 255]
        inp.target_position = targets[i]
        t0 = clock()
        J = pin.computeFrameJacobian(model, data, q, fid, LWA)
        pin.updateFramePlacement(model, data, fid)
        otg.update(inp, out)
        out.pass_to_input(inp)
        samples[i] = clock() - t0
    assert J.shape == (6, model.nv)
    return {**summarize(samples).as_dict(), "model": arm.source, "frame": arm.frame}


# --------------------------------------------------------------------------- IK vs Pink
def rcm_targets(ik, n: int, dt: float = DT) -> list[pin.SE3]:
    """Tool-tip SE(3) targets of a smooth RCM trajectory about the trocar (synthetic).

    r(t) = r_home + (0.25 sin, 0.15 sin, 0.03 sin, 0.8 sin) of (0.5, 0.35, 0.4, 0.3) Hz
    (rad, rad, m, rad): pan, tilt, insertion and roll all moving, as while suturing. Each target
    is the full pose implied by r (``RcmIK.target``), so both solvers get the same frame task.
    """
    r0 = ik.home_rcm()
    amp = np.array([0.25, 0.15, 0.03, 0.8])
    freq = np.array([0.5, 0.35, 0.4, 0.3])
    out = []
    for k in range(n):
        r = r0 + amp * np.sin(2 * np.pi * freq * k * dt)
        R, t = ik.target(r)
        out.append(pin.SE3(np.array(R), np.array(t)))
    return out


def bench_ik_pair(n: int, arm: BenchArm | None = None) -> dict[str, dict]:
    """``ik_us`` and ``peer_pink_us``: same arm, start q, SE(3) targets, dt and limits.

    Each side runs the same closed loop (q_next = step(q, target)); besides time we report the
    RMS / max tip error and the max RCM error (trocar to shaft line) to the target over the run,
    so a fast-but-wrong solver cannot win. Limits: joint position box and velocity limit
    (``v_max * velocity_scale``, the same vector for both).
    """
    from footteleop.ik import RcmIK

    from .peer_pink import PinkPeer

    arm = arm or bench_arm()
    ik = RcmIK(arm.arm, DT, config=arm.scene.ik)
    targets = rcm_targets(ik, n)
    v_lim = arm.arm.v_max * ik.params["velocity_scale"]
    peer = PinkPeer(arm.model, arm.model.createData(), arm.frame, DT, arm.q_home,
                    velocity_limit=v_lim)
    ours = _closed_loop(lambda q, T: ik.step(q, T).q, arm, targets)
    theirs = _closed_loop(peer.step, arm, targets)
    return {
        "ik_us": {**ours, "task": "RcmIK: RCM (2) + tip (3) + roll (1), DLS, limits"},
        "peer_pink_us": {**theirs, "solver": "daqp",
                         "task": "pink FrameTask (pose) + PostureTask 1e-3, ConfigurationLimit + VelocityLimit"},
    }


def _closed_loop(step, arm: BenchArm, targets) -> dict:
    model, data, fid = arm.model, arm.model.createData(), arm.frame_id
    trocar = np.asarray(arm.arm.trocar, float)
    q = arm.q_home.copy()
    samples = np.empty(len(targets), dtype=np.int64)
    err = np.empty(len(targets))
    rcm = np.empty(len(targets))
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    inside = True
    clock = time.perf_counter_ns
    for i, target in enumerate(targets):
        t0 = clock()
        q = step(q, target)
        samples[i] = clock() - t0
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        err[i] = np.linalg.norm(M.translation - target.translation)
        w = M.rotation.T @ (trocar - M.translation)
        rcm[i] = np.hypot(w[0], w[1])
        inside &= bool(np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9))
    return {**summarize(samples).as_dict(),
            "tip_err_rms_m": float(np.sqrt(np.mean(err ** 2))),
            "tip_err_max_m": float(err.max()), "rcm_err_max_m": float(rcm.max()),
            "within_limits": inside}


# --------------------------------------------------------------------------- pipeline rows
def cohort_recording(k: int = 1):
    """Subject k of the shipped (synthetic) cohort: (Recording, label)."""
    from footteleop.paths import resolve_recording
    from footteleop.recording import read_recording

    path = resolve_recording(f"subject{k:02d}.csv")
    rec = read_recording(path)
    return rec, path.name + (" (synthetic)" if rec.synthetic else "")


@functools.lru_cache(maxsize=4)
def _subject(k: int):
    """(recording, label, device, fitted default-mapping model, scene) of subject k, cached."""
    from footteleop.device import FootInterface
    from footteleop.mapping import DEFAULT_MAPPING, fit_mapping
    from footteleop.robot import load_scene

    rec, label = cohort_recording(k)
    device = FootInterface.default()
    return rec, label, device, fit_mapping(DEFAULT_MAPPING, rec, device), load_scene()


def make_pipeline(sample_hz: float, filter_kind: str | None = None, k: int = 1):
    """A fresh Pipeline with subject k's model (default mapping), for samples at ``sample_hz``.

    Returns (pipeline, recording, label). ``filter_kind`` overrides [pipeline] filter.
    """
    from footteleop.teleop import Pipeline, PipelineConfig

    rec, label, device, model, scene = _subject(k)
    pcfg = PipelineConfig.load()
    if filter_kind is not None:
        pcfg = dataclasses.replace(pcfg, filter=filter_kind)
    pipe = Pipeline(model, device=device, scene=scene, sample_hz=sample_hz, pipeline_config=pcfg)
    return pipe, rec, f"{label}, mapping {model.name}, filter {pcfg.filter}"


def forces_at(rec, rate_hz: float, n: int, start: float | None = None) -> np.ndarray:
    """(n, 8) forces resampled (linear interpolation) at ``rate_hz`` from ``start`` s (default:
    the first sample), wrapping around the recording if n cycles outlast it."""
    t = np.asarray(rec.t, float)
    F = np.asarray(rec.forces, float)
    t0 = t[0] if start is None else start
    tk = t0 + np.arange(n) / rate_hz
    tk = t[0] + np.mod(tk - t[0], t[-1] - t[0])
    return np.stack([np.interp(tk, t, F[:, j]) for j in range(F.shape[1])], axis=1)


def _keep_engaged(pipe, o) -> None:
    """An operator who (re-)engages the clutch as soon as the stream allows (as Pipeline.run)."""
    if o.reason in ("disengaged", "input_loss"):
        pipe.engage()


def bench_cycle(n: int, paced: bool, warmup: int = 500) -> dict:
    """One Pipeline.step per cycle with a fresh sample every cycle (1 kHz input, the heavier
    case: the per-sample stages run every cycle), forces from subject01 resampled to 1 kHz.

    Timed from just before the sample is handed in to the return of the joint command. Paced:
    a RateLimiter at 1 kHz; ``wake_late_us`` is how late the loop woke after each deadline.
    """
    pipe, rec, label = make_pipeline(1.0 / DT)
    F = forces_at(rec, 1.0 / DT, n + warmup)
    samples = np.empty(n, dtype=np.int64)
    late = np.empty(n, dtype=np.int64)
    clock = time.perf_counter_ns
    rate = RateLimiter(1.0 / DT) if paced else None
    driving = 0
    for k in range(n + warmup):
        if rate is not None:
            deadline = rate.sleep()
            woke = clock()
        t0 = clock()
        o = pipe.step(F[k], k * DT)
        t1 = clock()
        _keep_engaged(pipe, o)
        i = k - warmup
        if i >= 0:
            samples[i] = t1 - t0
            driving += o.reason == ""
            if rate is not None:
                late[i] = woke - int(deadline * 1e9)
    row = {**summarize(samples).as_dict(), "input": label, "sample_rate_hz": 1.0 / DT,
           "paced_hz": 1.0 / DT if paced else None, "driving_fraction": driving / n,
           "joint_limit_violations": int(pipe.joint_limit_violations)}
    if rate is not None:
        row["wake_late_us"] = summarize(late).as_dict()
        row["overruns"] = rate.overruns
    return row


def bench_scene(n: int, paced: bool = True, warmup: int = 500) -> dict:
    """The three arms in one 1 kHz cycle: the foot Pipeline.step (fresh sample every cycle, as
    ``bench_cycle``) + both hand arms (footteleop.demo.HandArm: Smoother + RcmIK each) on the
    scripted suturing pattern (footteleop.hands.ScriptedHands), timed as one cycle."""
    from footteleop.demo.hand_arm import HandArm
    from footteleop.hands import ScriptedHands

    pipe, rec, label = make_pipeline(1.0 / DT)
    hands = ScriptedHands()
    arms = [HandArm(pipe.scene.arm(a), pipe.scene, DT) for a in hands.arms]
    F = forces_at(rec, 1.0 / DT, n + warmup)
    zero = np.zeros(4)
    samples = np.empty(n, dtype=np.int64)
    clock = time.perf_counter_ns
    rate = RateLimiter(1.0 / DT) if paced else None
    for k in range(n + warmup):
        if rate is not None:
            rate.sleep()
        t = k * DT
        t0 = clock()
        o = pipe.step(F[k], t)
        poses = hands.poses(t)
        for h in arms:
            h.step(poses.get(h.name, zero))
        t1 = clock()
        _keep_engaged(pipe, o)
        if k >= warmup:
            samples[k - warmup] = t1 - t0
    return {**summarize(samples).as_dict(), "arms": [pipe.arm.name] + [h.name for h in arms],
            "input": label, "hands": "ScriptedHands (suturing pattern)",
            "paced_hz": 1.0 / DT if paced else None}


#: Step test: foot intent (x, y, phi, theta) at rest and after the step, as fractions of the
#: device workspace; rest is inside the zero band (no command) but the foot is on the pedal
#: (beyond the deadman's tolerance), the step lands well inside the elastic range.
STEP_AXES = {"x": 0, "y": 1, "phi": 2, "theta": 3}
STEP_REST, STEP_TO = 0.2, 0.6


def _sensor_noise() -> float:
    """The cohort's load-cell white noise sd, N (footteleop.subjects.SubjectParams default)."""
    from footteleop.subjects import SubjectParams

    return float(SubjectParams.__dataclass_fields__["sensor_noise_n"].default)


def step_trial(filter_kind: str, seed: int, axis: str = "x", fs: float = 50.0,
               noise_sd: float | None = None, rest_s: float = 2.0, hold_s: float = 3.0) -> dict:
    """One foot-force step through a fresh Pipeline at 1 kHz, samples at ``fs`` (held between).

    Forces: ``forces_from_intent`` at STEP_REST of the workspace on ``axis`` for rest_s, then at
    STEP_TO for hold_s, plus white noise (noise_sd N, seeded) on every sample. Returns, from the
    arrival of the first step sample: the delay until the tool tip has covered 50 % of its move
    (move = mean tip over the last second minus the tip before the step), the same for the
    command law's output r_target (before Ruckig) and for Ruckig's output r (before the IK), and
    the tip jitter (RMS distance to the mean
    tip, m) over the last second of the hold and over the last second of the rest.
    """
    noise_sd = _sensor_noise() if noise_sd is None else noise_sd
    pipe, _, label = make_pipeline(fs, filter_kind)
    dev = pipe.device
    ws = np.asarray(dev.workspace, float)
    j = STEP_AXES[axis]
    rest, to = np.zeros(4), np.zeros(4)
    rest[j], to[j] = STEP_REST * ws[j], STEP_TO * ws[j]
    f_rest, f_to = dev.forces_from_intent(*rest), dev.forces_from_intent(*to)
    rng = np.random.default_rng(seed)
    per = int(round(1.0 / (fs * DT)))           # control cycles per sample
    n_rest, n_hold = int(rest_s / DT) // per * per, int(hold_s / DT)
    n = n_rest + n_hold
    arm = pipe.arm
    data, fid = arm.model.createData(), arm.tool_frame
    tip = np.empty((n, 3))
    cmd = np.empty((n, 4))
    smooth = np.empty((n, 4))
    for k in range(n):
        f = None
        if k % per == 0:
            f = (f_rest if k < n_rest else f_to) + rng.normal(0.0, noise_sd, 8)
        o = pipe.step(f, k * DT)
        _keep_engaged(pipe, o)
        pin.framesForwardKinematics(arm.model, data, o.q)
        tip[k] = data.oMf[fid].translation
        cmd[k] = o.r_target
        smooth[k] = o.r
    last = int(1.0 / DT)

    def delay(x):                                 # x (n, d): displacement norm from before the step
        d = np.linalg.norm(x[n_rest:] - x[n_rest - 1], axis=1)
        move = np.linalg.norm(x[-last:].mean(axis=0) - x[n_rest - 1])
        hit = np.nonzero(d >= 0.5 * move)[0]
        return (hit[0] * DT if hit.size and move > 0 else float("nan")), move

    def jitter(x):
        return float(np.sqrt(np.mean(np.sum((x - x.mean(axis=0)) ** 2, axis=1))))

    d_tip, move = delay(tip)
    d_cmd, _ = delay(cmd)
    d_smooth, _ = delay(smooth)
    return {"tip_delay_s": d_tip, "cmd_delay_s": d_cmd, "smoothed_delay_s": d_smooth,
            "tip_move_m": float(move),
            "hold_jitter_m": jitter(tip[-last:]), "rest_jitter_m": jitter(tip[n_rest - last:n_rest]),
            "label": label}


def bench_step_delay(trials: int = 5, axes=("x",)) -> dict:
    """``step_delay_ms`` and ``rest_jitter`` for our live filter and the paper's (moving average
    of 9 at 50 Hz) in the same pipeline, same seeds, same noise: medians over trials x axes.

    The headline ``rest_jitter`` is the tip jitter with the foot still at the step target (the
    noise passes the mapping there); at home the zero band holds the tip exactly still for both.
    """
    from footteleop.teleop import PipelineConfig

    ours = PipelineConfig.load().filter
    res = {}
    for name, kind in (("ours", ours), ("paper", "moving_average")):
        rs = [step_trial(kind, seed, ax) for ax in axes for seed in range(trials)]
        res[name] = {k: float(np.nanmedian([r[k] for r in rs])) for k in rs[0] if k != "label"}
        res[name]["label"] = rs[0]["label"]
    noise = _sensor_noise()
    common = {"trials": trials, "axes": list(axes), "sample_hz": 50.0, "noise_sd_N": noise,
              "step": f"{STEP_REST:g} -> {STEP_TO:g} of the workspace", "synthetic": True}
    return {
        "step_delay_ms": {"ours": 1e3 * res["ours"]["tip_delay_s"],
                          "paper": 1e3 * res["paper"]["tip_delay_s"],
                          "command_ours": 1e3 * res["ours"]["cmd_delay_s"],
                          "command_paper": 1e3 * res["paper"]["cmd_delay_s"],
                          "smoothed_ours": 1e3 * res["ours"]["smoothed_delay_s"],
                          "smoothed_paper": 1e3 * res["paper"]["smoothed_delay_s"],
                          "tip_move_mm": 1e3 * res["ours"]["tip_move_m"],
                          "filters": {"ours": ours, "paper": "moving_average (9)"},
                          "unit": "ms", **common},
        "rest_jitter": {"ours": 1e6 * res["ours"]["hold_jitter_m"],
                        "paper": 1e6 * res["paper"]["hold_jitter_m"],
                        "at_home_ours": 1e6 * res["ours"]["rest_jitter_m"],
                        "at_home_paper": 1e6 * res["paper"]["rest_jitter_m"],
                        "unit": "um (tip, RMS)", **common},
    }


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
    the receiving loop blocks on each datagram and runs Pipeline.step on it. Latency = joint
    command out minus the emulator's send time of that sample (its epoch + device clock; both
    processes read the same CLOCK_MONOTONIC through perf_counter, Linux).

    The emulator runs in a separate process because in a thread its 0.5 ms spin-wait holds the
    GIL against the receiving loop, which then measures GIL hand-over, not the pipeline.
    Lost datagrams are counted, not timed.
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
    got = 0
    try:
        proc.start()
        if not parent.poll(30.0):
            raise RuntimeError("the emulator process did not start within 30 s")
        epoch = parent.recv()
        perf = time.perf_counter
        while got < n + warmup:
            s = src.read(timeout=0.5)
            if s is None:
                break                                       # the emulator stopped (or stalled)
            o = pipe.step(s.forces, got * DT)
            t_out = perf()
            _keep_engaged(pipe, o)
            if got >= warmup:
                lat[got - warmup] = t_out - (epoch + s.t_device)
                wire[got - warmup] = s.t_host - (epoch + s.t_device)
            got += 1
        sent, slips = parent.recv() if parent.poll(5.0) else (None, None)
        stats = src.stats.as_dict()
    finally:
        src.disconnect()
        proc.join(5.0)
        if proc.is_alive():
            proc.terminate()      # our own child, by handle
            proc.join()
    timed = max(0, got - warmup)
    if timed == 0:
        raise RuntimeError("no datagram arrived on the loopback socket")
    return {**summarize(lat[:timed], scale=1e6).as_dict(), "input": label,
            "send_to_receive_us": summarize(wire[:timed], scale=1e6).as_dict(),
            "emulator_hz": 1.0 / DT, "sent": sent, "received": stats["received"],
            "lost": stats["lost"], "rejected": stats["rejected"], "emulator_slips": slips,
            "emulator": "separate process"}


# --------------------------------------------------------------------------- the run
def _row(fn, *args) -> dict:
    """Run one row: its dict, or ``{"error": ...}`` if it broke (the other rows still run)."""
    try:
        return fn(*args)
    except Exception as exc:  # a landed stage that breaks must show, not vanish
        return {"error": f"{type(exc).__name__}: {exc}",
                "where": traceback.format_exc(limit=-2).strip().splitlines()[-3:]}


def run_latency(quick: bool = False, progress=None) -> dict:
    """All latency rows, one run. ``progress(name)`` is called before each row (for the CLI)."""
    say = progress or (lambda name: None)
    rows: dict[str, dict] = {}
    say("floor_us")
    rows["floor_us"] = _row(bench_floor, n_of("floor", quick))
    say("cycle_us (1 kHz paced)")
    rows["cycle_us"] = _row(bench_cycle, n_of("cycle", quick), True)
    say("cycle_unpaced_us")
    rows["cycle_unpaced_us"] = _row(bench_cycle, n_of("cycle", quick), False)
    say("scene_cycle_us")
    rows["scene_cycle_us"] = _row(bench_scene, n_of("scene", quick))
    say("ik_us / peer_pink_us")
    pair = _row(bench_ik_pair, n_of("ik", quick))
    rows.update(pair if "ik_us" in pair else {"ik_us": pair, "peer_pink_us": pair})
    say("step_delay_ms / rest_jitter")
    delay = _row(bench_step_delay, 1 if quick else 5, ("x",) if quick else tuple(STEP_AXES))
    if "step_delay_ms" in delay:
        rows.update(delay)
    else:
        rows["step_delay_ms"] = rows["rest_jitter"] = delay
    say("hil_udp_us")
    rows["hil_udp_us"] = _row(bench_udp, n_of("udp", quick))
    return rows
