"""The scene's collision model: capsules of every arm, the table and the patient as boxes.

Bodies (footteleop.robot.capsules): per arm link0 .. link7, hand, shaft; the table and the
patient are axis-aligned boxes ([table] / [patient] of robots/scene.toml). Pairs checked:

    arm - arm        every body of one arm against every body of another (instruments included,
                     also inside the patient: shaft - shaft)
    arm - table      every body against the table (the shafts too: through the patient, the
                     table is the back wall)
    arm - patient    every body against the patient box, except the arm's own shaft

Excluded, and why: pairs of two fixed bodies (link0 against the boxes or another link0: no
motion changes them); an arm's own shaft against the patient (it passes through the abdominal
wall at the trocar by design; what it may hit inside is the table and the other shafts, both
checked); an arm against itself (the Panda's joint limits keep its own links apart; not
modelled). Not modelled: the patient's organs (the box is the abdomen's outline), the cables, the
staff.

Distance of a pair: the closed forms of footteleop.robot.distance (m, negative = overlap).
Which pairs are computed in a cycle: ``PairSet`` (footteleop.robot.pairs: temporal coherence).
Each pair keeps its last exact distance, each capsule of the row arm and each column arm a
cumulative bound on how far its axes have moved; a pair is recomputed only when that lower bound
falls below the caller's threshold (the IK's influence distance, or the report's minimum so far).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .capsules import Capsule, arm_capsules
from .distance import segment_box, segment_segment
from .kernel import ENDPOINTS, chain_tables
from .pairs import PairSet


class Contact(NamedTuple):
    """One pair's closest points. ``d``: distance (m, surface to surface); ``body``: the body's
    index in its arm's capsule list; ``s``: its closest axis point's parameter in [0, 1]; ``p``:
    that point (3 floats, world); ``n``: unit normal from the other body toward this one;
    ``other``: the other body's label; ``v_other``: the other body's closest point velocity
    (3 floats, m/s; zero for the boxes and for arms that do not move)."""

    d: float
    body: int
    s: float
    p: tuple
    n: tuple
    other: str
    v_other: tuple


class ArmBodies:
    """One arm's capsules and their current world endpoints A, B (K, 3) and velocities.

    Motion bounds (m, cumulative over updates): ``moved_caps`` (K floats), capsule k's
    M_k += max(|a_k' - a_k|, |b_k' - b_k|) (a rigid motion displaces the axis points affinely,
    so none moves further than the farther end); ``moved`` += the largest of those (one bound
    for every capsule of the arm, as a PairSet's column).
    """

    def __init__(self, arm):
        self.arm = arm
        self.name = arm.name
        self.caps: list[Capsule] = arm_capsules(arm)
        K = len(self.caps)
        self.names = [c.name for c in self.caps]
        self.radius = np.array([c.radius for c in self.caps])
        self.radius_l = self.radius.tolist()
        self.joint = np.array([c.joint for c in self.caps])
        self.joint_l = self.joint.tolist()
        self.fixed = self.joint == 0
        # joints whose placement is read: the distinct parents of the capsules, in order
        self.joints = sorted(set(self.joint_l))
        pos = {j: k for k, j in enumerate(self.joints)}
        self._jidx = np.array([pos[j] for j in self.joint_l] * 2)       # (2K,) endpoint -> joint
        self._L = np.vstack([np.array([c.a for c in self.caps]), np.array([c.b for c in self.caps])])
        self._Lh = np.hstack([self._L, np.ones((2 * K, 1))])            # (2K, 4) homogeneous
        self.data = arm.model.createData()
        self._P = np.zeros((2 * K, 3))     # endpoints a of every capsule, then every b
        self._V = np.zeros((2 * K, 3))     # their velocities
        self.A, self.B = self._P[:K], self._P[K:]
        self.VA, self.VB = self._V[:K], self._V[K:]
        self.t: float | None = None
        self.moved = 0.0        # m: cumulative bound on how far any axis point has moved
        self.moved_caps = [0.0] * K      # m: the same per capsule
        # the compiled form (footteleop.robot.kernel) where the arm is a chain it handles
        tables = chain_tables(arm.model) if ENDPOINTS is not None else None
        self.compiled = tables is not None
        if self.compiled:
            self._chain, self._place = tables
            self._jid = np.array(self.joint_l * 2, np.int64)           # endpoint -> joint id
            self._Ro = np.zeros((arm.model.njoints, 9))
            self._po = np.zeros((arm.model.njoints, 3))
            self._mc = np.zeros(K)
        self.update(arm.q_home)     # (compiles the kernel, or loads numba's cache, here)
        self.moved = 0.0
        self.moved_caps = [0.0] * K
        if self.compiled:
            self._mc[:] = 0.0
        self.VA[:] = 0.0
        self.VB[:] = 0.0

    def points(self, data) -> np.ndarray:
        """World endpoints (2K, 3) from ``data`` after forward kinematics: every a, then every b."""
        oMi = data.oMi
        H = np.array([oMi[j].homogeneous for j in self.joints])          # (J, 4, 4)
        return np.einsum("kab,kb->ka", H[self._jidx, :3], self._Lh)

    def endpoints(self, data) -> tuple[np.ndarray, np.ndarray]:
        """World endpoints (A, B), each (K, 3), from ``data`` after forward kinematics."""
        P = self.points(data)
        K = len(self.caps)
        return P[:K], P[K:]

    def update(self, q, t: float | None = None) -> None:
        """Move the arm to q (rad); with ``t`` (s) the endpoint velocities are the finite
        difference to the previous update. The compiled form where the arm allows it
        (``compiled``), else :meth:`_update_reference`; the same figures to 1e-12 m."""
        if not self.compiled:
            self._update_reference(q, t)
            return
        q = np.asarray(q, float)
        inv = 1.0 / (t - self.t) if t is not None and self.t is not None and t > self.t else 0.0
        self.moved += ENDPOINTS(q, self._chain, self._place, self._L, self._jid, self._P,
                                self._V, self._mc, inv, self._Ro, self._po)
        self.moved_caps = self._mc.tolist()
        self.t = t
        self._lists()

    def _update_reference(self, q, t: float | None = None) -> None:
        """The reference form: Pinocchio's forward kinematics on the arm's own data, the
        endpoints and the motion bounds in NumPy."""
        pin.forwardKinematics(self.arm.model, self.data, np.asarray(q, float))
        P = self.points(self.data)
        D = P - self._P
        if t is not None and self.t is not None and t > self.t:
            np.multiply(D, 1.0 / (t - self.t), out=self._V)
        # rigid motion is affine along each segment: its axis points move at most as far as
        # the farther of its two ends
        K = len(self.caps)
        e = np.sqrt((D * D).sum(axis=1))
        m = np.maximum(e[:K], e[K:])
        self.moved_caps = [x + y for x, y in zip(self.moved_caps, m.tolist())]
        if self.compiled:
            self._mc[:] = self.moved_caps
        self.moved += float(m.max())
        self._P[:] = P
        self.t = t
        self._lists()

    def _lists(self) -> None:
        # as lists for the float distance code (one conversion per update, not per pair)
        K = len(self.caps)
        Pl, Vl = self._P.tolist(), self._V.tolist()
        self.Al, self.Bl, self.VAl, self.VBl = Pl[:K], Pl[K:], Vl[:K], Vl[K:]


class Box(NamedTuple):
    name: str
    lo: tuple
    hi: tuple


def _box(name, spec) -> Box:
    c, s = np.asarray(spec["center"], float), np.asarray(spec["size"], float)
    return Box(name, tuple((c - 0.5 * s).tolist()), tuple((c + 0.5 * s).tolist()))


class CollisionWorld:
    """Every arm of ``scene`` (footteleop.robot.Scene) as capsules, the table and patient boxes.

    Arms start at q_home; move them with :meth:`update`. :meth:`clearance` gives the smallest
    distance over all checked pairs; footteleop.ik.collision uses :meth:`contacts` for one arm.
    """

    def __init__(self, scene):
        self.scene = scene
        self.arms = {a.name: ArmBodies(a) for a in scene.arms}
        self.boxes = [_box("table", scene.table), _box("patient", scene.patient)]
        self._blo = np.array([b.lo for b in self.boxes])
        self._bhi = np.array([b.hi for b in self.boxes])

    def update(self, name: str, q, t: float | None = None) -> None:
        """Move arm ``name`` to q (rad) at time t (s; for its velocity, see ArmBodies.update)."""
        self.arms[name].update(q, t)

    # ------------------------------------------------------------------ pair rules
    def box_excluded(self, arm: ArmBodies) -> np.ndarray:
        """(K, n_boxes) bool: fixed bodies, and the arm's own shaft against the patient."""
        ex = np.repeat(arm.fixed[:, None], len(self.boxes), axis=1)
        for i, n in enumerate(arm.names):
            if n == "shaft":
                ex[i, [k for k, b in enumerate(self.boxes) if b.name == "patient"]] = True
        return ex

    @staticmethod
    def arm_excluded(a: ArmBodies, b: ArmBodies) -> np.ndarray:
        """(Ka, Kb) bool: pairs of two fixed bodies."""
        return a.fixed[:, None] & b.fixed[None, :]

    def _capsule_pair(self, me: ArmBodies, i, a, b, o: ArmBodies, j) -> Contact:
        oa, ob = o.Al[j], o.Bl[j]
        dist, s, t = segment_segment(a, b, oa, ob)
        p = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]))
        x = (oa[0] + t * (ob[0] - oa[0]), oa[1] + t * (ob[1] - oa[1]), oa[2] + t * (ob[2] - oa[2]))
        n = _unit(p, x)
        va, vb = o.VAl[j], o.VBl[j]
        v = tuple((1.0 - t) * va[k] + t * vb[k] for k in range(3))
        return Contact(dist - me.radius_l[i] - o.radius_l[j], i, s, p, n,
                       f"{o.name}.{o.names[j]}", v)

    def _box_pair(self, me: ArmBodies, i, a, b, box: Box) -> Contact:
        dist, s, c = segment_box(a, b, box.lo, box.hi)
        p = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]))
        n = _unit(p, c) if dist > 1e-9 else (0.0, 0.0, 1.0)   # inside: push up, out of the box
        return Contact(dist - me.radius_l[i], i, s, p, n, box.name, (0.0, 0.0, 0.0))

    def pairs(self, name: str, others=None, **kw) -> PairSet:
        """The checked pairs of arm ``name`` against ``others`` (default: all other arms) and the
        boxes; ``kw``: PairSet's ``tol``, ``coherent``."""
        others = tuple(n for n in self.arms if n != name) if others is None else tuple(others)
        return PairSet(self, name, others, **kw)

    def clearance(self) -> tuple[float, str]:
        """(d_min m, pair label) over every checked pair at the arms' current state (exact; a
        fresh evaluation of every pair, for tests and one-off checks)."""
        best, label = math.inf, ""
        names = list(self.arms)
        for k, n in enumerate(names):
            ps = self.pairs(n, names[k + 1:], coherent=False)
            ps.query(ps.endpoint_fn(), 0.0, 0.0)
            if ps.run_min < best:
                best, label = ps.run_min, ps.label
        return best, label


def _unit(p, x) -> tuple:
    """(p - x) / |p - x|, or +z when the points coincide."""
    dx, dy, dz = p[0] - x[0], p[1] - x[1], p[2] - x[2]
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    return (dx / n, dy / n, dz / n) if n > 1e-12 else (0.0, 0.0, 1.0)


class Clearance:
    """The pairs of ``world`` not involving arm ``exclude`` (the pairs of that arm live in its
    IK's CollisionLimit), for the report: :meth:`observe` after the other arms moved. Minima
    below ``exact_below`` (m) are exact, above it within the PairSets' ``tol``
    (footteleop.robot.pairs); ``kw``: PairSet options."""

    def __init__(self, world: CollisionWorld, exclude: str | None = None,
                 exact_below: float = 0.0, **kw):
        names = [n for n in world.arms if n != exclude]
        self.world = world
        self.exact_below = float(exact_below)
        self.sets = [world.pairs(n, names[k + 1:], **kw) for k, n in enumerate(names)]
        self.observe()

    def observe(self) -> None:
        for ps in self.sets:
            ps.query(ps.endpoint_fn(), ps.me.moved_caps, self.exact_below, moved_max=ps.me.moved)

    def reset(self) -> None:
        for ps in self.sets:
            ps.reset_min()
        self.observe()


def clearance_report(sets) -> dict | None:
    """``min_clearance_mm`` of a report from PairSets: the smallest distance between two arms
    (instruments included) and between an arm and the table / patient, over the run, with the
    pair ("arm.body - arm.body"), mm. None if nothing was checked."""
    sets = list(sets)
    if not sets:
        return None
    arm = min(sets, key=lambda p: p.arm_min)
    env = min(sets, key=lambda p: p.env_min)
    mm = lambda x: float(x * 1e3) if math.isfinite(x) else None  # noqa: E731
    both = min(arm.arm_min, env.env_min)
    return {"min": mm(both), "pair": arm.arm_label if arm.arm_min <= env.env_min else env.env_label,
            "arm_arm": mm(arm.arm_min), "arm_arm_pair": arm.arm_label,
            "arm_environment": mm(env.env_min), "arm_environment_pair": env.env_label}
