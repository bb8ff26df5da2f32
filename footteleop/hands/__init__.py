"""Pose sources for the two hand-controlled arms.

A source gives, at time t (s), each hand arm's target RCM coordinates as an offset from that
arm's home: r = (pan, tilt, insertion, roll) in (rad, rad, m, rad), the same coordinates the foot
command produces (see docs/teleop.md). A real hand device plugs in as another source.

- ``ScriptedHands``: a suturing-like bimanual pattern (default).
- ``CsvHands``: poses from a CSV file ``t,arm,pan,tilt,insertion,roll``.
- ``UdpHands``: JSON datagrams ``{"arm": "left", "r": [pan, tilt, insertion, roll]}`` on 127.0.0.1.
"""

from .sources import CsvHands, HandSource, ScriptedHands, UdpHands, open_hands

__all__ = ["HandSource", "ScriptedHands", "CsvHands", "UdpHands", "open_hands"]
