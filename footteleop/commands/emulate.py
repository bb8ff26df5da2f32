"""``footteleop emulate``: play a recording (or a virtual subject) as the foot interface would.

Examples::

    footteleop emulate --replay subject09.csv --to udp://127.0.0.1:9870 --rate 1000
    footteleop emulate --replay subject09.csv --to pty --format ascii --loop
    footteleop emulate --replay subject09.csv --to lsl://footteleop

Wire formats: docs/wire-formats.md. Frames are paced on time.perf_counter (exact rate limiter).
"""

from __future__ import annotations

import sys
import time

from ..errors import InputError

HELP = "stream a recording as the foot interface would (UDP, serial pty, LSL) for hardware-in-the-loop tests"


def configure(p) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--replay", metavar="CSV",
                     help="recording to play (path, or a shipped name like subject09.csv)")
    src.add_argument("--sim", nargs="?", const="subject09", metavar="SUBJECT",
                     help="stream a virtual subject (synthetic; default subject09) through the "
                          "paper's protocol instead of a recording")
    p.add_argument("--seed", type=int, default=None,
                   help="with --sim: draw the virtual subject from the cohort population with this seed")
    p.add_argument("--to", required=True, metavar="URI",
                   help="udp://127.0.0.1:9870 | pty | serial:///dev/ttyX?baud=921600 | lsl://NAME")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ",
                   help="output rate; forces are linearly interpolated (default 1000)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds (default: end of recording, or never with --loop)")
    p.add_argument("--loop", action="store_true", help="start over at the end of the recording")
    p.add_argument("--format", choices=("ascii", "binary"), default=None,
                   help="serial/pty framing (default binary)")
    p.add_argument("--restart-after", type=float, default=None, metavar="S",
                   help="simulate a device reboot after S s: seq and clock restart at 0 with a "
                        "new session id (the host recognises the restart by it)")
    p.add_argument("--restart-gap", type=float, default=0.0, metavar="S",
                   help="with --restart-after: the reboot is silent this long (default 0)")
    p.add_argument("--no-session", action="store_true",
                   help="send version-1 frames without a session id (a restart is then "
                        "accepted only after a silence longer than the host's watchdog)")
    p.add_argument("--link", metavar="PATH",
                   help="with --to pty: also create a symlink PATH to the pty (stable path)")


def run(args) -> int:
    from ..input.emulator import Emulator
    from ..input.replay import load_forces
    from ..input.sim import simulate_forces

    if args.duration is not None and not args.duration > 0:
        raise InputError(f"--duration must be > 0 s, got {args.duration}")
    if args.restart_after is not None and not args.restart_after > 0:
        raise InputError(f"--restart-after must be > 0 s, got {args.restart_after}")
    if not args.restart_gap >= 0:
        raise InputError(f"--restart-gap must be >= 0 s, got {args.restart_gap}")
    if args.sim:
        t, forces, _ = simulate_forces(args.sim, args.seed)
        what = f"virtual {args.sim} (synthetic)"
    else:
        t, forces = load_forces(args.replay)
        what = args.replay
    em = Emulator(t, forces, args.to, rate=args.rate, duration=args.duration, loop=args.loop,
                  format=args.format, link=args.link,
                  session=False if args.no_session else None,
                  restart_after=args.restart_after, restart_gap=args.restart_gap)
    em.start()
    where = em.path or args.to
    print(f"emulate: {what} -> {where} at {args.rate:g} Hz"
          f"{' (looping)' if args.loop else ''}; epoch perf_counter={em_epoch(em):.6f} s; "
          "Ctrl-C to stop", flush=True)
    if em.path:
        print(em.path, flush=True)
        if args.link:
            print(args.link, flush=True)
    interrupted = False
    try:
        while not em.wait(0.5):
            pass
    except KeyboardInterrupt:
        interrupted = True
    finally:
        em.stop()
    print(f"emulate: sent {em.sent}, dropped {em.dropped} (receiver not draining), "
          f"pacing slips {em.slips}, restarts {em.restarts}", file=sys.stderr)
    if interrupted:
        from ..cli import EXIT_INTERRUPTED

        return EXIT_INTERRUPTED
    return 0


def em_epoch(em, wait: float = 1.0) -> float:
    """The emulator's device-clock epoch (perf_counter s), once its thread has set it."""
    end = time.perf_counter() + wait
    while em.epoch is None and time.perf_counter() < end:
        time.sleep(0.001)
    return em.epoch or float("nan")
