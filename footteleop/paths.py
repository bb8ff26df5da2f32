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


#: The wheel's copy of the repo's robots/ (made at build time by setup.py).
INSTALLED_ROBOTS = PACKAGE_DIR / "data" / "robots"
#: An editable install (a clone): the repo's own robots/, the source of truth.
REPO_ROBOTS = PACKAGE_DIR.parent / "robots"


def robots_candidates() -> list[tuple[Path, str]]:
    """Where robots/ is looked for, in order, with why: ``$FOOTTELEOP_ROBOTS``, ``./robots`` of
    the current folder, the installed copy (a wheel's ``footteleop/data/robots``, or in an
    editable install the repo's ``robots/``)."""
    out = []
    env = os.environ.get("FOOTTELEOP_ROBOTS")
    if env:
        out.append((Path(env), "$FOOTTELEOP_ROBOTS"))
        return out          # an explicit choice: no silent fallback when it is wrong
    out.append((Path.cwd() / "robots", "./robots"))
    out.append((INSTALLED_ROBOTS if INSTALLED_ROBOTS.is_dir() else REPO_ROBOTS, "installed copy"))
    return out


def robots_dir() -> Path:
    """The robots/ folder: the first of :func:`robots_candidates` that is a folder."""
    cands = robots_candidates()
    for path, _ in cands:
        if path.is_dir():
            return path
    where = ", ".join(f"{why} {path}" for path, why in cands)
    raise ConfigError(
        f"robots folder not found (looked at {where}): set FOOTTELEOP_ROBOTS to a folder with "
        "scene.toml, teleop.toml and foot_interface.toml, or reinstall footteleop"
    )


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
