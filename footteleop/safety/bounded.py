"""Bounded reading of user files: regular files only, lengths and numbers within limits.

Every reader of a user-supplied file (recordings, subject models) goes through these, so a FIFO
never hangs a reader (``stat.S_ISREG`` is checked *before* opening), a 200 MB one-line file is
refused after MAX_LINE bytes (memory bounded by the limit, not the file), and numbers are plain
decimals: Python's ``float()`` also takes ``5_6`` (= 56.0), ``" 1e3 "`` and 5000-digit strings,
which a recording must not (docs/recording-format.md).
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

#: longest line of a text recording (bytes, without the newline)
MAX_LINE = 4096
#: bytes in one '# key: value' metadata line of a recording (a generator's parameters)
MAX_META_LINE = 65536
#: longest number in a text field (characters): 17 significant digits, sign, point, exponent
MAX_NUMBER = 40
#: largest subject-model JSON (bytes) and its deepest nesting
MAX_MODEL_BYTES = 16 << 20
MAX_JSON_DEPTH = 64

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:nan|inf|infinity)",
                     re.IGNORECASE)
_INT = re.compile(r"[+-]?\d+")


def kind_of(mode: int) -> str:
    """A file type's name for messages: "a folder", "a FIFO", "a device", ..."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def regular_file(path, what: str, error, max_bytes: int | None = None) -> Path:
    """``path`` when it is an existing regular file (at most ``max_bytes``); else ``error``
    (an exception class) with one line: missing, or what it is instead."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error(f"{p}: {what} not found") from None
    except OSError as exc:
        raise error(f"{p}: cannot read the {what} ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{p}: is {kind_of(st.st_mode)}, not a {what} file")
    if max_bytes is not None and st.st_size > max_bytes:
        raise error(f"{p}: {st.st_size} bytes, more than a {what} can be "
                    f"({max_bytes} bytes at most)")
    return p


def parse_float(s: str) -> float | None:
    """A plain decimal number (``-1.5``, ``2e-3``, ``nan``) of at most MAX_NUMBER characters,
    else None. No underscores, no spaces inside, no hex."""
    if len(s) > MAX_NUMBER or not _NUMBER.fullmatch(s):
        return None
    return float(s)


def parse_int(s: str) -> int | None:
    """Plain decimal digits with an optional sign, at most MAX_NUMBER characters, else None."""
    if len(s) > MAX_NUMBER or not _INT.fullmatch(s):
        return None
    return int(s)


def json_depth_ok(text: str, limit: int = MAX_JSON_DEPTH) -> int | None:
    """None when the nesting of brackets in JSON ``text`` stays within ``limit``, else the
    1-based line where it first exceeds it (strings are skipped; linear time, no recursion)."""
    depth = 0
    line = 1
    in_str = esc = False
    for ch in text:
        if ch == "\n":
            line += 1
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
            continue
        if ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            if depth > limit:
                return line
        elif ch in "]}":
            depth -= 1
    return None


#: most samples a time grid may have (resampling, a replay's control cycles): 1e7 = 2.8 h at
#: 1 kHz; checked *before* allocating (a time jump to 1e12 s asked for 7 PiB)
MAX_GRID = 10_000_000


def check_grid(span: float, rate: float, where: str, error) -> int:
    """The number of grid points ``floor(span rate) + 1``, or ``error`` when it is not finite
    or over MAX_GRID (a recording with an absurd time span)."""
    n = span * rate
    if not (n == n and 0 <= n < MAX_GRID):
        raise error(f"{where}: a time span of {span:.6g} s at {rate:.6g} Hz is {n:.3g} samples, "
                    f"over the limit of {MAX_GRID:.0e}; check the recording's t column for a "
                    "time jump")
    return int(n + 1e-9) + 1
