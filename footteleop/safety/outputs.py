"""Output paths checked before a run, and reports written so that they survive the run.

``check_output(path, what)`` before the run: a path that is a folder (or a FIFO/device), a
parent that cannot be created or written are a one-line :class:`OutputError` at once, not a
traceback after a whole run. ``write_report(path, obj)``: JSON written to ``path.tmp`` then
renamed over ``path`` (a reader never sees half a report); a failure (a full disk) is one line.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from ..errors import OutputError


def check_output(path, what: str = "output") -> Path:
    """``path`` as a Path once it is writable as a regular file (parents created)."""
    p = Path(path)
    if p.exists() or p.is_symlink():
        try:
            mode = os.stat(p).st_mode
        except OSError as exc:
            raise OutputError(f"{p}: cannot use as the {what} ({exc.strerror})") from None
        if stat.S_ISDIR(mode):
            raise OutputError(f"{p}: is a folder; give a file path for the {what} "
                              f"(e.g. {p / ('run.json' if what == 'report' else 'run.csv')})")
        if not stat.S_ISREG(mode):
            raise OutputError(f"{p}: not a regular file (a FIFO or device); give a file path "
                              f"for the {what}")
        if not os.access(p, os.W_OK):
            raise OutputError(f"{p}: not writable; choose another path for the {what}")
        return p
    parent = p.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{p}: cannot create the folder {parent} for the {what} "
                          f"({exc.strerror})") from None
    if not parent.is_dir():
        raise OutputError(f"{p}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{p}: the folder {parent} is not writable; choose another path "
                          f"for the {what}")
    return p


def write_report(path, obj, default=str) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically (tmp + rename); OutputError on failure."""
    p = Path(path)
    tmp = p.with_name(p.name + f".{os.getpid()}.tmp")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "w") as fh:
            fh.write(json.dumps(obj, indent=1, default=default) + "\n")
        os.replace(tmp, p)
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise OutputError(f"{p}: cannot write the report ({exc.strerror})") from None
    return p
