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
    from footteleop.paths import SUBJECTS_DIR

    files = sorted(SUBJECTS_DIR.glob("subject*.csv"))
    if not files:
        from footteleop.errors import RecordingError

        raise RecordingError(f"{SUBJECTS_DIR}: no subject*.csv; run 'footteleop simulate --cohort'")
    return files[:1] if quick else files


def paper_accuracy() -> dict:
    """The paper's table (section VI), percent: {method: {set: (mean, sd)}}."""
    from footteleop.commands.reproduce import PAPER

    return {m: {s: [float(v[0]), float(v[1])] for s, v in sets.items()} for m, sets in PAPER.items()}


def direction_accuracy(quick: bool) -> dict:
    """Per method, per data set: mean and sd (ddof 1) over subjects, percent, and per subject."""
    from footteleop.commands.reproduce import SETS
    from footteleop.device import FootInterface
    from footteleop.mapping import DEFAULT_MAPPING, MAPPINGS, fit_mapping
    from footteleop.mapping.evaluation import evaluate_models, split_blocks
    from footteleop.recording import read_recording

    device = FootInterface.default()
    per = {m: {s: {} for s in SETS} for m in MAPPINGS}
    synthetic = True
    files = _cohort(quick)
    for f in files:
        rec = read_recording(f)
        synthetic &= bool(rec.synthetic)
        blocks = split_blocks(rec, device)
        res = evaluate_models({m: fit_mapping(m, rec, device) for m in MAPPINGS}, blocks)
        for m in MAPPINGS:
            for s in SETS:
                per[m][s][rec.subject] = 100.0 * res[m].get(s, float("nan"))
    methods = {}
    for m in MAPPINGS:
        methods[m] = {}
        for s in SETS:
            a = np.array(list(per[m][s].values()), float)
            methods[m][s] = {"mean": float(np.nanmean(a)),
                             "sd": float(np.nanstd(a, ddof=1)) if a.size > 1 else float("nan"),
                             "n_subjects": int(a.size), "per_subject": per[m][s]}
    return {"methods": methods, "default": DEFAULT_MAPPING, "unit": "%", "synthetic": synthetic,
            "fit_on": "set1 (single1 block)"}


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
