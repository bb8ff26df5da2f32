"""Assemble bench results (machine + rows + goals) and render them as text or README markdown."""

from __future__ import annotations

from pathlib import Path

from . import accuracy as _acc
from . import latency as _lat
from . import table
from .goals import latency_goals
from .latency import _row
from .machine import machine_facts


def latency(quick: bool = False, progress=None) -> dict:
    rows = _lat.run_latency(quick, progress)
    return {"kind": "latency", "quick": quick, "machine": machine_facts(), "rows": rows,
            "goals": latency_goals(rows)}


def accuracy(quick: bool = False, progress=None, jobs: int = 1) -> dict:
    say = progress or (lambda name: None)
    pending = _acc.start_tracking(quick, jobs)      # replays in workers while direction runs
    say("direction identification accuracy")
    direction = _row(_acc.direction_accuracy, quick)
    say("tracking over the replays")
    track = _row(lambda q: _acc.tracking(q, pending), quick)
    return {"kind": "accuracy", "quick": quick, "machine": machine_facts(),
            "direction": direction, "tracking": track, "paper": _acc.paper_accuracy()}


def has_errors(result: dict) -> bool:
    """True if any row broke (an 'error' entry anywhere in the result)."""
    def walk(x):
        if isinstance(x, dict):
            return "error" in x or any(walk(v) for v in x.values())
        return False
    return walk({k: v for k, v in result.items() if k != "machine"})


def lines(result: dict) -> list[str]:
    if result["kind"] == "latency":
        return table.latency_lines(result)
    return table.accuracy_lines(result)


def default_results_path() -> Path:
    return Path(__file__).resolve().parents[2] / "docs" / "results.md"


def results_markdown(lat: dict, acc: dict) -> str:
    return "\n".join(table.results_markdown(lat, acc)) + "\n"
