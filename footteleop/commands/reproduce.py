"""``footteleop reproduce``: the paper's section VI table on the whole (synthetic) cohort."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..mapping.cohort import PAPER, SETS

HELP = "reproduce the paper's accuracy table (kinematic vs ICA vs ours) on the synthetic cohort"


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
    from ..mapping import MAPPINGS
    from ..mapping.cohort import cohort_accuracy, cohort_files
    from ..outputs import output_dir, output_file
    from ..paths import SUBJECTS_DIR

    # outputs first: a bad path fails now, not after the whole cohort
    out_json = output_file(args.json, "--json") if args.json else None
    out_fig = output_dir(args.figures, "--figures") if args.figures else None
    folder = Path(args.dir) if args.dir else SUBJECTS_DIR
    files = cohort_files(folder)
    res = cohort_accuracy(files, progress=_progress, details=True)
    synthetic, warns, pe = res["synthetic"], res["ica_convergence_warnings"], res["path_error_m"]
    doc = {k: res[k] for k in ("default", "synthetic", "n_subjects", "methods")}
    doc.update(paper={m: {s: {"mean": v[0] / 100, "sd": v[1] / 100} for s, v in r.items()}
                      for m, r in PAPER.items()},
               ica_convergence_warnings=warns, path_error_m=pe)
    tag = "SYNTHETIC cohort (virtual subjects, docs/subjects.md)" if synthetic else "recorded cohort"
    print(f"Direction identification accuracy, {len(files)} subjects, {tag}")
    print(f"fit on set 1 (single1); default mapping: {res['default']} (ours); mean +- sd, %")
    print(f"{'method':<10} " + " ".join(f"{s + ' here':>13} {s + ' paper':>12}" for s in SETS))
    for m in MAPPINGS:
        row = []
        for s in SETS:
            r = doc["methods"][m][s]
            pp = PAPER.get(m, {}).get(s)
            row.append(_mean_sd(r, doc["n_subjects"])
                       + (f"{pp[0]:5d} +- {pp[1]:3d}" if pp else f"{'-':>12}"))
        print(f"{m:<10} " + " ".join(row))
    print(f"ICA convergence warnings: {warns} (over {len(files)} subjects x 4 DOFs)")
    E = {}
    for subj in pe.values():
        for c, e in subj.get("set1", {}).items():
            E.setdefault(c, []).append(e)
    order = sorted(E, key=lambda c: -np.mean(E[c]))
    print("foot-path error, set 1 (kinematic, mm): "
          + ", ".join(f"{c} {1000 * np.mean(E[c]):.1f}" for c in order))
    if out_json is not None:
        out_json.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {out_json}", file=sys.stderr)
    if out_fig is not None:
        from ..mapping.figures import write_figures

        for p in write_figures(out_fig, doc, res["by_code"], pe, res["keep"]):
            print(f"wrote {p}", file=sys.stderr)
    return 0


def _mean_sd(r: dict, n: int) -> str:
    """"mean +- sd" in %, or "mean (n=1)" where one subject has no spread (never "+- nan")."""
    if n < 2 or r["sd"] != r["sd"]:
        return f"{100 * r['mean']:6.1f}  (n={n}) "
    return f"{100 * r['mean']:6.1f} +- {100 * r['sd']:4.1f} "
