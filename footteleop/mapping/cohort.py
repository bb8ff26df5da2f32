"""Direction identification accuracy over a cohort: every method fitted on each subject's set 1.

The one loop behind ``footteleop reproduce`` and ``footteleop bench accuracy``. Per subject:
split the recording into its blocks (section V-B processing, ``evaluation.split_blocks``), fit
every mapping on set 1 (single1), score sets 1-3 (section VI). Accuracies are fractions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import RecordingError

#: section VI / conclusion: mean +- sd (%) over 10 subjects, sets 1-3
PAPER = {"kinematic": {"set1": (68, 16), "set2": (63, 19), "set3": (57, 13)},
         "ica": {"set1": (88, 6), "set2": (79, 12), "set3": (72, 10)}}
SETS = ("set1", "set2", "set3")


def cohort_files(folder: Path) -> list[Path]:
    files = sorted(Path(folder).glob("subject*.csv"))
    if not files:
        raise RecordingError(f"{folder}: no subject*.csv recordings; run "
                             f"'footteleop simulate --cohort --out {folder}'")
    return files


def cohort_accuracy(files, device=None, progress: Callable[[int, int, str], None] | None = None,
                    details: bool = False) -> dict:
    """{"methods": {m: {set: {"mean", "sd", "per_subject"}}}, "synthetic", "n_subjects",
    "default", "ica_convergence_warnings"}; with ``details`` also per-code accuracies
    ("by_code"), foot-path errors ("path_error_m") and, for figures, the blocks and the kinematic
    and ICA models per subject ("keep")."""
    from ..device import FootInterface
    from ..recording import read_recording
    from . import DEFAULT_MAPPING, MAPPINGS, fit_mapping
    from .evaluation import evaluate_models, path_errors_by_code, split_blocks

    device = FootInterface.default() if device is None else device
    per = {m: {s: {} for s in SETS} for m in MAPPINGS}
    by_code: dict = {m: {} for m in MAPPINGS}
    pe: dict = {}
    keep: dict = {}
    warns = 0
    synthetic = True
    for i, f in enumerate(files):
        if progress:
            progress(i, len(files), Path(f).stem)
        rec = read_recording(f)
        synthetic &= bool(rec.synthetic)
        blocks = split_blocks(rec, device)
        models = {m: fit_mapping(m, rec, device) for m in MAPPINGS}
        res = evaluate_models(models, blocks)
        warns += len(models["ica"].warnings) if "ica" in models else 0
        for m in MAPPINGS:
            for s in SETS:
                per[m][s][rec.subject] = res[m].get(s, float("nan"))
        if details:
            codes = evaluate_models(models, blocks, by_code=True)
            for m in MAPPINGS:
                by_code[m][rec.subject] = codes[m]
            pe[rec.subject] = path_errors_by_code(blocks)
            keep[rec.subject] = (blocks, {m: models[m] for m in ("kinematic", "ica")})
    if progress:
        progress(len(files), len(files), "done")
    methods = {}
    for m in MAPPINGS:
        methods[m] = {}
        for s in SETS:
            a = np.array(list(per[m][s].values()), float)
            methods[m][s] = {"mean": float(np.nanmean(a)),
                             "sd": float(np.nanstd(a, ddof=1)) if a.size > 1 else float("nan"),
                             "per_subject": per[m][s]}
    out = {"default": DEFAULT_MAPPING, "synthetic": synthetic, "n_subjects": len(files),
           "methods": methods, "ica_convergence_warnings": warns}
    if details:
        out.update(by_code=by_code, path_error_m=pe, keep=keep)
    return out
