"""``footteleop reproduce``: the paper's section VI table on the whole (synthetic) cohort."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HELP = "reproduce the paper's accuracy table (kinematic vs ICA vs ours) on the synthetic cohort"

#: section VI / conclusion: mean +- sd over 10 subjects, sets 1-3
PAPER = {"kinematic": {"set1": (68, 16), "set2": (63, 19), "set3": (57, 13)},
         "ica": {"set1": (88, 6), "set2": (79, 12), "set3": (72, 10)}}
SETS = ("set1", "set2", "set3")


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="PATH", help="write the table as JSON")
    p.add_argument("--figures", metavar="DIR", help="write PNG figures into DIR")
    p.add_argument("--dir", metavar="DIR", help="folder of subjectKK.csv (default: shipped cohort)")


def _progress(i: int, n: int, label: str) -> None:
    w = 30
    k = int(w * i / n)
    sys.stderr.write(f"\r[{'#' * k}{'.' * (w - k)}] {i}/{n} {label:<12}")
    if i == n:
        sys.stderr.write("\n")
    sys.stderr.flush()


def run(args) -> int:
    from ..device import FootInterface
    from ..mapping import DEFAULT_MAPPING, MAPPINGS, fit_mapping
    from ..mapping.evaluation import evaluate_models, path_errors_by_code, split_blocks
    from ..paths import SUBJECTS_DIR
    from ..recording import read_recording

    folder = Path(args.dir) if args.dir else SUBJECTS_DIR
    files = sorted(folder.glob("subject*.csv"))
    if not files:
        from ..errors import RecordingError

        raise RecordingError(f"{folder}: no subject*.csv recordings; run 'footteleop simulate --cohort --out {folder}'")
    device = FootInterface.default()
    per = {m: {s: {} for s in SETS} for m in MAPPINGS}
    by_code = {m: {} for m in MAPPINGS}
    pe: dict = {}
    warns: dict = {m: 0 for m in MAPPINGS}
    keep: dict = {}
    synthetic = True
    for i, f in enumerate(files):
        _progress(i, len(files), f.stem)
        rec = read_recording(f)
        synthetic &= rec.synthetic
        blocks = split_blocks(rec, device)
        models = {m: fit_mapping(m, rec, device) for m in MAPPINGS}
        res = evaluate_models(models, blocks)
        codes = evaluate_models(models, blocks, by_code=True)
        for m in MAPPINGS:
            warns[m] += len(models[m].warnings)
            by_code[m][rec.subject] = codes[m]
            for s in SETS:
                per[m][s][rec.subject] = res[m].get(s, float("nan"))
        pe[rec.subject] = path_errors_by_code(blocks)
        if args.figures:
            keep[rec.subject] = (blocks, {m: models[m] for m in ("kinematic", "ica")})
    _progress(len(files), len(files), "done")
    doc = {"default": DEFAULT_MAPPING, "synthetic": synthetic, "n_subjects": len(files),
           "methods": {}, "paper": {m: {s: {"mean": v[0] / 100, "sd": v[1] / 100}
                                        for s, v in r.items()} for m, r in PAPER.items()},
           "ica_convergence_warnings": warns["ica"], "path_error_m": pe}
    for m in MAPPINGS:
        doc["methods"][m] = {}
        for s in SETS:
            a = np.array(list(per[m][s].values()), float)
            doc["methods"][m][s] = {"mean": float(np.nanmean(a)), "sd": float(np.nanstd(a, ddof=1)),
                                    "per_subject": per[m][s]}
    tag = "SYNTHETIC cohort (virtual subjects, docs/subjects.md)" if synthetic else "recorded cohort"
    print(f"Direction identification accuracy, {len(files)} subjects, {tag}")
    print(f"fit on set 1 (single1); default mapping: {DEFAULT_MAPPING} (ours); mean +- sd, %")
    print(f"{'method':<10} " + " ".join(f"{s + ' here':>13} {s + ' paper':>12}" for s in SETS))
    for m in MAPPINGS:
        row = []
        for s in SETS:
            r = doc["methods"][m][s]
            pp = PAPER.get(m, {}).get(s)
            row.append(f"{100 * r['mean']:6.1f} +- {100 * r['sd']:4.1f} "
                       + (f"{pp[0]:5d} +- {pp[1]:3d}" if pp else f"{'-':>12}"))
        print(f"{m:<10} " + " ".join(row))
    print(f"ICA convergence warnings: {warns['ica']} (over {len(files)} subjects x 4 DOFs)")
    E = {}
    for subj in pe.values():
        for c, e in subj.get("set1", {}).items():
            E.setdefault(c, []).append(e)
    order = sorted(E, key=lambda c: -np.mean(E[c]))
    print("foot-path error, set 1 (kinematic, mm): "
          + ", ".join(f"{c} {1000 * np.mean(E[c]):.1f}" for c in order))
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    if args.figures:
        from ..mapping.figures import write_figures

        for p in write_figures(Path(args.figures), doc, by_code, pe, keep):
            print(f"wrote {p}", file=sys.stderr)
    return 0
