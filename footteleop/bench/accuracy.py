"""``footteleop bench accuracy``: direction identification, RCM / tip tracking, joint limits.

- Direction identification accuracy (paper section VI: correct samples / samples with any
  non-zero DOF) per mapping method per data set (set1 = first single block, the calibration,
  i.e. training accuracy, with set1_loto leave-one-trial-out beside it; set2 = second single
  block; set3 = diagonals not calibrated on), mean +- sd over the cohort, computed as
  ``footteleop reproduce`` does (footteleop.mapping.cohort), beside the paper's figures: under
  the calibration scales first (what a live system has), the paper's per-block min-max second.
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
    """Per method, per data set: mean and sd (ddof 1) over subjects, percent, and per subject;
    "methods" under the calibration scales (live), "methods_block" under the paper's per-block
    min-max. set1 is training accuracy, set1_loto leave-one-trial-out (not in ``quick``)."""
    from footteleop.mapping.cohort import cohort_accuracy

    res = cohort_accuracy(_cohort(quick), normalise="calibration", loto=not quick)

    def pct(methods):
        return {m: {s: {"mean": 100.0 * r["mean"], "sd": 100.0 * r["sd"],
                        "n_subjects": len(r["per_subject"]),
                        "per_subject": {k: 100.0 * v for k, v in r["per_subject"].items()}}
                    for s, r in sets.items()} for m, sets in methods.items()}

    return {"methods": pct(res["by_normalisation"]["calibration"]), "normalise": "calibration",
            "methods_block": pct(res["by_normalisation"]["block"]), "protocols": res["protocols"],
            "default": res["default"], "unit": "%", "synthetic": res["synthetic"],
            "fit_on": "calibration data of each method's protocol (v1: set 1; v2: set 1 + 4 diagonals)"}


def tracking(quick: bool) -> dict:
    """RCM / tip error and limit violations over every subject's replay (default mapping)."""
    from footteleop.recording import read_recording
    from footteleop.teleop import Pipeline

    rcm, tip = [], []
    jl = vl = cycles = 0
    per = {}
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
                            "faults": rep["faults"]}
    # summarize() takes ns and a scale; pass metres with scale 1e3 -> mm
    to_mm = lambda x: summarize(np.concatenate(x), scale=1e3, unit="mm").as_dict()  # noqa: E731
    return {"rcm_error_mm": to_mm(rcm), "tip_error_mm": to_mm(tip),
            "joint_limit_violations": int(jl), "velocity_limit_violations": int(vl),
            "cycles": int(cycles), "subjects": len(per), "per_subject": per,
            "replay": f"first {QUICK_REPLAY_S:g} s of subject01" if quick else "whole recordings"}
