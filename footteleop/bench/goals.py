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
    """The latency goals of issues 7 and 12, in order."""
    le = lambda v, lim: v <= lim  # noqa: E731
    floor = _get(rows, "floor_us", "median")
    pink = _get(rows, "peer_pink_us", "median")
    on = rows.get("onset_ms") or {}
    ad = rows.get("added_delay_ms") or {}
    rj = rows.get("rest_jitter") or {}
    ad_ours, ad_paper = _num(ad.get("ours")), _num(ad.get("paper"))
    rj_ours, rj_paper = _num(rj.get("ours")), _num(rj.get("paper"))
    vs = rows.get("viewer_scene_cycle_us") or {}
    long_enough = isinstance(vs.get("n"), int) and vs["n"] >= 60_000
    return [
        _goal("viewer_misses", "viewer on, three arms, 1 kHz, >= 60 s: deadline misses <= 1e-4",
              _get(rows, "viewer_scene_cycle_us", "deadline_miss_fraction")
              if long_enough or not vs else None, 1e-4, le),
        _goal("viewer_p999", "viewer on, three arms: cycle p99.9 <= 1 ms",
              _get(rows, "viewer_scene_cycle_us", "p999"), 1000.0, le),
        _goal("cycle_p99", "paced cycle p99 <= 250 us", _get(rows, "cycle_us", "p99"), 250.0, le),
        _goal("cycle_p50_floor", "cycle p50 <= 4x floor p50", _get(rows, "cycle_us", "median"),
              None if floor is None else 4.0 * floor, le),
        _goal("scene_p99", "scene p99 <= 400 us", _get(rows, "scene_cycle_us", "p99"), 400.0, le),
        _goal("ik_vs_pink", "IK p50 <= 0.5x Pink p50", _get(rows, "ik_us", "median"),
              None if pink is None else 0.5 * pink, le),
        _goal("onset", "onset <= 30 ms", _num(on.get("ours")), 30.0, le),
        _goal("added_delay", "added delay <= 25 ms", ad_ours, 25.0, le),
        _goal("added_delay_paper", "added delay <= 0.3x paper's", ad_ours,
              None if ad_paper is None else 0.3 * ad_paper, le),
        _goal("ik_collision", "IK with collision p50 <= 2x IK p50 (same run)",
              _get(rows, "ik_collision_us", "median"),
              None if _get(rows, "ik_plain_us", "median") is None
              else 2.0 * _get(rows, "ik_plain_us", "median"), le),
        _goal("rest_jitter", "rest jitter <= paper's", rj_ours, rj_paper, le),
        _goal("udp_p99", "UDP p99 <= 1 ms", _get(rows, "hil_udp_us", "p99"), 1000.0, le),
    ]


def _num(v):
    return v if isinstance(v, (int, float)) and v == v else None
