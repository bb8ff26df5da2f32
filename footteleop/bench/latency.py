"""``footteleop bench latency``: every latency row in one run, on one machine.

Rows (each a Summary of perf_counter_ns samples, or ``{"na": reason}``):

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

import time
import traceback

import numpy as np
import pinocchio as pin

from .models import BenchArm, Unavailable, bench_arm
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
def _our_ik(arm: BenchArm):
    try:
        from footteleop.ik import RcmIK
    except ImportError as exc:
        raise Unavailable(f"footteleop.ik not available ({exc})") from None
    if arm.arm is None:
        raise Unavailable("footteleop.robot not available (RcmIK needs a scene Arm)")
    return RcmIK(arm.arm, DT)


def bench_ik_pair(n: int, arm: BenchArm | None = None) -> dict[str, dict]:
    """``ik_us`` and ``peer_pink_us`` on the same start q, targets, dt and limits.

    Each side runs the same closed loop (q_next = step(q, target)); besides time we report the
    RMS and max tool position error to the target over the run, so the comparison is fair.
    """
    arm = arm or bench_arm()
    pin.framesForwardKinematics(arm.model, arm.data, arm.q_home)
    home = pin.SE3(arm.data.oMf[arm.frame_id])
    targets = circle_targets(home, n)
    rows: dict[str, dict] = {}
    try:
        ours = _our_ik(arm)
        rows["ik_us"] = _closed_loop(ours.step, arm, targets)
    except Unavailable as exc:
        rows["ik_us"] = {"na": str(exc)}
    from .peer_pink import PinkPeer

    peer = PinkPeer(arm.model, arm.model.createData(), arm.frame, DT, arm.q_home)
    rows["peer_pink_us"] = {**_closed_loop(peer.step, arm, targets), "solver": "daqp",
                            "task": "frame pose (+1e-3 posture), configuration + velocity limits"}
    return rows


def _closed_loop(step, arm: BenchArm, targets) -> dict:
    model, data, fid = arm.model, arm.model.createData(), arm.frame_id
    q = arm.q_home.copy()
    samples = np.empty(len(targets), dtype=np.int64)
    err = np.empty(len(targets))
    clock = time.perf_counter_ns
    for i, target in enumerate(targets):
        t0 = clock()
        q = step(q, target)
        samples[i] = clock() - t0
        pin.framesForwardKinematics(model, data, q)
        err[i] = np.linalg.norm(data.oMf[fid].translation - target.translation)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    return {**summarize(samples).as_dict(),
            "tip_err_rms_m": float(np.sqrt(np.mean(err ** 2))),
            "tip_err_max_m": float(err.max()),
            "within_limits": bool(np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9))}


# --------------------------------------------------------------------------- pipeline rows
def _pipeline_cls():
    try:
        from footteleop.teleop import Pipeline
    except ImportError as exc:
        raise Unavailable(f"footteleop.teleop not available ({exc})") from None
    return Pipeline


def bench_cycle(n: int, paced: bool) -> dict:
    raise Unavailable("footteleop.teleop not available")


def bench_scene(n: int) -> dict:
    raise Unavailable("footteleop.teleop not available")


def bench_step_delay() -> dict:
    raise Unavailable("footteleop.teleop not available")


def bench_udp(n: int) -> dict:
    raise Unavailable("footteleop.input not available")


# --------------------------------------------------------------------------- the run
def _row(fn, *args) -> dict:
    """Run one row: its dict, ``{"na": why}`` if a stage is missing, ``{"error": ...}`` if it broke."""
    try:
        return fn(*args)
    except Unavailable as exc:
        return {"na": str(exc)}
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
    if "ik_us" in pair:
        rows.update(pair)
    else:
        rows["ik_us"] = rows["peer_pink_us"] = pair
    say("step_delay_ms / rest_jitter")
    delay = _row(bench_step_delay)
    if "step_delay_ms" in delay:
        rows.update(delay)
    else:
        rows["step_delay_ms"] = rows["rest_jitter"] = delay
    say("hil_udp_us")
    rows["hil_udp_us"] = _row(bench_udp, n_of("udp", quick))
    return rows
