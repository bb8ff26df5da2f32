"""``footteleop simulate``: synthetic recordings of virtual subjects (footteleop.subjects)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import FootTeleopError

HELP = "simulate virtual subjects through the paper's protocol (synthetic recordings)"


def configure(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--cohort", nargs="?", const="v1", choices=("v1", "v2"),
                   help="regenerate subject01.csv ... subject10.csv of cohort v1 (default) or v2 "
                        "(bit for bit the shipped files)")
    g.add_argument("--subject-seed", type=int, metavar="N", help="a new subject drawn with seed N")
    g.add_argument("--params", metavar="JSON", help="a subject from a SubjectParams JSON file")
    p.add_argument("--out", required=True, metavar="PATH",
                   help="output folder (--cohort) or CSV file (one subject)")
    p.add_argument("--subject", metavar="ID", help="subject id written in the metadata")


def run(args) -> int:
    from ..recording import write_recording
    from ..subjects import SubjectParams, draw_params, simulate, write_cohort

    out = Path(args.out)
    if args.cohort:
        if out.exists() and not out.is_dir():
            raise FootTeleopError(f"{out}: --cohort needs a folder for --out")
        if args.cohort == "v2":
            from ..subjects.v2 import write_cohort_v2

            paths = write_cohort_v2(out)
        else:
            paths = write_cohort(out)
        for path in paths:
            print(f"wrote {path} (synthetic)", file=sys.stderr)
        return 0
    if args.params:
        try:
            params = SubjectParams.from_dict(json.loads(Path(args.params).read_text()), args.params)
        except (OSError, ValueError, TypeError) as exc:
            raise FootTeleopError(f"{args.params}: cannot read subject parameters ({exc})") from None
    else:
        params = draw_params(args.subject_seed, subject=args.subject or f"seed{args.subject_seed}")
    if args.subject:
        params.subject = args.subject
    if out.is_dir():
        out = out / f"{params.subject}.csv"
    write_recording(out, simulate(params))
    print(f"wrote {out} (synthetic, seed {params.seed})", file=sys.stderr)
    return 0
