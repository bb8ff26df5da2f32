"""Latency and accuracy benchmarks (``footteleop bench``).

Benchmarks, not tests: they measure, print a table beside the goals and write JSON; they never
assert speed. Modules: ``machine`` (facts about the machine), ``stats`` (median, p99, max),
``rate`` (an exact rate limiter), ``latency``, ``accuracy``, ``peer_pink`` (the Pink peer),
``table`` (text and markdown rendering), ``readme`` (the README results snippet).
"""

from .stats import Summary, summarize

__all__ = ["Summary", "summarize"]
