"""One validated schema for every configuration and model file, checked before anything moves.

A schema is a :class:`Table` of typed fields. ``check(doc, schema, where)`` walks a parsed
document (TOML or JSON) and raises a one-line error (:class:`~footteleop.errors.ConfigError`
for robots/*.toml, :class:`~footteleop.errors.ModelError` for subject models) naming the file,
the ``[table] key``, the bad value and what is allowed::

    robots/scene.toml: [ik] velocity_scale = -1.0: must be a number in (0, 1] (fraction)
    robots/scene.toml: [instrument] unknown key 'shaft_lenght' (did you mean 'shaft_length'?)

Every field is typed (a TOML ``true`` is not a number, ``"abc"`` is not a vector), every number
finite (NaN and inf are refused everywhere) and ranged (open or closed bounds, in the file's
units, which the field names: ``unit="deg"`` means the file's value is in degrees), pairs
``[lo, hi]`` ordered (lo < hi), and unknown keys are errors with a 'did you mean' from
:func:`difflib.get_close_matches`. The loaders keep their dataclasses and SI conversion; the
schemas (``SCENE``, ``TELEOP``, ``FOOT_INTERFACE`` in :mod:`footteleop.schemas`; the model ones
beside their loaders) sit in front of them. Cross-field rules that need more than one key or
the robot model (a position margin below half the joint range) stay in the loaders, with the
same message shape.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .errors import ConfigError

#: values longer than this are cut in messages (a message stays one short line)
_REPR_MAX = 60


class SchemaError(Exception):
    """Internal: a field's complaint, before the file and key are put in front of it."""


def show(value: Any) -> str:
    """repr(value), cut to a short single line."""
    try:
        r = repr(value)
    except Exception:  # noqa: BLE001 - a repr must never raise out of an error message
        r = f"<{type(value).__name__}>"
    return r if len(r) <= _REPR_MAX else r[: _REPR_MAX - 3] + "..."


def _bounds_text(lo, hi, lo_open, hi_open) -> str:
    if lo is None and hi is None:
        return "finite"
    if hi is None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if lo is None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _number(v: Any) -> float:
    """A finite float from an int/float (not bool), else SchemaError."""
    if isinstance(v, np.generic) and not isinstance(v, np.bool_):
        v = v.item()                          # NumPy scalars from dicts built in code
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SchemaError("not a number")
    try:
        x = float(v)
    except OverflowError:
        raise SchemaError("not finite") from None
    if not math.isfinite(x):
        raise SchemaError("not finite")
    return x


@dataclass(frozen=True)
class Num:
    """A finite number (int or float; bool refused) within optional bounds, in ``unit``."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    integer: bool = False
    required: bool = False

    def allowed(self) -> str:
        kind = "integer" if self.integer else "number"
        b = _bounds_text(self.lo, self.hi, self.lo_open, self.hi_open)
        u = f" ({self.unit})" if self.unit else ""
        return f"a finite {kind}{u}" if b == "finite" else f"a{'n' if self.integer else ''} {kind} {b}{u}"

    def inside(self, x: float) -> bool:
        if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
            return False
        if self.hi is not None and (x > self.hi or (self.hi_open and x == self.hi)):
            return False
        return True

    def check(self, v: Any) -> float:
        try:
            x = _number(v)
        except SchemaError:
            raise SchemaError(f"must be {self.allowed()}") from None
        if self.integer and not (isinstance(v, int) or x.is_integer()):
            raise SchemaError(f"must be {self.allowed()}")
        if not self.inside(x):
            raise SchemaError(f"must be {self.allowed()}")
        return x


@dataclass(frozen=True)
class Bool:
    required: bool = False

    def allowed(self) -> str:
        return "true or false"

    def check(self, v: Any) -> bool:
        if not isinstance(v, bool):
            raise SchemaError("must be true or false")
        return v


@dataclass(frozen=True)
class Str:
    """A string; ``choices`` restricts it (with a 'did you mean'); ``max_len`` bounds it."""

    choices: tuple[str, ...] | None = None
    required: bool = False
    max_len: int = 4096
    nonempty: bool = True

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        return "a string"

    def check(self, v: Any) -> str:
        if not isinstance(v, str):
            raise SchemaError(f"must be {self.allowed()}")
        if len(v) > self.max_len or (self.nonempty and not v.strip()):
            raise SchemaError(f"must be a non-empty string of at most {self.max_len} characters")
        if self.choices is not None and v not in self.choices:
            close = difflib.get_close_matches(v, self.choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SchemaError(f"must be {self.allowed()}{hint}")
        return v


@dataclass(frozen=True)
class Vec:
    """A list of ``n`` numbers (any length >= ``min_n`` when n is None), each in ``item``."""

    n: int | None = 3
    item: Num = Num()
    nonzero: bool = False
    min_n: int = 1
    max_n: int = 64
    required: bool = False

    def allowed(self) -> str:
        count = f"{self.n}" if self.n is not None else f"{self.min_n} to {self.max_n}"
        b = _bounds_text(self.item.lo, self.item.hi, self.item.lo_open, self.item.hi_open)
        u = f" ({self.item.unit})" if self.item.unit else ""
        nz = ", not all zero" if self.nonzero else ""
        return f"a list of {count} finite numbers{'' if b == 'finite' else ' ' + b}{u}{nz}"

    def check(self, v: Any) -> list[float]:
        if not isinstance(v, (list, tuple)):
            raise SchemaError(f"must be {self.allowed()}")
        if (self.n is not None and len(v) != self.n) or not (self.min_n <= len(v) <= self.max_n):
            raise SchemaError(f"must be {self.allowed()}")
        out = []
        for x in v:
            try:
                out.append(self.item.check(x))
            except SchemaError:
                raise SchemaError(f"must be {self.allowed()}") from None
        if self.nonzero and not any(out):
            raise SchemaError(f"must be {self.allowed()}")
        return out


@dataclass(frozen=True)
class Pair:
    """``[lo, hi]``: two finite numbers with lo < hi, both inside ``item``'s bounds."""

    item: Num = Num()
    required: bool = False

    def allowed(self) -> str:
        b = _bounds_text(self.item.lo, self.item.hi, self.item.lo_open, self.item.hi_open)
        u = f" {self.item.unit}" if self.item.unit else ""
        where = "" if b == "finite" else f", both {b}"
        return f"[lo, hi] with lo < hi{where}{u and ' (' + u.strip() + ')'}"

    def check(self, v: Any) -> list[float]:
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise SchemaError(f"must be {self.allowed()}")
        try:
            lo, hi = self.item.check(v[0]), self.item.check(v[1])
        except SchemaError:
            raise SchemaError(f"must be {self.allowed()}") from None
        if not lo < hi:
            raise SchemaError(f"must be {self.allowed()}")
        return [lo, hi]


@dataclass(frozen=True)
class Mat:
    """A ``rows`` x ``cols`` list of lists of numbers in ``item``; ``ordered``: each row lo < hi."""

    rows: int
    cols: int
    item: Num = Num()
    ordered: bool = False
    required: bool = False

    def allowed(self) -> str:
        b = _bounds_text(self.item.lo, self.item.hi, self.item.lo_open, self.item.hi_open)
        o = ", each row [lo, hi] with lo < hi" if self.ordered else ""
        return (f"a {self.rows}x{self.cols} list of lists of finite numbers"
                f"{'' if b == 'finite' else ' ' + b}{o}")

    def check(self, v: Any) -> list[list[float]]:
        if not isinstance(v, (list, tuple)) or len(v) != self.rows:
            raise SchemaError(f"must be {self.allowed()}")
        out = []
        for row in v:
            if not isinstance(row, (list, tuple)) or len(row) != self.cols:
                raise SchemaError(f"must be {self.allowed()}")
            try:
                r = [self.item.check(x) for x in row]
            except SchemaError:
                raise SchemaError(f"must be {self.allowed()}") from None
            if self.ordered and not all(a < b for a, b in zip(r, r[1:])):
                raise SchemaError(f"must be {self.allowed()}")
            out.append(r)
        return out


@dataclass(frozen=True)
class StrList:
    """A list of strings (at most ``max_n``)."""

    max_n: int = 64
    required: bool = False
    nonempty: bool = True

    def allowed(self) -> str:
        return f"a list of at most {self.max_n} {'non-empty ' if self.nonempty else ''}strings"

    def check(self, v: Any) -> list[str]:
        if (not isinstance(v, (list, tuple)) or len(v) > self.max_n
                or not all(isinstance(s, str) and (s.strip() or not self.nonempty) for s in v)):
            raise SchemaError(f"must be {self.allowed()}")
        return list(v)


@dataclass(frozen=True)
class Either:
    """The first of ``options`` that accepts the value (e.g. ``"zero_band"`` or a number)."""

    options: tuple
    required: bool = False

    def allowed(self) -> str:
        return " or ".join(o.allowed() for o in self.options)

    def check(self, v: Any) -> Any:
        for o in self.options:
            try:
                return o.check(v)
            except SchemaError:
                continue
        raise SchemaError(f"must be {self.allowed()}")


@dataclass(frozen=True)
class Null:
    """JSON null (None)."""

    required: bool = False

    def allowed(self) -> str:
        return "null"

    def check(self, v: Any) -> None:
        if v is not None:
            raise SchemaError("must be null")
        return None


@dataclass(frozen=True)
class Any_:
    """Anything (free-form metadata a loader stores but never computes with)."""

    required: bool = False

    def allowed(self) -> str:
        return "any value"

    def check(self, v: Any) -> Any:
        return v


@dataclass(frozen=True)
class Table:
    """A table: named fields (each a field or a sub-:class:`Table`), unknown keys refused.

    ``required`` (on the table) says whether the enclosing document must have it.
    ``array``: the key holds a TOML array of tables (``[[arm]]``), each checked against this.
    ``hint``: text appended to the unknown-key message (where such a key belongs instead).
    """

    fields: dict = field(default_factory=dict)
    required: bool = False
    array: bool = False
    hint: str = ""
    min_items: int = 1
    max_items: int = 64

    def allowed(self) -> str:
        return "an array of tables" if self.array else "a table"


def _label(path: tuple[str, ...]) -> str:
    return f"[{'.'.join(path)}] " if path else ""


def check(doc: Any, schema: Table, where: str, error: type[Exception] = ConfigError,
          _path: tuple[str, ...] = ()) -> None:
    """Raise ``error`` (one line: file, [table] key, value, what is allowed) if ``doc``
    does not follow ``schema``; return None if it does."""
    if not isinstance(doc, dict):
        raise error(f"{where}: {_label(_path)}must be {schema.allowed()}, got {show(doc)}")
    for key, value in doc.items():
        spec = schema.fields.get(key)
        if spec is None:
            names = [str(k) for k in schema.fields]
            close = difflib.get_close_matches(str(key), names, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            extra = f"; {schema.hint}" if schema.hint and not close else ""
            allowed = ", ".join(names) if names else "none"
            raise error(f"{where}: {_label(_path)}unknown key {show(key)}{hint}{extra}; "
                        f"allowed: {allowed}"[:400])
        sub = _path + (str(key),)
        if isinstance(spec, Table):
            if spec.array:
                if not isinstance(value, list) or not (spec.min_items <= len(value) <= spec.max_items):
                    raise error(f"{where}: [[{'.'.join(sub)}]] must be an array of "
                                f"{spec.min_items} to {spec.max_items} tables, got {show(value)}")
                for i, item in enumerate(value):
                    name = item.get("name") if isinstance(item, dict) else None
                    tag = f"{'.'.join(sub)} #{i + 1}" + (f" {show(name)}" if isinstance(name, str) else "")
                    check(item, spec, where, error, (tag,))
            else:
                check(value, spec, where, error, sub)
            continue
        if isinstance(value, np.ndarray):    # dicts built in code may hold arrays
            value = value.tolist()
        try:
            spec.check(value)
        except SchemaError as exc:
            raise error(f"{where}: {_label(_path)}{key} = {show(value)}: {exc}") from None
    for key, spec in schema.fields.items():
        if getattr(spec, "required", False) and key not in doc:
            what = "table" if isinstance(spec, Table) else "key"
            raise error(f"{where}: {_label(_path)}missing {what} {key!r}"
                        + ("" if isinstance(spec, Table) else f" ({spec.allowed()})"))


def validated(schema: Table, where: str, error: type[Exception] = ConfigError) -> Callable[[Any], Any]:
    """``f(doc)``: check ``doc`` against ``schema`` and return it (for loaders written as chains)."""
    def f(doc):
        check(doc, schema, where, error)
        return doc
    return f
