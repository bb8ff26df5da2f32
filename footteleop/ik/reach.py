"""Reachability of RCM coordinates: is there a joint configuration for r, inside the joint limits?

For r = (pan, tilt, insertion, roll) the tool pose M*(r) = (R(r), t(r)) is fixed (ik/rcm.py); r
is *reachable* when some q with q_min <= q <= q_max (the URDF box, not the IK's soft box) puts

    RCM error  |(I - d d^T)(c - t(q))| <= rcm_tol   (trocar to shaft line, 0.5 mm)
    tip error  |t(q) - t*|              <= tip_tol   (1 mm)
    roll error |angle about z of R(q)^T R*| <= roll_tol (2 deg)

A static solve decides it: damped Gauss-Newton on the 6-D frame error of the tip,

    e = log6(M(q)^-1 M*)  (LOCAL),   dq = J^T (J J^T + mu^2 I)^-1 e + N (k (q_seed - q)),
    q <- clip(q + dq, q_min + margin, q_max - margin)

(the clip makes it a projected method: a joint that wants to leave its range is held at the
bound and the others take over; the nullspace pull toward the seed picks the self-motion branch
next to the teleoperation's posture branch). It starts from ``q_seed`` (q_home by default) and,
when that fails, from the nearest solutions already found (``seeds``). A failed solve is *not a
proof* of unreachability (a local method can miss a far branch); a success is a certificate (the
returned q is checked against the tolerances above by forward kinematics). The sampler therefore
bounds the reachable fraction from below.

``sample_box(limits, n)``: n points of the [rcm] box, uniformly at random (fixed seed) plus its
16 corners; ``reachable_fraction(ik, limits, n)`` runs the check over them (``bench accuracy``
prints it as ``rcm_reachable_fraction``, over several sample sets joined by ``merge``;
``figure`` plots where the misses are). With the
scene's coupled tilt floor (footteleop/tilt_floor.py; ``ik.tilt_floor``) the samples below it
are projected onto it first, tilt <- floor(insertion): the box the command law can output is
the one sampled, each sample still counting once.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

RCM_TOL = 0.5e-3          # m
TIP_TOL = 1e-3            # m
ROLL_TOL = math.radians(2.0)


class Reach(NamedTuple):
    ok: bool
    q: np.ndarray           # (nq,) the best configuration found
    rcm_error: float        # m
    tip_error: float        # m
    roll_error: float       # rad


def pose_errors(ik, q, r) -> tuple[float, float, float]:
    """(RCM error m, tip error m, roll error rad) of configuration q against coordinates r."""
    pin.framesForwardKinematics(ik.model, ik._reach_data, q)
    M = ik._reach_data.oMf[ik.frame]
    R, t = ik.rcm.rotation_translation(r)
    d = M.rotation[:, 2]
    w = ik.trocar - M.translation
    rcm = float(np.linalg.norm(w - d * (w @ d)))
    tip = float(np.linalg.norm(M.translation - t))
    Mr = M.rotation.T @ R
    roll = abs(math.atan2(Mr[1, 0] - Mr[0, 1], Mr[0, 0] + Mr[1, 1]))
    return rcm, tip, roll


def _solve(ik, r, q0, iters: int, margin: float) -> np.ndarray:
    model, data, f = ik.model, ik._reach_data, ik.frame
    R, t = ik.rcm.rotation_translation(r)
    Mt = pin.SE3(R, t)
    lo, hi = ik.q_min + margin, ik.q_max - margin
    q = np.clip(np.asarray(q0, float), lo, hi)
    seed = q.copy()
    I6 = np.eye(6)
    for _ in range(iters):
        pin.computeJointJacobians(model, data, q)
        M = pin.updateFramePlacement(model, data, f)
        e = pin.log6(M.actInv(Mt)).vector
        n = float(e @ e)
        if n < 1e-14:
            break
        J = pin.getFrameJacobian(model, data, f, pin.LOCAL)
        A = J @ J.T + (1e-6 + 1e-3 * math.sqrt(n)) * I6
        dq = J.T @ np.linalg.solve(A, e)
        z = 0.05 * (seed - q)
        dq += z - J.T @ np.linalg.solve(A, J @ z)
        q = np.clip(q + dq, lo, hi)
    return q


def check(ik, r, q_seed=None, seeds=(), iters: int = 60, margin: float = 1e-6) -> Reach:
    """Reach of r (4,) for ``ik`` (footteleop.ik.RcmIK): tries ``q_seed`` (default q_home), then
    each of ``seeds`` (an iterable of (nq,) configurations, nearest first)."""
    if not hasattr(ik, "_reach_data"):
        ik._reach_data = ik.model.createData()
    r = np.asarray(r, float)
    best = None
    for q0 in [ik.q_home if q_seed is None else q_seed, *seeds]:
        q = _solve(ik, r, q0, iters, margin)
        e = pose_errors(ik, q, r)
        ok = e[0] <= RCM_TOL and e[1] <= TIP_TOL and e[2] <= ROLL_TOL and \
            bool(np.all(q >= ik.q_min) and np.all(q <= ik.q_max))
        res = Reach(ok, q, *e)
        if ok:
            return res
        if best is None or e[1] + 0.1 * e[2] < best.tip_error + 0.1 * best.roll_error:
            best = res
    return best


def sample_box(limits, n: int, seed: int = 0) -> np.ndarray:
    """(n + 16, 4): the 16 corners of the box ``limits`` (4, 2) and n uniform random points."""
    lim = np.asarray(limits, float)
    corners = np.array(np.meshgrid(*lim, indexing="ij")).reshape(4, -1).T
    rng = np.random.default_rng(seed)
    return np.vstack([corners, lim[:, 0] + rng.random((n, 4)) * (lim[:, 1] - lim[:, 0])])


def reachable_fraction(ik, limits=None, n: int = 2000, seed: int = 0, tilt_floor=None) -> dict:
    """Sample the [rcm] box (``limits`` (4, 2), default ``ik.rcm_limits``) and check each point.

    ``tilt_floor``: a footteleop.tilt_floor.TiltFloor whose underside is projected onto it
    (None: ``ik.tilt_floor``, if any; False: the plain box). Seeds after q_home: the solutions
    of the 8 nearest points already solved (r scaled by the box size). Returns {"fraction",
    "n", "projected" (samples moved onto the floor), "misses" (list of r of the failures, SI),
    "miss_tip_error_mm", "miss_roll_error_deg", "tolerances", "tilt_floor"}."""
    lim = np.asarray(ik.rcm_limits if limits is None else limits, float)
    floor = getattr(ik, "tilt_floor", None) if tilt_floor is None else tilt_floor or None
    R = sample_box(lim, n, seed)
    below = np.zeros(len(R), bool)
    if floor is not None:
        R, below = floor.project(R)
    span = lim[:, 1] - lim[:, 0]
    # order by distance from home so continuation seeds come from close, already solved points
    home = ik.home_rcm()
    R = R[np.argsort(np.linalg.norm((R - home) / span, axis=1))]
    solved_r, solved_q, ok = [], [], np.zeros(len(R), bool)
    misses = []
    for i, r in enumerate(R):
        seeds = []
        if solved_r:
            d = np.linalg.norm((np.array(solved_r) - r) / span, axis=1)
            seeds = [solved_q[j] for j in np.argsort(d)[:8]]
        res = check(ik, r, seeds=seeds)
        ok[i] = res.ok
        if res.ok:
            solved_r.append(r)
            solved_q.append(res.q)
        else:
            misses.append((r, res))
    return {"fraction": float(ok.mean()), "n": int(len(R)), "box": lim.tolist(),
            "projected": int(below.sum()),
            "tilt_floor": None if floor is None else floor.as_dict(),
            "misses": [m[0].tolist() for m in misses],
            "miss_tip_error_mm": [m[1].tip_error * 1e3 for m in misses],
            "miss_roll_error_deg": [math.degrees(m[1].roll_error) for m in misses],
            "tolerances": {"rcm_mm": RCM_TOL * 1e3, "tip_mm": TIP_TOL * 1e3,
                           "roll_deg": math.degrees(ROLL_TOL)}}


def merge(parts: list) -> dict:
    """One :func:`reachable_fraction` result from several (independent sample sets of the same
    box and floor): counts and misses summed, ``fraction`` = reached / sampled over all of them,
    ``fractions`` each set's own."""
    n = sum(p["n"] for p in parts)
    miss = sum(len(p["misses"]) for p in parts)
    out = dict(parts[0])
    out.update(fraction=float(1.0 - miss / n) if n else 0.0, n=int(n),
               projected=int(sum(p["projected"] for p in parts)),
               fractions=[p["fraction"] for p in parts])
    for k in ("misses", "miss_tip_error_mm", "miss_roll_error_deg"):
        out[k] = [x for p in parts for x in p[k]]
    return out


def figure(result: dict, path) -> None:
    """Scatter of the box's samples that failed, pan vs roll and tilt vs insertion (deg, mm)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lim = np.asarray(result["box"])
    m = np.asarray(result["misses"]).reshape(-1, 4)
    fig, ax = plt.subplots(1, 2, figsize=(9, 4))
    for a, (i, j) in zip(ax, ((0, 3), (1, 2))):
        sc = [1e3 if k == 2 else 180 / math.pi for k in (i, j)]
        a.scatter(m[:, i] * sc[0], m[:, j] * sc[1], s=6, c="tab:red")
        a.set_xlim(lim[i] * sc[0])
        a.set_ylim(lim[j] * sc[1])
        names = ("pan (deg)", "tilt (deg)", "insertion (mm)", "roll (deg)")
        a.set_xlabel(names[i])
        a.set_ylabel(names[j])
    fl = result.get("tilt_floor")
    if fl:                      # the coupled tilt floor in the tilt-insertion panel
        from footteleop.tilt_floor import TiltFloor

        i = np.linspace(lim[2, 0], lim[2, 1], 50)
        f = np.degrees(TiltFloor(math.radians(fl["tilt_lo_deg"]), fl["depth_m"],
                                 math.radians(1e3 * fl["slope_deg_per_mm"])).floor(i))
        ax[1].plot(f, i * 1e3, c="0.4", lw=1, label="tilt floor")
        ax[1].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"[rcm] box: {100 * result['fraction']:.2f} % of {result['n']} samples reachable "
                 "(red: no solution found)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
