"""``footteleop evaluate``: fit on single1, direction accuracy on sets 1-3 for every method."""

from __future__ import annotations

import argparse
import json
import sys

HELP = "fit the mappings on a recording's single1 block and report direction accuracy (sets 1-3)"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", help="recording CSV (bare names find the shipped cohort)")
    p.add_argument("--method", help="one mapping (kinematic, ica, ridge/ours); default: all")
    p.add_argument("--json", metavar="PATH", help="write the results as JSON")
    p.add_argument("--normalise", choices=("block", "calibration"), default="block",
                   help="min-max per block (the paper, default) or the calibration scales")


def evaluate_recording(rec, methods, device, normalise="block") -> tuple[dict, dict]:
    from ..mapping import fit_mapping
    from ..mapping.evaluation import evaluate_models, split_blocks

    blocks = split_blocks(rec, device)
    models = {m: fit_mapping(m, rec, device) for m in methods}
    return evaluate_models(models, blocks, normalise), models


def run(args) -> int:
    from ..device import FootInterface
    from ..errors import RecordingError
    from ..mapping import DEFAULT_MAPPING, MAPPINGS, resolve_name
    from ..outputs import output_file
    from ..recording import read_recording

    out = output_file(args.json, "--json") if args.json else None   # before the work
    rec = read_recording(args.recording)
    if not rec.labelled or "single1" not in set(rec.block):
        raise RecordingError(f"{rec.path}: needs a labelled protocol recording with a single1 block")
    methods = [resolve_name(args.method)] if args.method else list(MAPPINGS)
    res, models = evaluate_recording(rec, methods, FootInterface.default(), args.normalise)
    tag = "synthetic data" if rec.synthetic else "recorded data"
    which = (f"method {methods[0]}" if args.method
             else f"every method; default mapping: {DEFAULT_MAPPING} (ours)")
    print(f"subject {rec.subject} ({tag}); fit on single1; {which}")
    print(f"{'method':<10} {'set1':>6} {'set2':>6} {'set3':>6}")
    for m, r in res.items():
        print(f"{m:<10} " + " ".join(f"{100 * r.get(s, float('nan')):5.1f}%" for s in ("set1", "set2", "set3")))
        for w in models[m].warnings:
            print(f"  warning ({m}): {w}")
    if args.json:
        doc = {"subject": rec.subject, "default": DEFAULT_MAPPING, "synthetic": rec.synthetic,
               "normalise": args.normalise, "methods": res,
               "warnings": {m: models[m].warnings for m in models}}
        out.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"evaluate: wrote {out}", file=sys.stderr)
    return 0
