"""Where the cycle's time goes: a per-stage breakdown and a pyinstrument profile.

``stage_breakdown`` wraps each stage object's ``step`` of one Pipeline (guard, signal, mapping,
modes, command, trajectory, IK) and ``Pipeline.account`` (the part after the joint command) in
a perf_counter_ns timer and runs ``n`` unpaced cycles with a fresh sample every cycle (as
``cycle_unpaced_us``); the remainder of Pipeline.step is command_step's own bookkeeping. ``pyinstrument_text`` runs the same loop under pyinstrument
(statistical, 0.1 ms interval; install with the ``bench`` extra). ``mapping_step_us`` times
``Mapping.step`` alone, the default mapping beside ridge in the same run (the ratio is what a
loaded machine does not change much).
"""

from __future__ import annotations

import time

import numpy as np

from .inputs import DT, _keep_engaged, forces_at, make_pipeline

STAGES = ("guard", "signal", "mapping", "modes", "command", "trajectory", "ik")


def _timed(fn, sink: list):
    clock = time.perf_counter_ns

    def wrapper(*a, **k):
        t0 = clock()
        out = fn(*a, **k)
        sink.append(clock() - t0)
        return out
    return wrapper


def stage_breakdown(n: int = 20_000, warmup: int = 500) -> dict:
    """Mean and median us per cycle of each stage, and its share of the mean cycle."""
    pipe, rec, label = make_pipeline(1.0 / DT)
    F = forces_at(rec, 1.0 / DT, n + warmup)
    for k in range(warmup):
        _keep_engaged(pipe, pipe.step(F[k], k * DT))
    sinks = {s: [] for s in STAGES + ("account",)}
    for s in STAGES:
        obj = getattr(pipe, s)
        obj.step = _timed(obj.step, sinks[s])      # instance attribute shadows the method
    # the second half of the cycle, after the joint command (Pipeline.account)
    pipe.account = _timed(pipe.account, sinks["account"])
    total = np.empty(n, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(n):
        k = warmup + i
        t0 = clock()
        o = pipe.step(F[k], k * DT)
        total[i] = clock() - t0
        _keep_engaged(pipe, o)
    for s in STAGES:
        del getattr(pipe, s).step
    del pipe.account
    mean_cycle = total.mean() / 1e3
    out = {}
    for s in STAGES + ("account",):
        x = np.asarray(sinks[s], float) / 1e3
        per_cycle = x.sum() / n
        out[s] = {"mean_us": per_cycle, "median_us": float(np.median(x)) if x.size else 0.0,
                  "calls_per_cycle": x.size / n, "share": per_cycle / mean_cycle}
    rest = mean_cycle - sum(v["mean_us"] for v in out.values())
    out["pipeline (rest)"] = {"mean_us": rest, "share": rest / mean_cycle}
    cmd = total - np.asarray(sinks["account"], dtype=np.int64)
    return {"stages": out, "cycle_mean_us": mean_cycle,
            "cycle_median_us": float(np.median(total) / 1e3),
            "command_path_median_us": float(np.median(cmd) / 1e3), "n": n, "input": label,
            "worst_cycles": worst_cycles(total, sinks), "mapping_step_us": mapping_step_us(n)}


def mapping_step_us(n: int = 20_000, block: int = 500, k: int = 1) -> dict:
    """{method: {"median", "p99"}} us per ``Mapping.step`` call on subject k's forces at 1 kHz:
    the pipeline's model (the default mapping) and ``ridge`` fitted on the same recording,
    n calls each, alternating in blocks of ``block`` calls so both see the same load."""
    from footteleop.mapping import fit_mapping

    from .inputs import _subject

    rec, _, device, model, _ = _subject(k)
    models = {model.name: model, "ridge": fit_mapping("ridge", rec, device)}
    rows = list(forces_at(rec, 1.0 / DT, n))
    t = {name: np.empty(n, dtype=np.int64) for name in models}
    clock = time.perf_counter_ns
    for m in models.values():
        for f in rows[:block]:
            m.step(f)
    for b0 in range(0, n, block):
        for name, m in models.items():
            step, tk = m.step, t[name]
            for i in range(b0, min(b0 + block, n)):
                f = rows[i]
                t0 = clock()
                step(f)
                tk[i] = clock() - t0
    return {name: {"median": float(np.median(x) / 1e3), "p99": float(np.percentile(x, 99) / 1e3)}
            for name, x in t.items()}


def worst_cycles(total_ns: np.ndarray, sinks: dict, k: int = 5) -> list[dict]:
    """The ``k`` slowest cycles with each stage's share of them (us): a per-cycle trace.

    Every stage runs once per cycle here (a fresh sample every cycle), so call i of a stage
    belongs to cycle i; a stage with another call count is left out.
    """
    n = total_ns.size
    per = {s: np.asarray(v, float) for s, v in sinks.items() if len(v) == n}
    out = []
    for i in np.argsort(total_ns)[::-1][:k]:
        stages = {s: float(v[i] / 1e3) for s, v in per.items()}
        stages["pipeline (rest)"] = float(total_ns[i] / 1e3 - sum(stages.values()))
        out.append({"cycle": int(i), "total_us": float(total_ns[i] / 1e3), "stages_us": stages})
    return out


def pyinstrument_text(n: int = 20_000, warmup: int = 500) -> str:
    """pyinstrument's call tree of n unpaced cycles (text)."""
    try:
        from pyinstrument import Profiler
    except ImportError:
        from ..errors import FootTeleopError

        raise FootTeleopError("pyinstrument is not installed: pip install -e '.[bench]'") from None
    pipe, rec, _ = make_pipeline(1.0 / DT)
    F = forces_at(rec, 1.0 / DT, n + warmup)
    for k in range(warmup):
        _keep_engaged(pipe, pipe.step(F[k], k * DT))
    prof = Profiler(interval=1e-4)
    prof.start()
    for k in range(warmup, warmup + n):
        _keep_engaged(pipe, pipe.step(F[k], k * DT))
    prof.stop()
    return prof.output_text(unicode=False, color=False)


def breakdown_lines(b: dict) -> list[str]:
    rows = sorted(b["stages"].items(), key=lambda kv: -kv[1]["mean_us"])
    out = [f"per-stage time, {b['n']:,} unpaced cycles, fresh sample every cycle ({b['input']}):",
           f"  cycle mean {b['cycle_mean_us']:.1f} us, median {b['cycle_median_us']:.1f} us; "
           f"sample -> joint command (all but account) median "
           f"{b.get('command_path_median_us', float('nan')):.1f} us"]
    for name, v in rows:
        med = f", median {v['median_us']:.1f} us/call" if "median_us" in v else ""
        out.append(f"  {name:<16} {v['mean_us']:7.1f} us/cycle  {100 * v['share']:5.1f} %{med}")
    ms = b.get("mapping_step_us") or {}
    if ms:
        out.append("Mapping.step alone, same run, median / p99: "
                   + ", ".join(f"{k} {v['median']:.1f} / {v['p99']:.1f} us" for k, v in ms.items()))
    worst = b.get("worst_cycles") or []
    if worst:
        out.append(f"the {len(worst)} slowest cycles (per-cycle trace, us):")
        for w in worst:
            top = sorted(w["stages_us"].items(), key=lambda kv: -kv[1])[:3]
            out.append(f"  cycle {w['cycle']:>6}: {w['total_us']:8.1f} us = "
                       + ", ".join(f"{s} {v:.1f}" for s, v in top) + ", ...")
    return out
