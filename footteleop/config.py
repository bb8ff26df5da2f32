"""TOML loading with clear errors."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .errors import ConfigError


def load_toml(path: str | Path, schema=None) -> dict[str, Any]:
    """Parse a TOML file; any fault becomes a one-line ConfigError naming the file.

    ``schema``: a footteleop.schema.Table the whole document is checked against (types, finite
    values, ranges, unknown keys) before it is returned (footteleop.schemas has the files')."""
    path = Path(path)
    doc = _parse(path)
    if schema is not None:
        from .schema import check

        check(doc, schema, str(path))
    return doc


def _parse(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read config ({exc})") from None


def require(table: dict[str, Any], key: str, where: str) -> Any:
    """table[key], or a ConfigError that names the missing key and the file/section."""
    if key not in table:
        raise ConfigError(f"{where}: missing key {key!r}")
    return table[key]
