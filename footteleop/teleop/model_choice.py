"""Which subject model a live run uses: a saved model, one fitted on the input's own single1
block (replay/sim), or the device's theoretical kinematic normalisation."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def guess_input_rate(source, default: float = 1000.0) -> float:
    """Sample rate of a source: a replay/sim's own (its time column), else ``default`` (the
    wire formats' live rate, 1 kHz)."""
    t = getattr(source, "t", None)
    if t is not None and len(t) > 1:
        return float(1.0 / np.median(np.diff(t)))
    return float(default)


def theoretical_kinematic(device):
    """The ``kinematic`` mapping without a calibration: pose offsets normalised by the device's
    theoretical workspace (D = +-1 at the boundary, ``device.workspace``), home = the device's
    pretension until the live tare replaces it."""
    from ..mapping import KinematicMapping

    m = KinematicMapping(device)
    m.home = np.asarray(device.home_forces, float).copy()
    m.hi = np.asarray(device.workspace, float).reshape(4).copy()
    m.lo = m.hi.copy()
    m.fitted = True
    m.info = {"normalisation": "device workspace (theoretical, no calibration)"}
    return m


def model_for_input(uri: str, subject_model=None, mapping: str | None = None, device=None):
    """(model, description) for a live run.

    ``subject_model`` (path): load_model. Else ``replay:PATH`` / ``sim:...``: fit ``mapping``
    (default DEFAULT_MAPPING) on the recording's (or virtual subject's) single1 block. Else:
    :func:`theoretical_kinematic`. The description names the choice for the report.
    """
    from ..mapping import DEFAULT_MAPPING, fit_mapping, load_model

    if subject_model is not None:
        m = load_model(subject_model)
        return m, {"method": m.name, "source": f"subject model {subject_model}"}
    from ..input import parse_uri

    scheme, netloc, path, q = parse_uri(uri)
    name = mapping or DEFAULT_MAPPING
    rec = None
    from ..input.xdf import is_xdf

    if scheme == "replay" and not is_xdf(netloc + path):   # an XDF file has no protocol labels
        from ..recording import read_recording

        rec = read_recording(netloc + path)
    elif scheme == "sim":
        from ..input.sim import simulate_forces  # noqa: F401 - same subject resolution
        from .. import subjects

        spec, seed = netloc + path, q.get("seed")
        if seed not in (None, ""):
            params = subjects.draw_params(int(seed), subject=spec or None)
        else:
            by = {p.subject: p for p in subjects.cohort_params()}
            if (spec or "subject09") not in by:
                raise InputError(f"sim:{spec}: unknown subject; use subject01..subject10")
            params = by[spec or "subject09"]
        rec = subjects.simulate(params, device)
    if rec is not None and "single1" in set(rec.block) and rec.labelled:
        m = fit_mapping(name, rec, device)
        return m, {"method": m.name, "source": f"fitted on the single1 block of {uri}",
                   "synthetic": bool(rec.synthetic)}
    if device is None:
        from ..device import FootInterface

        device = FootInterface.default()
    m = theoretical_kinematic(device)
    return m, {"method": "kinematic", "source": "default: kinematic with the device's "
                                                "theoretical workspace normalisation"}
