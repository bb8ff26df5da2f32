"""Output paths checked before the work starts: a long run must not end in an unwritable path.

:func:`output_file` and :func:`output_dir` create the missing parent folders (or the folder)
at once and raise :class:`~footteleop.errors.OutputError` (one line: which option, which path,
what to do) when the path is a folder where a file is wanted, a file where a folder is wanted,
or not writable. Every command calls them on its output options before computing anything.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from .errors import OutputError


def output_file(path, flag: str) -> Path:
    """``path`` ready to be written as a file (its folder created); OutputError if it cannot."""
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"{flag} {p}: is a folder; give a file path, e.g. {p / 'out.json'}")
    if p.exists() and not stat.S_ISREG(os.stat(p).st_mode):
        raise OutputError(f"{flag} {p}: not a regular file (a FIFO or device); give a file path")
    _make_dir(p.parent if str(p.parent) else Path("."), flag, p)
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{flag} {p}: file is not writable; give another path")
    return p


def output_dir(path, flag: str) -> Path:
    """``path`` as an existing, writable folder (created); OutputError if it cannot be."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{flag} {p}: is a file; give a folder path")
    _make_dir(p, flag, p)
    return p


def write_json(path, obj, default=str) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically (``path.PID.tmp`` then rename: a reader never
    sees half a report); OutputError (one line) on failure, e.g. a full disk."""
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


def _make_dir(d: Path, flag: str, p: Path) -> None:
    try:
        d.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{flag} {p}: {_first_file(d)} is a file, not a folder; "
                          "give another path") from None
    except OSError as exc:
        raise OutputError(f"{flag} {p}: cannot create the folder {d} ({exc.strerror}); "
                          "give another path") from None
    if not os.access(d, os.W_OK | os.X_OK):
        raise OutputError(f"{flag} {p}: folder {d} is not writable; give another path")


def _first_file(d: Path) -> Path:
    for q in [d, *d.parents]:
        if q.exists() and not q.is_dir():
            return q
    return d
