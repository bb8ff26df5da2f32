"""Plugins by entry point: URI schemes (``footteleop.inputs``) and mappings (``footteleop.mappings``).

A package adds an input or a mapping without changing footteleop, in its own pyproject.toml::

    [project.entry-points."footteleop.inputs"]
    myscheme = "mypkg.source:MySource"        # open_input("myscheme://...") -> MySource

    [project.entry-points."footteleop.mappings"]
    mymap = "mypkg.mapping:MyMapping"          # --mapping mymap, fit_mapping("mymap", ...)

footteleop's own schemes and mappings register the same way (its pyproject.toml). Built-ins
also come from the in-code tables (``footteleop.input.openers.BUILTIN``,
``footteleop.mapping.MAPPINGS``), so an editable install made from an older checkout, whose
installed metadata lacks the entry points, still finds them. One name offered by two
distributions is an error naming both (uninstall one); the first copy of one distribution wins.
Entry points are loaded (imported) only when their name is used.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from typing import Any, Callable

from .errors import ConfigError

INPUTS = "footteleop.inputs"
MAPPINGS = "footteleop.mappings"
#: the distribution of the built-ins
OWN = "footteleop"


def _norm(dist: str) -> str:
    return dist.lower().replace("_", "-").replace(".", "-")


@dataclass
class Plugin:
    """One registered name: where it comes from and how to load it."""

    name: str
    dist: str                       # distribution that registered it ("footteleop": built-in)
    value: str                      # "module:attr"
    _load: Callable[[], Any]
    _obj: Any = None
    conflict: str = ""              # set when a second distribution registers the same name

    def load(self) -> Any:
        if self.conflict:
            raise ConfigError(self.conflict)
        if self._obj is None:
            try:
                self._obj = self._load()
            except Exception as exc:    # noqa: BLE001 - a broken plugin is a one-line error
                raise ConfigError(f"plugin {self.name!r} of {self.dist} ({self.value}) failed to "
                                  f"load ({type(exc).__name__}: {exc}); reinstall or uninstall "
                                  f"{self.dist}") from None
        return self._obj


def _entry_points(group: str):
    try:
        return list(metadata.entry_points(group=group))
    except Exception:   # noqa: BLE001 - broken metadata elsewhere must not take the CLI down
        return []


def plugins(group: str, builtins: dict[str, Any] | None = None) -> dict[str, Plugin]:
    """name -> :class:`Plugin` of every registered entry of ``group``, built-ins included.

    ``builtins``: the in-code table (name -> object) of footteleop's own entries; its names count
    as footteleop's even when the installed metadata lacks them. A name two different
    distributions register is kept with ``conflict`` set: loading it raises ConfigError naming
    both (other names keep working).
    """
    found: dict[str, Plugin] = {}
    for name, obj in (builtins or {}).items():
        found[name] = Plugin(name, OWN, f"{getattr(obj, '__module__', '?')}:"
                             f"{getattr(obj, '__qualname__', name)}", lambda o=obj: o, obj)
    for ep in _entry_points(group):
        dist = getattr(getattr(ep, "dist", None), "name", None) or "an unknown distribution"
        old = found.get(ep.name)
        if old is not None:
            if _norm(old.dist) == _norm(dist):
                continue        # footteleop's own (table first) or a second copy of one dist
            old.conflict = old.conflict or (
                f"{group}: {ep.name!r} is registered by both {old.dist} ({old.value}) and "
                f"{dist} ({ep.value}); uninstall one of them")
            continue
        found[ep.name] = Plugin(ep.name, dist, ep.value, ep.load)
    return found


def lookup(group: str, name: str, builtins: dict[str, Any] | None = None) -> Any | None:
    """The loaded object registered as ``name`` in ``group``, or None."""
    p = plugins(group, builtins).get(name)
    return None if p is None else p.load()
