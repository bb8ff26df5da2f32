"""The issue's goals, checked against measured rows: met (True), not met (False), or unknown (None).

A goal whose inputs are missing (a row is n/a) is ``None`` and prints as "n/a", never as met.
"""

from __future__ import annotations


def _get(rows: dict, row: str, key: str):
    r = rows.get(row) or {}
    v = r.get(key)
    return v if isinstance(v, (int, float)) else None


def _goal(name: str, text: str, value, limit, ok) -> dict:
    if value is None or limit is None:
        return {"goal": name, "text": text, "met": None, "value": value, "limit": limit}
    return {"goal": name, "text": text, "met": bool(ok(value, limit)),
            "value": float(value), "limit": float(limit)}


def latency_goals(rows: dict) -> list[dict]:
    """The latency goals of issue 7, in order."""
    le = lambda v, lim: v <= lim  # noqa: E731
    floor = _get(rows, "floor_us", "median")
    pink = _get(rows, "peer_pink_us", "median")
    sd = rows.get("step_delay_ms") or {}
    rj = rows.get("rest_jitter") or {}
    sd_ours, sd_paper = sd.get("ours"), sd.get("paper")
    rj_ours, rj_paper = rj.get("ours"), rj.get("paper")
    return [
        _goal("cycle_p99", "cycle p99 <= 150 us", _get(rows, "cycle_us", "p99"), 150.0, le),
        _goal("cycle_p50_floor", "cycle p50 <= 4x floor p50", _get(rows, "cycle_us", "median"),
              None if floor is None else 4.0 * floor, le),
        _goal("scene_p99", "scene p99 <= 400 us", _get(rows, "scene_cycle_us", "p99"), 400.0, le),
        _goal("ik_vs_pink", "IK p50 <= 0.5x Pink p50", _get(rows, "ik_us", "median"),
              None if pink is None else 0.5 * pink, le),
        _goal("ik_collision", "IK with collision p50 <= 2x IK p50 (same run)",
              _get(rows, "ik_collision_us", "median"),
              None if _get(rows, "ik_plain_us", "median") is None
              else 2.0 * _get(rows, "ik_plain_us", "median"), le),
        _goal("step_delay", "step delay <= 25 ms", sd_ours, 25.0, le),
        _goal("step_delay_paper", "step delay <= 0.3x paper's", sd_ours,
              None if sd_paper is None else 0.3 * sd_paper, le),
        _goal("rest_jitter", "rest jitter <= paper's", rj_ours, rj_paper, le),
        _goal("udp_p99", "UDP p99 <= 1 ms", _get(rows, "hil_udp_us", "p99"), 1000.0, le),
    ]
