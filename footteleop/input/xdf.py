"""XDF files recorded by LSL's LabRecorder, for ``replay:PATH.xdf[?stream=NAME]``.

LSL labs record with LabRecorder into XDF (one file, several streams). :func:`load_xdf_forces`
reads it with pyxdf (optional extra ``xdf``; pyxdf applies the recorded clock offsets, so the
times are on the recording host's LSL clock, s) and picks the force stream: ``stream=NAME`` if
given, else the one stream with 8 channels (f1..f8, N; one of type "Force" first). The result
feeds :class:`~footteleop.input.replay.ReplaySource` like a CSV recording, unlabelled (a replay
of an XDF file has no protocol labels, so live teleop uses the device-workspace kinematic model
unless ``--subject-model`` is given).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError, RecordingError
from .base import N_CHANNELS


def is_xdf(path) -> bool:
    return str(path).lower().endswith((".xdf", ".xdfz"))


def import_pyxdf():
    try:
        import pyxdf
    except ImportError as exc:
        raise InputError(f"replay of an XDF file needs pyxdf ({exc}); "
                         "install with: pip install 'footteleop[xdf]'") from None
    return pyxdf


def _info(stream: dict, key: str) -> str:
    v = stream.get("info", {}).get(key, [""])
    return str(v[0] if isinstance(v, list) and v else v)


def load_xdf_forces(path, stream: str | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """(t (n,) s, forces (n, 8) N, meta) of the force stream of a LabRecorder XDF file."""
    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"{p}: XDF file not found; give the path LabRecorder wrote")
    pyxdf = import_pyxdf()
    try:
        streams, _ = pyxdf.load_xdf(str(p))
    except Exception as exc:    # noqa: BLE001 - pyxdf raises many kinds on a damaged file
        raise RecordingError(f"{p}: not a readable XDF file ({type(exc).__name__}: {exc})") from None
    names = [_info(s, "name") for s in streams]
    if stream:
        pick = [s for s in streams if _info(s, "name") == stream]
        if not pick:
            raise RecordingError(f"{p}: no stream named {stream!r} (streams: "
                                 f"{', '.join(names) or 'none'}); use ?stream=NAME")
    else:
        pick = [s for s in streams if _channels(s) == N_CHANNELS]
        forces = [s for s in pick if _info(s, "type").lower() == "force"]
        pick = forces or pick
        if len(pick) != 1:
            raise RecordingError(f"{p}: {len(pick)} streams with {N_CHANNELS} channels among "
                                 f"{', '.join(names) or 'none'}; choose one with ?stream=NAME")
    s = pick[0]
    if _channels(s) != N_CHANNELS:
        raise RecordingError(f"{p}: stream {_info(s, 'name')!r} has {_channels(s)} channels, "
                             f"expected {N_CHANNELS} (f1..f8, N)")
    try:
        F = np.asarray(s["time_series"], dtype=np.float64).reshape(-1, N_CHANNELS)
    except (TypeError, ValueError):
        raise RecordingError(f"{p}: stream {_info(s, 'name')!r} is not numeric") from None
    t = np.asarray(s["time_stamps"], dtype=np.float64).reshape(-1)
    if t.size == 0 or t.size != len(F):
        raise RecordingError(f"{p}: stream {_info(s, 'name')!r} has no samples")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise RecordingError(f"{p}: stream {_info(s, 'name')!r}: time stamps not strictly "
                             "increasing; re-record or fix the file")
    meta = {"source": str(p), "stream": _info(s, "name"), "type": _info(s, "type"),
            "nominal_srate": _info(s, "nominal_srate"), "format": "xdf"}
    return t, F, meta


def _channels(s: dict) -> int:
    try:
        return int(_info(s, "channel_count"))
    except ValueError:
        return -1
