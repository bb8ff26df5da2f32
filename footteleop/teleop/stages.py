"""The pipeline's stages as small classes with ``step()`` and ``batch()`` (docs/teleop.md).

Each wraps one package's object and fixes what the pipeline needs from it; the heavy lifting
stays in that package. Per-sample stages (signal, mapping, modes) run when a new valid sample
arrives; per-cycle stages (command, trajectory, IK) run every control cycle.

    SignalStage      raw forces (8,) N -> filtered raw forces (8,) N (live filter)
    MappingStage     filtered forces (8,) -> m (4,) normalised DOFs (subject model)
    ModesStage       filtered forces (8,) -> isometric (4,) bool, excess (4,) N, N, N m, N m
    TrajectoryStage  r target (4,), target velocity (4,), velocity-mode flags -> smoothed r (4,)
    IKStage          q (7,), smoothed r (4,) -> q, dq, rcm_error, tip_error (m)
"""

from __future__ import annotations


import numpy as np

from ..errors import ConfigError


class SignalStage:
    """Live filter on the raw readings (the tare happens inside the subject model, whose
    ``step`` takes raw forces and subtracts its own home, so filter and model stay decoupled).

    ``kind``: "one_euro" (default, low lag; footteleop.signal.OneEuro at the sample rate),
    "moving_average" (the paper's window 9: 80 ms at 50 Hz) or "none".
    """

    def __init__(self, kind: str = "one_euro", sample_hz: float = 50.0):
        from .. import signal as sig

        self.kind = kind
        if kind == "one_euro":
            self.filter = sig.OneEuro(sample_hz)
        elif kind == "moving_average":
            self.filter = sig.MovingAverage(9)
        elif kind == "none":
            self.filter = None
        else:
            raise ConfigError(f"pipeline filter {kind!r} unknown: use one_euro, moving_average or none "
                              "in robots/teleop.toml [pipeline]")
        self._out = np.zeros(8)

    def reset(self) -> None:
        if self.filter is not None:
            self.filter.reset()

    def step(self, forces) -> np.ndarray:
        if self.filter is None:
            self._out[:] = forces
            return self._out
        return self.filter.step(forces, out=self._out)

    def batch(self, forces) -> np.ndarray:
        F = np.asarray(forces, dtype=float)
        return F.copy() if self.filter is None else self.filter.batch(F)


class MappingStage:
    """A subject model (any of footteleop.mapping's: kinematic, ICA, ours) behind one call."""

    def __init__(self, model):
        self.model = model
        self.name = getattr(model, "name", type(model).__name__)
        zb = getattr(model, "zero_band", None)
        self.zero_band = None if zb is None else np.asarray(zb, dtype=float)
        self._out = np.zeros(4)

    def step(self, forces) -> np.ndarray:
        self._out[:] = self.model.step(forces)
        return self._out

    def batch(self, forces) -> np.ndarray:
        F = np.asarray(forces, dtype=float)
        return np.array([self.model.step(f) for f in F]).reshape(len(F), 4)


class ModesStage:
    """Elastic/isometric state per foot DOF from the device model (``device.modes``).

    Uses the device's control-loop form ``modes(f, out=scratch, pose=False)``: while no spring is
    bottomed it skips the forward kinematics (measured on subject 9's synthetic, noisy readings:
    ~2.5 us per sample instead of ~36 us, since noise sends every full pose through
    Gauss-Newton). Equal to ``device.modes_batch`` row by row in flags and excess (tested).
    """

    def __init__(self, device):
        from ..device.fast import ModesScratch

        self.device = device
        self._scratch = ModesScratch()
        self.isometric = self._scratch.isometric
        self.excess = self._scratch.excess

    def step(self, forces):
        ms = self.device.modes(forces, out=self._scratch, pose=False)
        return ms.isometric, ms.excess

    def batch(self, forces):
        F = np.asarray(forces, dtype=float)
        I, E = np.zeros((len(F), 4), bool), np.zeros((len(F), 4))
        for k in range(len(F)):
            I[k], E[k] = self.step(F[k])
        return I, E


class TrajectoryStage:
    """Ruckig smoothing of the RCM coordinates (footteleop.trajectory.Smoother).

    ``velocity_interface``: pass the command's rate-mode flags to the smoother (Ruckig's
    velocity interface while a coordinate is in rate control) or always use the position
    interface with the rate part as target velocity (False; see docs/teleop.md).
    """

    def __init__(self, smoother, velocity_interface: bool = False):
        self.smoother = smoother
        self.velocity_interface = bool(velocity_interface)
        self._vm = np.zeros(4, dtype=bool)
        self._all_position = [False] * 4
        self.position = np.zeros(4)
        self.velocity = np.zeros(4)
        self.acceleration = np.zeros(4)

    def step(self, target, target_velocity, rate_mode):
        vm = self._all_position        # position interface for every DOF
        if self.velocity_interface:
            self._vm[:] = rate_mode
            vm = self._vm.tolist()
        # lists in and out: Ruckig's Python API takes and returns lists (no array round trip)
        p, v, a = self.smoother.step_lists(np.asarray(target, float).tolist(),
                                           np.asarray(target_velocity, float).tolist(), vm)
        self.position[:] = p
        self.velocity[:] = v
        self.acceleration[:] = a
        return self.position, self.velocity, self.acceleration

    def step_lists(self, target: list, target_velocity: list, rate_mode):
        """:meth:`step` on lists: the smoother's (p, v, a) lists (do not modify); of the arrays
        only ``position`` is updated (a CycleOutput's r_smoothed is the shadow's position), the
        shadow of teleop/tracking.py reads the floats."""
        vm = self._all_position
        if self.velocity_interface:
            self._vm[:] = rate_mode
            vm = self._vm.tolist()
        out = self.smoother.step_lists(target, target_velocity, vm)
        self.position[:] = out[0]
        return out

    def batch(self, targets, target_velocities, rate_modes):
        n = len(targets)
        P, V, A = np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 4))
        for k in range(n):
            P[k], V[k], A[k] = self.step(targets[k], target_velocities[k], rate_modes[k])
        return P, V, A


class IKStage:
    """Differential IK about the trocar (footteleop.ik.RcmIK), holding the joint state q."""

    def __init__(self, ik, q0):
        self.ik = ik
        self.q = np.array(q0, dtype=float)
        self.dq = np.zeros_like(self.q)
        self.rcm_error = 0.0
        self.tip_error = 0.0

    def step(self, r):
        res = self.ik.step(self.q, r)
        self.q[:] = res.q
        self.dq[:] = res.dq
        self.rcm_error = res.rcm_error
        self.tip_error = res.tip_error
        return res

    def batch(self, R):
        n = len(R)
        Q, dQ = np.zeros((n, len(self.q))), np.zeros((n, len(self.q)))
        e = np.zeros((n, 2))
        for k in range(n):
            res = self.step(R[k])
            Q[k], dQ[k], e[k] = res.q, res.dq, (res.rcm_error, res.tip_error)
        return Q, dQ, e
