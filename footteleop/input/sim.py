"""``sim:``: a virtual subject streamed live (footteleop.subjects), when that package exists."""

from __future__ import annotations

from ..errors import InputError


def open_sim(uri: str, spec: str = "", **opts):
    try:
        import footteleop.subjects  # noqa: F401
    except ModuleNotFoundError:
        raise InputError(f"{uri!r}: the virtual subject simulator (footteleop.subjects) is not "
                         "available yet; use replay:subject09.csv instead") from None
    raise InputError(f"{uri!r}: sim: is not wired to footteleop.subjects yet; "
                     "use replay:subject09.csv instead")
