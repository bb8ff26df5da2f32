"""``Brake``: the stop profile of every hold, to zero velocity within the stop limits (Ruckig).

A hold (deadman, input loss, guard fault, operator, safety monitor) must stop the tip where it
is, not where the last command pointed: the normal smoother (smoother.py) would carry on to its
position target at its operating limits (tens of mm from full speed). The brake instead runs
Ruckig's *velocity* interface towards ``v = 0, a = 0`` per RCM coordinate, starting from the
smoother's current state (position, velocity, acceleration), with its own limits ``a_stop``,
``j_stop`` (robots/teleop.toml ``[stop]``). Per coordinate, from speed v0 at zero acceleration
with v0 >= a^2 / j (a jerk ramp, constant deceleration, a jerk ramp back to 0):

    t_stop = v0 / a + a / j                         (s)
    d_stop = v0 (v0 / (2 a) + a / (2 j))            (rad or m)

With the shipped limits (pan, tilt 30 deg/s at 3000 deg/s^2 and 3e5 deg/s^3; insertion 50 mm/s
at 2.5 m/s^2 and 250 m/s^3; roll 90 deg/s at 3000 deg/s^2): pan/tilt stop in 20 ms over 0.30 deg
(1.05 mm at the tip at 0.2 m insertion), insertion in 30 ms over 0.75 mm, roll in 40 ms (roll
turns the shaft about its own axis: the tip does not move). All at once, the tip moves at most
~1.6 mm (the three displacements are orthogonal). Tested in tests/test_holds.py.

Each call is one control cycle; it writes the new state back into the smoother
(``Smoother.reset``), so the smoother resumes from rest when the hold lifts, with no jump. A
Ruckig error (it cannot happen with finite states and positive limits) stops at once.
"""

from __future__ import annotations

import math

import numpy as np
from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig, RuckigError, Synchronization

from ..config import load_toml
from ..errors import ConfigError
from ..paths import robot_file

#: pan, tilt, roll in deg (config units), insertion in m
_CONV = np.array([math.pi / 180, math.pi / 180, 1.0, math.pi / 180])
DEFAULT_A_STOP = np.array([3000.0, 3000.0, 2.5, 3000.0]) * _CONV      # rad/s^2, m/s^2
DEFAULT_J_STOP = np.array([3.0e5, 3.0e5, 250.0, 3.0e5]) * _CONV       # rad/s^3, m/s^3


def stop_time(v0, a, j) -> np.ndarray:
    """t_stop (s) from speed |v0| at zero acceleration (formula in the module docstring; for
    v0 < a^2 / j the profile never reaches a: t = 2 sqrt(v0 / j))."""
    v0, a, j = (np.abs(np.asarray(x, float)) for x in (v0, a, j))
    return np.where(v0 >= a * a / j, v0 / a + a / j, 2.0 * np.sqrt(v0 / j))


def stop_distance(v0, a, j) -> np.ndarray:
    """d_stop (rad or m) from speed |v0| at zero acceleration (module docstring)."""
    v0, a, j = (np.abs(np.asarray(x, float)) for x in (v0, a, j))
    return np.where(v0 >= a * a / j, v0 * (v0 / (2 * a) + a / (2 * j)), v0 * np.sqrt(v0 / j))


class Brake:
    """Jerk-limited stop to rest, one :meth:`step` per control cycle while a hold lasts.

    dofs, dt (s); a_stop, j_stop: (dofs,) stop deceleration and jerk (rad/s^2, m/s^2 / per s^3).
    ``step(smoother) -> bool``: advance the smoother's state one cycle toward rest; True once
    at rest (velocity and acceleration exactly 0: the position no longer changes).
    """

    def __init__(self, dofs: int = 4, dt: float = 1e-3, a_stop=DEFAULT_A_STOP,
                 j_stop=DEFAULT_J_STOP):
        self.dofs, self.dt = int(dofs), float(dt)
        lim = {}
        for name, v in (("a_stop", a_stop), ("j_stop", j_stop)):
            a = np.broadcast_to(np.asarray(v, float), (self.dofs,)).copy()
            if not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise ConfigError(f"Brake: {name} must be {self.dofs} positive finite numbers, "
                                  f"got {v!r}")
            lim[name] = a
        self.a_stop, self.j_stop = lim["a_stop"], lim["j_stop"]
        self._otg = Ruckig(self.dofs, self.dt)
        self._inp = InputParameter(self.dofs)
        self._out = OutputParameter(self.dofs)
        inp = self._inp
        inp.control_interface = ControlInterface.Velocity
        inp.synchronization = Synchronization.No
        inp.max_velocity = [1e6] * self.dofs          # not used by the velocity interface
        inp.max_acceleration = self.a_stop.tolist()
        inp.max_jerk = self.j_stop.tolist()
        inp.target_velocity = [0.0] * self.dofs
        inp.target_acceleration = [0.0] * self.dofs
        self._zero = [0.0] * self.dofs
        self.errors = 0

    @classmethod
    def from_config(cls, config="teleop.toml", dofs: int = 4, dt: float = 1e-3) -> "Brake":
        """From robots/teleop.toml ``[stop]`` (``a_max``, ``j_max`` in deg/s^2, m/s^2, deg/s^2
        order pan, tilt, insertion, roll; per s^3 for jerk); defaults when absent."""
        p = robot_file(str(config))
        t = load_toml(p).get("stop", {})
        out = {}
        for key, default in (("a_max", DEFAULT_A_STOP), ("j_max", DEFAULT_J_STOP)):
            if key in t:
                try:
                    v = np.asarray(t[key], float)
                except (TypeError, ValueError):
                    raise ConfigError(f"{p} [stop]: {key} must be 4 numbers, got {t[key]!r}") from None
                if v.shape != (4,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
                    raise ConfigError(f"{p} [stop]: {key} must be 4 positive finite numbers "
                                      f"(pan, tilt, insertion, roll), got {t[key]!r}")
                out[key] = v * _CONV
            else:
                out[key] = default
        return cls(dofs, dt, out["a_max"], out["j_max"])

    def step(self, smoother) -> bool:
        p, v, a = smoother._state
        if not any(v) and not any(a):
            return True
        inp, out = self._inp, self._out
        inp.current_position = list(p)
        inp.current_velocity = list(v)
        inp.current_acceleration = list(a)
        try:
            res = self._otg.update(inp, out)
        except RuckigError:
            res = Result.Error
        if int(res) < 0:                       # cannot happen with finite states: stop at once
            self.errors += 1
            smoother.reset(p, self._zero, self._zero)
            return True
        if res == Result.Finished:             # at rest within this cycle: exactly zero
            smoother.reset(out.new_position, self._zero, self._zero)
            return True
        smoother.reset(out.new_position, out.new_velocity, out.new_acceleration)
        return False
