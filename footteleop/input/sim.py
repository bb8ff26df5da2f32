"""``sim:[SUBJECT][?seed=N&rate=realtime|fast|HZ&resample=HZ&loop=1]``: a virtual subject, live.

The subject (``subject01`` .. ``subject10`` of the shipped cohort, default ``subject09``, or any
``seed=N`` drawn from the cohort's population) is run through the paper's protocol (section
V-A) by :func:`footteleop.subjects.simulate` on the default device, and the resulting
**synthetic** 50 Hz forces are handed out as a :class:`~footteleop.input.replay.ReplaySource`
(same pacing options). The simulation takes ~1 s at construction.
"""

from __future__ import annotations

from ..errors import InputError


def simulate_forces(subject: str = "", seed=None):
    """(t, forces, meta) of a virtual subject's whole protocol (synthetic)."""
    try:
        from .. import subjects
    except ModuleNotFoundError:
        raise InputError("sim: the virtual subject simulator (footteleop.subjects) is not "
                         "installed; use replay:subject09.csv instead") from None
    if seed not in (None, ""):
        try:
            params = subjects.draw_params(int(seed), subject=subject or None)
        except ValueError:
            raise InputError(f"sim: seed must be an integer, got {seed!r}") from None
    else:
        name = subject or "subject09"
        by_name = {p.subject: p for p in subjects.cohort_params()}
        if name not in by_name:
            raise InputError(f"sim:{name}: unknown subject; use subject01..subject{len(by_name):02d} "
                             "or sim:?seed=N")
        params = by_name[name]
    rec = subjects.simulate(params)
    return rec.t, rec.forces, rec.meta


def open_sim(uri: str, spec: str = "", seed=None, rate="realtime", resample=None, loop=False):
    from .replay import ReplaySource

    t, forces, meta = simulate_forces(spec, seed)
    src = ReplaySource(uri, t, forces, rate=rate,
                       resample_hz=float(resample) if resample not in (None, "") else None,
                       loop=str(loop).lower() in ("1", "true", "yes", "on"))
    src.meta = meta
    return src
