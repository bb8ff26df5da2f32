"""The command stage: mapping output + device modes -> RCM coordinate target, every cycle.

Composes :class:`Deadband` (foot command u), :class:`Deadman`, :class:`Clutch` (hold reasons,
watchdog, latching) and :class:`HybridLaw` (position/rate). Called once per control cycle with
the latest *valid* sample when one arrived this cycle (``m`` given), else with ``m=None``: the
last sample is held (zero-order) and the rate part keeps integrating at the control rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .clutch import Clutch
from .config import COORDINATES, CommandConfig, load_command_config
from .deadband import Deadband
from .deadman import Deadman
from .law import HybridLaw


@dataclass
class CommandOutput:
    """One cycle's command (arrays are reused: copy them to keep them).

    position: (4,) RCM target r = (pan, tilt, insertion, roll), rad, rad, m, rad.
    velocity: (4,) the rate part's velocity w~ (rad/s, m/s), 0 while holding.
    rate_mode: (4,) bool, the coordinate's source DOF is isometric and the arm is not held.
    isometric: (4,) bool per foot DOF (x, y, phi, theta), from the device.
    u: (4,) foot command per coordinate, [-1, 1].
    reason: "" when driving, else the hold reason (clutch.HOLD_REASONS). hold: reason != "".
    engaged: the clutch is closed. foot_on: deadman state.
    """

    position: np.ndarray
    velocity: np.ndarray
    rate_mode: np.ndarray
    isometric: np.ndarray
    u: np.ndarray
    reason: str = "disengaged"
    hold: bool = True
    engaged: bool = False
    foot_on: bool = True


class Command:
    """``step(t, m, excess, isometric, forces, fault=False) -> CommandOutput``.

    t: control time, s (monotonic). m: (4,) mapping output in D = (x, y, phi, theta) order, or
    None when no new valid sample arrived this cycle. excess: (4,) device isometric excess
    (N, N, N m, N m). isometric: (4,) bool. forces: (8,) raw forces (N) for the deadman.
    fault: a sample arrived this cycle but the guard rejected it (the arm holds).

    home_forces: (8,) pretension at home. r_home: (4,) starting RCM coordinates.
    zero_band: the subject model's (4, 2) zero band (None: only fixed deadbands).
    """

    def __init__(self, config: CommandConfig | None = None, home_forces=None, r_home=None,
                 zero_band=None):
        cfg = load_command_config() if config is None else config
        self.config = cfg
        self.deadband = Deadband.from_config(cfg.axes, zero_band, cfg.deadband_scale)
        self.deadman = Deadman(np.zeros(8) if home_forces is None else home_forces,
                               cfg.deadman_tolerance, cfg.deadman_hold, cfg.deadman_release)
        self.clutch = Clutch(cfg.input_timeout, cfg.start_engaged)
        self.law = HybridLaw.from_config(cfg, r_home)
        self._source = self.deadband.source
        n = len(COORDINATES)
        self.out = CommandOutput(self.law.r, self.law.w, np.zeros(n, bool), np.zeros(4, bool),
                                 np.zeros(n))
        self._excess = np.zeros(4)
        # the last fresh sample as Python floats / bools for the per-cycle float path
        self._u_f = [0.0] * n
        self._excess_f = [0.0] * 4
        self._rate_src = self._source.tolist()
        self._rate_f = [False] * n
        self._t_last: float | None = None
        # r0 for a clutch re-latch (None: the current command); the pipeline points it at the
        # reference the arm tracks where that is saturated (teleop/saturation.py)
        self.latch_at = None
        self.reset(r_home)

    def reset(self, r_home=None, t: float = 0.0) -> None:
        self.law.reset(self.law.r if r_home is None else r_home, t)
        self.clutch.reset()
        self.deadman.reset()
        self._excess[:] = 0.0
        self._u_f = [0.0] * len(self._u_f)
        self._excess_f = [0.0] * 4
        self._rate_f = [False] * len(self._rate_f)
        self.out.u[:] = 0.0
        self.out.isometric[:] = False
        self.out.rate_mode[:] = False
        self._have = False
        self._t_last = None

    # -- clutch API -------------------------------------------------------------------------
    def engage(self) -> bool:
        """Close the clutch (both references re-latch on the next cycle). False when no fresh
        input stream is there to engage on."""
        return self.clutch.engage()

    def disengage(self) -> None:
        """Open the clutch: the arm holds; the foot may move freely."""
        self.clutch.disengage()

    # -- the cycle --------------------------------------------------------------------------
    def step(self, t: float, m=None, excess=None, isometric=None, forces=None,
             fault: bool = False) -> CommandOutput:
        out = self.out
        fresh = m is not None and not fault
        if fresh:
            # keep the sample as floats for the held cycles too (the law runs on floats)
            m = m.tolist() if isinstance(m, np.ndarray) else [float(v) for v in m]
            self._u_f = u = self.deadband.step_floats(m)
            out.u[:] = u
            self._excess_f = ex = (excess.tolist() if isinstance(excess, np.ndarray)
                                   else [float(v) for v in excess])
            self._excess[:] = ex
            out.isometric[:] = isometric
            iso = out.isometric.tolist()
            self._rate_f = [iso[i] for i in self._rate_src]   # rate mode: iso of the source DOF
            out.foot_on = self.deadman.step(forces, t)
            self._have = True
        dt = 0.0 if self._t_last is None else t - self._t_last
        self._t_last = t
        reason, transition = self.clutch.step(t, fresh, fault, out.foot_on)
        if reason or not self._have:
            self.law.hold()
            out.rate_mode[:] = False
        else:
            if transition == "latch":
                self.law.latch(out.u, t, self.latch_at)
            elif transition == "resume":
                self.law.resume(t)
            self.law.step_floats(self._u_f, self._excess_f, t, dt)
            out.rate_mode[:] = self._rate_f
        out.reason = reason
        out.hold = bool(reason)
        out.engaged = self.clutch.engaged
        return out

    def batch(self, t, m, excess, isometric, forces, fresh=None, fault=None) -> dict:
        """Run many cycles; rows where ``fresh`` is False hold the previous sample, rows where
        ``fault`` is True are rejected samples. Returns (n, ...) arrays; identical to stepping."""
        t = np.asarray(t, dtype=float)
        n = len(t)
        fresh = np.ones(n, bool) if fresh is None else np.asarray(fresh, bool)
        fault = np.zeros(n, bool) if fault is None else np.asarray(fault, bool)
        res = {"position": np.zeros((n, 4)), "velocity": np.zeros((n, 4)),
               "rate_mode": np.zeros((n, 4), bool), "u": np.zeros((n, 4)),
               "hold": np.zeros(n, bool), "reason": np.empty(n, object)}
        for k in range(n):
            o = self.step(float(t[k]), m[k] if fresh[k] else None, excess[k], isometric[k],
                          forces[k], bool(fault[k]))
            res["position"][k] = o.position
            res["velocity"][k] = o.velocity
            res["rate_mode"][k] = o.rate_mode
            res["u"][k] = o.u
            res["hold"][k] = o.hold
            res["reason"][k] = o.reason
        return res
