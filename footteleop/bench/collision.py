"""Latency of collision avoidance: the IK step with and without it, and the distances alone.

Rows (each a Summary of perf_counter_ns samples):

- ``ik_collision_us``: RcmIK.step with the foot arm's CollisionLimit (the other arms at home,
  the table, the patient), interleaved step by step with a plain RcmIK.step on the same targets
  (``bench.models.rcm_targets``), each in its own closed loop, so both see the same machine
  load; ``ik_plain_us`` is that plain step of the same run and ``ratio_p50`` the ratio of the two
  medians (the issue's goal: <= 2). On these targets no pair comes within the influence distance:
  the figure is the cost of the distances (temporal coherence: see footteleop.robot.collision).
- ``collision_distance_us``: ``CollisionLimit.update`` + ``observe`` (the distances the rows
  need and the report's exact running minimum, which the pipeline computes after the IK step),
  on the q sequence of the collision loop, forward kinematics done outside the timing.
- ``ik_collision_active_us``: RcmIK.step on the instrument collision course
  (footteleop.ik.course), cycles where a pair is inside the influence distance and the QP
  (daqp) reshapes the step.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from .inputs import DT
from .models import BenchArm, bench_arm, rcm_targets
from .stats import summarize


def bench_ik_collision(n: int, arm: BenchArm | None = None) -> dict[str, dict]:
    from footteleop.ik import RcmIK
    from footteleop.ik.collision import collision_for


    arm = arm or bench_arm()
    plain = RcmIK(arm.arm, DT, config=arm.scene.ik)
    guarded = RcmIK(arm.arm, DT, config=arm.scene.ik)
    limit, _ = collision_for(arm.scene, arm.arm, DT)
    if limit is None:
        return {"ik_collision_us": {"na": "[collision] enabled = false in the scene"}}
    guarded.limit = limit
    targets = rcm_targets(plain, n)
    ta, tb = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    qa, qb = arm.q_home.copy(), arm.q_home.copy()
    Q = np.empty((n, len(qb)))
    clock = time.perf_counter_ns
    for i, T in enumerate(targets):
        t0 = clock()
        qa = plain.step(qa, T).q
        t1 = clock()
        Q[i] = qb
        qb = guarded.step(qb, T).q
        t2 = clock()
        ta[i], tb[i] = t1 - t0, t2 - t1
    a, b = summarize(ta).as_dict(), summarize(tb).as_dict()
    rows = {
        "ik_collision_us": {**b, "ratio_p50": b["median"] / a["median"], "ik_plain_us_p50": a["median"],
                            "min_clearance_mm": limit.run_min * 1e3, "pair": limit.label,
                            **limit.counts(),
                            "task": "RcmIK + CollisionLimit (foot vs hand arms at home, table, "
                                    "patient), same targets as ik_us, interleaved with a plain step"},
        "ik_plain_us": {**a, "task": "RcmIK without collision, interleaved with ik_collision_us"},
    }
    # the distances alone, on the guarded loop's q sequence
    limit2, _ = collision_for(arm.scene, arm.arm, DT)
    data = arm.arm.model.createData()
    td = np.empty(n, dtype=np.int64)
    for i in range(n):
        pin.forwardKinematics(arm.arm.model, data, Q[i])
        t0 = clock()
        limit2.update(Q[i], data)
        limit2.observe()
        td[i] = clock() - t0
    rows["collision_distance_us"] = {**summarize(td).as_dict(),
                                     "evaluations": int(limit2.pairs.evaluations),
                                     "pairs": limit2.pairs.n_pairs,
                                     "what": "CollisionLimit.update + observe: pair bounds + exact "
                                             "distances where a bound is below max(d_i, run min - tol)"}
    rows["ik_collision_active_us"] = bench_collision_course(arm)
    return rows


def bench_collision_course(arm: BenchArm | None = None) -> dict:
    """IK step time on the instrument course, cycles with a pair inside d_i only."""
    from footteleop.ik.course import run_course

    arm = arm or bench_arm()
    res = run_course(arm.scene, "instrument", avoid=True, clock=True)
    t = np.asarray(res.pop("step_ns"))
    active = np.asarray(res.pop("active_mask"))
    if not active.any():
        return {"na": "no cycle inside the influence distance"}
    return {**summarize(t[active]).as_dict(), "cycles_active": int(active.sum()),
            "min_clearance_mm": res["min_clearance"] * 1e3, "rcm_error_max_mm": res["rcm_error_max"] * 1e3,
            "task": "instrument collision course (footteleop.ik.course), active cycles"}
