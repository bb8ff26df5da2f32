"""``footteleop bench accuracy``: direction identification, RCM / tip tracking, joint limits.

- Direction identification accuracy (paper section VI: correct samples / samples with any
  non-zero DOF) per mapping method per data set (set1 = first single block, the calibration;
  set2 = second single block; set3 = diagonals), mean +- sd over the cohort, computed as
  ``footteleop reproduce`` does (footteleop.mapping.evaluation), beside the paper's figures.
- RCM error (trocar to shaft line, m) and tip tracking error (tool tip to this cycle's smoothed
  target, m, as RcmIK reports them) over every subject's whole replay through the live Pipeline
  at 1 kHz (``Pipeline.from_recording(rec).run(rec)``, default mapping fitted on set 1).
- Joint-limit (and joint-velocity-limit) violations: cycles with any joint beyond its limit.

The cohort is synthetic (footteleop/data/subjects, docs/subjects.md): the comparison with the
paper is one of method, not of people. ``quick`` uses subject01 only, and 20 s of its replay.
"""

from __future__ import annotations

import numpy as np

from .stats import summarize

QUICK_REPLAY_S = 20.0


def _cohort(quick: bool):
    from footteleop.mapping.cohort import cohort_files
    from footteleop.paths import SUBJECTS_DIR

    files = cohort_files(SUBJECTS_DIR)
    return files[:1] if quick else files


def paper_accuracy() -> dict:
    """The paper's table (section VI), percent: {method: {set: (mean, sd)}}."""
    from footteleop.mapping.cohort import PAPER

    return {m: {s: [float(v[0]), float(v[1])] for s, v in sets.items()} for m, sets in PAPER.items()}


def direction_accuracy(quick: bool) -> dict:
    """Per method, per data set: mean and sd (ddof 1) over subjects, percent, and per subject."""
    from footteleop.mapping.cohort import cohort_accuracy

    res = cohort_accuracy(_cohort(quick))
    methods = {m: {s: {"mean": 100.0 * r["mean"], "sd": 100.0 * r["sd"],
                       "n_subjects": len(r["per_subject"]),
                       "per_subject": {k: 100.0 * v for k, v in r["per_subject"].items()}}
                   for s, r in sets.items()} for m, sets in res["methods"].items()}
    return {"methods": methods, "default": res["default"], "unit": "%",
            "synthetic": res["synthetic"], "fit_on": "set1 (single1 block)"}


def _smallest(acc: dict | None, c: dict | None, subject: str) -> dict | None:
    """Merge one replay's ``min_clearance_mm`` into the cohort's: the smallest of each kind
    (arm - arm, arm - table/patient, either), with its pair and subject."""
    if not c or c.get("min") is None:
        return acc
    acc = dict(acc or {"min": None})
    for key, pair in (("min", "pair"), ("arm_arm", "arm_arm_pair"),
                      ("arm_environment", "arm_environment_pair")):
        v = c.get(key)
        if v is not None and (acc.get(key) is None or v < acc[key]):
            acc[key], acc[pair], acc[key + "_subject"] = v, c.get(pair), subject
    acc["subject"] = acc.get("min_subject")
    for k in ("active_cycles", "projected_cycles", "infeasible_cycles"):
        acc[k] = acc.get(k, 0) + int(c.get(k, 0))
    return acc


def tracking(quick: bool) -> dict:
    """RCM / tip error and limit violations over every subject's replay (default mapping)."""
    from footteleop.recording import read_recording
    from footteleop.teleop import Pipeline

    rcm, tip = [], []
    jl = vl = cycles = 0
    per = {}
    clear = None        # the smallest min_clearance_mm over the replays (with its subject)
    for f in _cohort(quick):
        rec = read_recording(f)
        pipe = Pipeline.from_recording(rec)          # model fitted on the whole set 1
        res = pipe.run(rec.subset(rec.t <= rec.t[0] + QUICK_REPLAY_S) if quick else rec)
        rep = res.report
        driving = res.reason == ""
        rcm.append(res.rcm_error)
        tip.append(res.tip_error[driving])
        jl += rep["joint_limit_violations"]
        vl += rep["velocity_limit_violations"]
        cycles += rep["cycles"]
        per[rec.subject] = {"cycles": rep["cycles"], "driving_fraction": float(driving.mean()),
                            "rcm_max_m": float(res.rcm_error.max()),
                            "tip_max_m": float(res.tip_error.max()),
                            "joint_limit_violations": rep["joint_limit_violations"],
                            "faults": rep["faults"],
                            "min_clearance_mm": rep.get("min_clearance_mm")}
        clear = _smallest(clear, rep.get("min_clearance_mm"), rec.subject)
    # summarize() takes ns and a scale; pass metres with scale 1e3 -> mm
    to_mm = lambda x: summarize(np.concatenate(x), scale=1e3, unit="mm").as_dict()  # noqa: E731
    return {"rcm_error_mm": to_mm(rcm), "tip_error_mm": to_mm(tip),
            "joint_limit_violations": int(jl), "velocity_limit_violations": int(vl),
            "cycles": int(cycles), "subjects": len(per), "per_subject": per,
            "min_clearance_mm": clear,
            "replay": f"first {QUICK_REPLAY_S:g} s of subject01" if quick else "whole recordings"}
