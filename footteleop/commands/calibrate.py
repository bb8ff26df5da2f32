"""``footteleop calibrate``: the paper's calibration session (section V-A), guided, recorded,
fitted and saved (docs/live.md).

Examples::

    footteleop calibrate --input serial:///dev/ttyUSB0?format=binary --subject s01 -o s01.json
    footteleop emulate --sim subject03 --to udp://127.0.0.1:9870 &
    footteleop calibrate --input udp://127.0.0.1:9870 --subject subject03 -o s03.json --record s03.csv
"""

from __future__ import annotations

import sys

from ..errors import InputError

HELP = ("guided calibration session (F, B, L, R, TU, TD, LT, RT x 3; --protocol v2 adds 4 diagonals x 3), "
        "recorded, subject model fitted and saved")


def configure(p) -> None:
    p.add_argument("--input", required=True, metavar="URI",
                   help="udp://127.0.0.1:9870 | serial:///dev/ttyUSB0?format=binary | sim:subject03")
    p.add_argument("--subject", required=True, metavar="ID", help="subject id (saved in the model)")
    p.add_argument("-o", "--output", required=True, metavar="MODEL.json", help="subject model file")
    p.add_argument("--record", metavar="PATH",
                   help="also write the labelled session (CSV v1), flushed every sample")
    p.add_argument("--mapping", default=None, metavar="NAME",
                   help="mapping method to fit (default: ours)")
    p.add_argument("--protocol", choices=("v1", "v2"), default="v1",
                   help="v1: the paper's 8 directions x 3 (default); v2: then 4 diagonals x 3 "
                        "(RF, LB, LTU, FTD), which our default mapping uses for combined motions")
    p.add_argument("--input-rate", type=float, default=None, metavar="HZ",
                   help="device sample rate (default: measured from the device clock)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="give up after S seconds (default: no limit)")
    p.add_argument("--stall", type=float, default=2.0, metavar="S",
                   help="give up after S seconds without a sample (default 2)")


def run(args) -> int:
    from ..calibration import ProgressDisplay, fit_session, run_session
    from ..device import FootInterface
    from ..input import open_input
    from ..mapping import DEFAULT_MAPPING, resolve_name

    resolve_name(args.mapping or DEFAULT_MAPPING)      # fail before the session, not after
    if args.timeout is not None and not args.timeout > 0:
        raise InputError(f"--timeout must be > 0 s, got {args.timeout}")
    synthetic = args.input.startswith("sim:")
    from ..mapping.protocol import V2_DIAGONALS

    what = "single1" if args.protocol == "v1" else "single1 + diagonals " + " ".join(V2_DIAGONALS)
    meta = {"subject": args.subject, "source": args.input, "session": f"calibration ({what})",
            "protocol": args.protocol}
    if synthetic:
        meta["synthetic"] = "true"
    src = open_input(args.input)
    recorders = []

    def opener(fs):
        if not args.record:
            return None
        from ..teleop.live import LiveRecorder

        recorders.append(LiveRecorder(args.record, {**meta, "sample_rate_hz": f"{fs:g}"}))
        return recorders[-1]

    n = "8 directions x 3 trials" + ("" if args.protocol == "v1" else " + 4 diagonals x 3")
    print(f"calibrate: subject {args.subject} on {args.input}: {n} (protocol {args.protocol}); "
          "follow the cues (rest at home first)", file=sys.stderr, flush=True)
    try:
        with src:
            session = run_session(src, fs=args.input_rate, open_recorder=opener,
                                  display=ProgressDisplay(), stall_s=args.stall,
                                  max_s=args.timeout, meta=meta, protocol=args.protocol)
    finally:
        for r in recorders:
            r.close()
    rec = session.recording()
    device = FootInterface.default()
    model = fit_session(rec, args.mapping, device, protocol=args.protocol)
    model.info.update({"subject": args.subject, "source": args.input,
                       "calibration_samples": len(rec), "sample_rate_hz": session.fs,
                       "movements": len(session.movements), "bumps": session.bumps,
                       "synthetic": synthetic})
    path = model.save(args.output)
    print(f"calibrate: {len(session.movements)} movements, {len(rec)} samples at "
          f"{session.fs:g} Hz; {model.name} model saved to {path}", file=sys.stderr)
    return 0
