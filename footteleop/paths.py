"""Where the project's files live: robots/ configs and the shipped (synthetic) recordings."""

from __future__ import annotations

import os
from pathlib import Path

from .errors import ConfigError, RecordingError

PACKAGE_DIR = Path(__file__).resolve().parent
#: The shipped synthetic cohort, subject01.csv ... subject10.csv (see docs/subjects.md).
SUBJECTS_DIR = PACKAGE_DIR / "data" / "subjects"
#: The shipped synthetic cohort v2 (leg and foot model on a unit within tolerance, docs/subjects.md).
SUBJECTS_V2_DIR = PACKAGE_DIR / "data" / "subjects_v2"


def robots_dir() -> Path:
    """The robots/ folder: $FOOTTELEOP_ROBOTS, else next to the package (editable install)."""
    env = os.environ.get("FOOTTELEOP_ROBOTS")
    path = Path(env) if env else PACKAGE_DIR.parent / "robots"
    if not path.is_dir():
        raise ConfigError(
            f"robots folder not found at {path}: install from a clone with 'pip install -e .' "
            "or set FOOTTELEOP_ROBOTS to the repo's robots/ folder"
        )
    return path


def robot_file(name: str) -> Path:
    """A file in robots/ by name (or an explicit path)."""
    p = Path(name)
    if p.is_file():
        return p
    q = robots_dir() / name
    if not q.is_file():
        raise ConfigError(f"config file {name!r} not found (looked in . and {robots_dir()})")
    return q


def resolve_recording(name: str | os.PathLike) -> Path:
    """A recording by path, or by bare name among the shipped subjects (``subject09.csv``)."""
    p = Path(name)
    if p.is_file():
        return p
    q = SUBJECTS_DIR / p.name
    if p.parent == Path(".") and q.is_file():
        return q
    raise RecordingError(
        f"{name}: recording not found (looked in . and {SUBJECTS_DIR}); "
        "give a path to a CSV in the footteleop recording format"
    )
