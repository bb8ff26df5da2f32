"""Holds that stop where the arm is, and the independent monitor as the pipeline's last stage.

``HoldStage`` sits between the command and the IK of :class:`~footteleop.teleop.Pipeline`:

* **Any hold** (``disengaged``, ``input_loss``, ``fault``, ``deadman``, or a monitor trip)
  replaces the smoother's step by the brake (footteleop.trajectory.brake: Ruckig's velocity
  interface to v = 0 within the ``[stop]`` limits of robots/teleop.toml, ~20-40 ms, <= 2 mm at
  the tip from the fastest allowed speed). A brake that started runs to rest even if the hold
  lifts meanwhile (then the smoother resumes from rest, within its operating limits).
* **At rest and held, the joints are frozen**: the IK is not stepped at all (dq = 0 exactly), so
  its posture and limit terms cannot move the arm in the nullspace of the held RCM target.
* While held, the command law's output is kept at the smoother's (braked) position, so the
  re-latch at engage starts from where the arm stopped, not from the pre-hold target.
* **The monitor** (footteleop.safety.monitor) checks every joint command against the URDF's own
  limits last; a breach keeps the last safe q, resets the smoother there at rest, opens the
  clutch, and the pipeline reports ``reason = "monitor"`` until the operator re-engages.
"""

from __future__ import annotations

import numpy as np

from ..safety import JointMonitor, urdf_joint_limits
from ..errors import RobotError
from ..safety.limits import JointLimits, arm_urdf
from ..trajectory.brake import Brake


class HoldStage:
    """Brake, freeze and monitor for one pipeline (``pipeline``: its trajectory, ik, command,
    windup and arm are used). ``config``: the teleop TOML ([stop]); ``urdf``: the URDF the
    monitor reads (default: example-robot-data's Panda, the scene's arms)."""

    def __init__(self, pipeline, config="teleop.toml", urdf=None):
        self.p = pipeline
        self.brake = Brake.from_config(config, 4, pipeline.dt)
        arm = pipeline.arm
        names = [arm.model.names[j] for j in range(1, arm.model.njoints)]
        try:
            self.limits = urdf_joint_limits(urdf or arm_urdf(pipeline.arm), names)
        except RobotError:
            if urdf is not None:
                raise
            # a robot whose URDF file we cannot read joint by joint (e.g. example-robot-data's
            # UR5): the limits Pinocchio parsed from it, unscaled (still not the IK's copies)
            self.limits = JointLimits(tuple(names), arm.q_min.copy(), arm.q_max.copy(),
                                      arm.v_max.copy(), f"{arm.robot_source} (as parsed)")
        self.monitor = JointMonitor(self.limits, pipeline.dt, pipeline.ik.q)
        self.braking = False
        self.last_frozen = True
        self.frozen_cycles = 0
        self.brakes = 0

    # ---------------------------------------------------------------- per cycle
    def holding(self, co) -> bool:
        """True when this cycle brakes (a hold, or a brake still running). Called first each
        cycle: resets :attr:`last_frozen` (True after a cycle that froze the joints)."""
        self.last_frozen = False
        return co.hold or self.monitor.tripped or self.braking

    def brake_step(self, co) -> bool:
        """One braking cycle; returns True when the IK is to be frozen (held and at rest)."""
        p = self.p
        tr = p.trajectory
        was_rest = self.at_rest_now()
        if not self.braking and not was_rest:
            self.brakes += 1
        rest = self.brake.step(tr.smoother)
        pos, vel, acc = tr.smoother._state
        tr.position[:] = pos
        tr.velocity[:] = vel
        tr.acceleration[:] = acc
        self.braking = not rest
        held = co.hold or self.monitor.tripped
        if held and (co.reason != "fault" or self.monitor.tripped):
            law = p.command.law
            # the re-latch at engage takes law.r as r0: where the arm stopped (a fault hold
            # resumes with its references kept, docs/teleop.md, so its law.r stays)
            np.minimum(np.maximum(tr.position, law.lo), law.hi, out=law.r)
        # at rest since the last cycle: the IK would only move in the nullspace (posture,
        # limit terms) or converge on an unchanged target: freeze it
        frozen = held and was_rest
        if frozen:
            p.ik.dq[:] = 0.0
            self.frozen_cycles += 1
        self.last_frozen = frozen
        return frozen

    def at_rest_now(self) -> bool:
        _, v, a = self.p.trajectory.smoother._state
        return not any(v) and not any(a)

    def check(self) -> str | None:
        """The monitor on the IK's q (in place); on a new breach: hold (see the docstring)."""
        p = self.p
        why = self.monitor.step(p.ik.q)
        if why is None:
            return None
        p.ik.dq[:] = 0.0
        if why != "tripped":
            p.command.disengage()
            r = p.windup.achieved(p.ik.q)
            p.trajectory.smoother.reset(r)
            p.trajectory.position[:] = r
            p.trajectory.velocity[:] = 0.0
            self.braking = False
        return why

    # ---------------------------------------------------------------- clutch
    def engage(self) -> None:
        """The operator re-engages: a monitor trip is cleared (motion from the last safe q)."""
        self.monitor.clear()

    def refusal(self) -> str:
        """Why the pipeline cannot engage now (one line), or "" if it can."""
        cl = self.p.command.clutch
        wd = cl.watchdog
        if wd.fresh(cl._now):
            return ""
        if wd._last is None:
            return "input_loss (no valid sample yet)"
        faults = {k: v for k, v in self.p.guard.faults.items() if v}
        tail = ""
        if faults:
            tail = "; refused so far: " + ", ".join(f"{k} {v}" for k, v in sorted(faults.items()))
            if self.p.last_stage_error:
                tail += f" (last: {self.p.last_stage_error})"
        return (f"input_loss (no valid sample for {(cl._now - wd._last) * 1e3:.0f} ms{tail})")

    def report(self) -> dict:
        return {**self.monitor.report(), "brakes": int(self.brakes),
                "frozen_cycles": int(self.frozen_cycles),
                "stop_a_max": self.brake.a_stop.tolist(), "stop_j_max": self.brake.j_stop.tolist()}
