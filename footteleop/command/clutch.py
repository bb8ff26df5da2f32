"""Clutch and hold logic: when may the foot move the arm, and when must the references re-latch.

Hold reasons, highest priority first:

* ``disengaged``: the operator opened the clutch (:meth:`disengage`), or never engaged.
* ``input_loss``: no valid sample for longer than the input timeout
  (:class:`footteleop.input.watchdog.Watchdog`). Latches: only an explicit :meth:`engage` on a
  fresh stream lifts it, so motion never resumes by itself after a loss.
* ``fault``: the last sample was rejected by the guard; lifts at the next valid sample.
* ``deadman``: the foot is off the pedal (deadman.py); lifts when the foot is back on.

Leaving ``disengaged``, ``input_loss`` or ``deadman`` re-latches both references (the foot
command u0 and the instrument's coordinates r0, lerobot-style), so the arm starts from where it
is, whatever the foot's pose. Leaving ``fault`` keeps them (a dropped sample should not shift
the foot-to-instrument correspondence) and only restarts the rate ramp.
"""

from __future__ import annotations

from ..input.watchdog import Watchdog

ACTIVE = ""
HOLD_REASONS = ("disengaged", "input_loss", "fault", "deadman")


class Clutch:
    """``step(t, fresh, fault, foot_on) -> (reason, transition)`` once per control cycle.

    reason: "" when the foot drives the arm, else the hold reason. transition: "latch" or
    "resume" on the cycle the hold lifts, else "". ``t`` is the control clock (s); the watchdog
    runs on it, so a replay and the live loop behave the same.
    """

    def __init__(self, timeout: float = 0.10, start_engaged: bool = False):
        self._now = 0.0
        self.timeout = float(timeout)
        self.start_engaged = bool(start_engaged)
        self.reset()

    def _clock(self) -> float:
        return self._now

    def reset(self) -> None:
        self.engaged = False
        self._lost = False          # an outer watchdog reported a loss (lose_input)
        self._auto = self.start_engaged
        self.reason = "disengaged"
        self._relatch = True
        self.engages = 0
        self.holds = {r: 0 for r in HOLD_REASONS}
        self.watchdog = Watchdog(self.timeout, clock=self._clock)

    def engage(self) -> bool:
        """Close the clutch; True when it took (a fresh input stream is needed)."""
        if not self.watchdog.reengage():
            return False
        if not self.engaged:
            self.engages += 1
        self.engaged = True
        self._lost = False
        return True

    def disengage(self) -> None:
        self.engaged = False

    def supervise(self) -> None:
        """An outer watchdog (the live loop's) supervises the stream from now on and reports each
        of its trips with :meth:`lose_input`. This clutch's own input timeout stays on: it is what
        holds when samples keep arriving but every one is refused (guard, device model), which
        no stream watchdog sees. Each loss episode is counted once, whoever noticed it first:
        ``holds["input_loss"] == watchdog_trips + pipeline_holds["input_loss"]`` in a report."""
        self.supervised = True

    def lose_input(self) -> None:
        """The outer watchdog tripped: hold for ``input_loss`` (counted once per episode: not
        again if this clutch already holds for it), latched until :meth:`engage`."""
        self.engaged = False
        self._lost = True
        if self.reason != "input_loss":
            self.holds["input_loss"] += 1
        self.reason = "input_loss"
        self._relatch = True

    @property
    def input_lost(self) -> bool:
        return self.watchdog.check(self._now)

    def step(self, t: float, fresh: bool, fault: bool, foot_on: bool) -> tuple[str, str]:
        self._now = t
        if fresh:
            self.watchdog.feed(t)
            if self._auto:
                self._auto = False
                self.engage()
        lost = self.watchdog.check(t)
        if not self.engaged:
            reason = "input_loss" if self._lost else "disengaged"
        elif lost:
            reason = "input_loss"
        elif fault or (self.reason == "fault" and not fresh):
            reason = "fault"
        elif not foot_on:
            reason = "deadman"
        else:
            reason = ACTIVE
        transition = ""
        if reason != self.reason:
            if reason:
                self.holds[reason] += 1
                if reason != "fault":
                    self._relatch = True
            else:
                transition = "latch" if self._relatch else "resume"
                self._relatch = False
        self.reason = reason
        return reason, transition
