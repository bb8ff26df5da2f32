"""Subject models: eight load-cell forces -> four normalised DOFs D = (x, y, phi, theta).

``kinematic`` (forward kinematics, the paper's baseline), ``ica`` (the paper's FastICA mapping,
section VI) and ``ridge`` (a supervised linear decoder chosen by
cross-validation on the calibration block) and ``combo`` (ours, the default: ridge on force,
cross-DOF interaction and random Fourier features, fitted on calibration protocol v2). One interface (``Mapping``): ``fit``, ``transform``,
``step``, ``zero_band``, ``save``/``load_model`` (JSON). See docs/mapping.md.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import ModelError
from .base import Mapping, default_zero_band
from .ica import ICAMapping
from .combo import ComboMapping
from .combo_prior import ComboPriorMapping
from .kinematic import KinematicMapping
from .ridge import RidgeMapping

MAPPINGS: dict[str, type[Mapping]] = {
    "kinematic": KinematicMapping,
    "ica": ICAMapping,
    "ridge": RidgeMapping,
    "combo": ComboMapping,
    "combo_prior": ComboPriorMapping,
}
#: our mapping, the default everywhere (reports name it)
DEFAULT_MAPPING = "combo"
#: other names accepted by fit_mapping / --method
ALIASES = {"ours": DEFAULT_MAPPING, "default": DEFAULT_MAPPING}


def _registered() -> dict:
    """name -> Plugin: MAPPINGS plus the ``footteleop.mappings`` entry points (plugins)."""
    from ..registry import MAPPINGS as GROUP, plugins

    return plugins(GROUP, MAPPINGS)


def resolve_name(name: str) -> str:
    name = ALIASES.get(name, name)
    if name not in MAPPINGS and name not in _registered():
        raise ModelError(f"unknown mapping {name!r}: use one of {', '.join(_registered())} "
                         f"(or {', '.join(ALIASES)})")
    return name


def mapping_class(name: str) -> type[Mapping]:
    """The class of mapping ``name`` (built-in, alias or plugin); ModelError if unknown."""
    name = resolve_name(name)
    if name in MAPPINGS:
        return MAPPINGS[name]
    cls = _registered()[name].load()
    if not (isinstance(cls, type) and issubclass(cls, Mapping)):
        raise ModelError(f"mapping plugin {name!r} is {cls!r}, not a footteleop Mapping subclass")
    return cls


def fit_mapping(name: str, calibration, device=None, protocol: str | None = None) -> Mapping:
    """A fitted mapping of method ``name`` on the calibration part of a recording (protocol v1:
    its single1 block; v2: plus four diagonals, mapping/protocol.py; default: the method's)."""
    return mapping_class(name)().fit(calibration, device, protocol)


def load_model(path: str | os.PathLike) -> Mapping:
    """Read a model saved by ``Mapping.save``; any fault -> ModelError (one line)."""
    from ..safety.bounded import MAX_JSON_DEPTH, MAX_MODEL_BYTES, json_depth_ok, regular_file

    # a FIFO/device/folder is refused before open (it would hang or fail oddly), size bounded
    path = regular_file(path, "model", ModelError, MAX_MODEL_BYTES)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ModelError(f"{path}: model file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: cannot read model file ({exc.__class__.__name__})") from None
    deep = json_depth_ok(text)
    if deep is not None:
        raise ModelError(f"{path}: line {deep}: JSON nested deeper than {MAX_JSON_DEPTH} "
                         "levels; not a footteleop model")
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelError(f"{path}: not JSON (line {exc.lineno}: {exc.msg}); "
                         "give a model written by 'footteleop calibrate'") from None
    except (ValueError, RecursionError) as exc:     # e.g. an integer over Python's digit limit
        raise ModelError(f"{path}: unreadable JSON value ({str(exc)[:80]}); "
                         "give a model written by 'footteleop calibrate'") from None
    if not isinstance(d, dict) or d.get("format") != "footteleop-mapping":
        raise ModelError(f"{path}: not a footteleop mapping model (no format field)")
    method = d.get("method")
    if not isinstance(method, str) or (method not in MAPPINGS and method not in _registered()):
        raise ModelError(f"{path}: unknown mapping method {method!r}")
    return mapping_class(method).from_dict(d, str(path))


__all__ = ["Mapping", "MAPPINGS", "DEFAULT_MAPPING", "ALIASES", "fit_mapping", "load_model",
           "resolve_name", "mapping_class", "default_zero_band", "KinematicMapping", "ICAMapping",
           "RidgeMapping", "ComboMapping", "ComboPriorMapping"]
