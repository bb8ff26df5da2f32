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
Which pairs are computed in a cycle: ``PairSet`` (temporal coherence). Each pair keeps its last
exact distance and each arm a cumulative bound on how far its capsule axes have moved; a pair is
recomputed only when that lower bound falls below the caller's threshold (the IK's influence
distance, or the smallest distance so far for the report's exact minimum).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .capsules import Capsule, arm_capsules
from .distance import segment_box, segment_segment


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
    """One arm's capsules and their current world endpoints A, B (K, 3) and velocities."""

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
        self.update(arm.q_home)
        self.moved = 0.0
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
        """Move the arm to q (rad): forward kinematics on the arm's own data; with ``t`` (s) the
        endpoint velocities are the finite difference to the previous update."""
        pin.forwardKinematics(self.arm.model, self.data, np.asarray(q, float))
        P = self.points(self.data)
        D = P - self._P
        if t is not None and self.t is not None and t > self.t:
            np.multiply(D, 1.0 / (t - self.t), out=self._V)
        # rigid motion is affine along each segment: its axis points move at most as far as
        # the farther of its two ends
        self.moved += float(np.sqrt((D * D).sum(axis=1).max()))
        self._P[:] = P
        self.t = t
        # as lists for the float distance code (one conversion per update, not per pair)
        K = len(self.caps)
        Pl, Vl = P.tolist(), self._V.tolist()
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

    def pairs(self, name: str, others=None) -> "PairSet":
        """The checked pairs of arm ``name`` against ``others`` (default: all other arms) and the
        boxes."""
        others = tuple(n for n in self.arms if n != name) if others is None else tuple(others)
        return PairSet(self, name, others)

    def clearance(self) -> tuple[float, str]:
        """(d_min m, pair label) over every checked pair at the arms' current state (exact; a
        fresh evaluation of every pair, for tests and one-off checks)."""
        best, label = math.inf, ""
        names = list(self.arms)
        for k, n in enumerate(names):
            ps = self.pairs(n, names[k + 1:])
            ps.query(ps.endpoint_fn(), 0.0, 0.0)
            if ps.run_min < best:
                best, label = ps.run_min, ps.label
        return best, label


def _unit(p, x) -> tuple:
    """(p - x) / |p - x|, or +z when the points coincide."""
    dx, dy, dz = p[0] - x[0], p[1] - x[1], p[2] - x[2]
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    return (dx / n, dy / n, dz / n) if n > 1e-12 else (0.0, 0.0, 1.0)


class PairSet:
    """The pairs of one arm (rows: its bodies) against other arms' bodies and the boxes
    (columns), with temporal coherence: a pair is evaluated exactly only when its lower bound

        lb = d(t_e) - (moved_row(t) - moved_row(t_e)) - (moved_col(t) - moved_col(t_e))

    falls below max(threshold, run_min), d(t_e) being its exact distance when last evaluated and
    ``moved`` each arm's cumulative bound on how far any point of its capsule axes has moved
    (m; the distance between two capsules changes at most by the sum of the two axes' motions).
    ``arm_min`` / ``arm_label`` (arm - arm pairs) and ``env_min`` / ``env_label`` (arm - box
    pairs): the smallest exact distance seen and its pair (m), the exact minimum over every
    query, since every pair that could have been below it was evaluated; ``run_min`` / ``label``
    the smaller of the two.
    """

    def __init__(self, world: CollisionWorld, name: str, others: tuple):
        self.world, self.name, self.others = world, name, tuple(others)
        me = world.arms[name]
        self.me = me
        self.cols = []
        owner, masks = [], []
        for k, o in enumerate(self.others):
            ob = world.arms[o]
            self.cols += [(ob, j) for j in range(len(ob.caps))]
            owner += [k] * len(ob.caps)
            masks.append(world.arm_excluded(me, ob))
        self.cols += [(None, k) for k in range(len(world.boxes))]
        owner += [len(self.others)] * len(world.boxes)     # the boxes never move
        masks.append(world.box_excluded(me))
        self._owner = np.array(owner)
        self._movers = [world.arms[o] for o in self.others]
        self.excluded = np.hstack(masks)
        self.base = np.where(self.excluded, np.inf, -np.inf)   # -inf: never evaluated
        self._flat = self.base.reshape(-1)
        self._ncol = self.base.shape[1]
        self._base_min = -np.inf
        self._is_box = np.arange(self._ncol) >= len(self.cols) - len(world.boxes)
        self._is_box_l = self._is_box.tolist()
        self.evaluations = 0
        self.reset_min()

    def endpoint_fn(self):
        """Endpoints of the row arm's capsule i from its ArmBodies state (a, b as lists)."""
        A, B = self.me.A.tolist(), self.me.B.tolist()
        return lambda i: (A[i], B[i])

    def query(self, ends, moved_row: float, threshold: float, track: bool = True) -> list:
        """Contacts (footteleop.robot.collision.Contact) with d < threshold (m) at the current
        state. ``ends(i)`` -> (a, b): the row capsule i's world endpoints now (called only for
        the pairs evaluated); ``moved_row``: the row arm's cumulative motion bound (m).
        ``track``: also evaluate every pair that could be below the minima (exact run minima);
        without it only the pairs that could be below ``threshold`` (the IK's need), and the
        minima are updated from those alone."""
        mc = [m.moved for m in self._movers]
        # thresholds of the arm - arm and the arm - box columns (finite: base is +inf where
        # a pair is excluded and must stay so)
        if track:
            ta = min(threshold if threshold > self.arm_min else self.arm_min, 1e9)
            te = min(threshold if threshold > self.env_min else self.env_min, 1e9)
        else:
            ta = te = threshold
        if self._base_min - moved_row - (max(mc) if mc else 0.0) >= (ta if ta > te else te):
            return []                            # no pair can be below its threshold
        mcol = np.array(mc + [0.0])[self._owner]
        LB = self.base - moved_row
        LB -= mcol
        LB -= np.where(self._is_box, te, ta) if ta != te else ta
        todo = np.flatnonzero(LB.reshape(-1) < 0.0).tolist()
        out = []
        w, me, name = self.world, self.me, self.name
        mcl = mcol.tolist()
        cache = {}
        for f in todo:
            i, c = divmod(f, self._ncol)
            if i not in cache:
                cache[i] = ends(i)
            a, b = cache[i]
            o, j = self.cols[c]
            ct = (w._capsule_pair(me, i, a, b, o, j) if o is not None
                  else w._box_pair(me, i, a, b, w.boxes[j]))
            self._flat[f] = ct.d + moved_row + mcl[c]
            self.evaluations += 1
            if self._is_box_l[c]:
                if ct.d < self.env_min:
                    self.env_min, self.env_label = ct.d, f"{name}.{me.names[i]} - {ct.other}"
            elif ct.d < self.arm_min:
                self.arm_min, self.arm_label = ct.d, f"{name}.{me.names[i]} - {ct.other}"
            if ct.d < threshold:
                out.append(ct)
        if todo:
            self._base_min = float(self.base.min())
        return out

    def reset_min(self) -> None:
        """Start a new run: forget the minima (the pair bounds stay valid)."""
        self.arm_min, self.arm_label = math.inf, ""
        self.env_min, self.env_label = math.inf, ""

    @property
    def run_min(self) -> float:
        return min(self.arm_min, self.env_min)

    @property
    def label(self) -> str:
        return self.arm_label if self.arm_min <= self.env_min else self.env_label


class Clearance:
    """The pairs of ``world`` not involving arm ``exclude`` (the pairs of that arm live in its
    IK's CollisionLimit), for the report: :meth:`observe` after the other arms moved."""

    def __init__(self, world: CollisionWorld, exclude: str | None = None):
        names = [n for n in world.arms if n != exclude]
        self.world = world
        self.sets = [world.pairs(n, names[k + 1:]) for k, n in enumerate(names)]
        self.observe()

    def observe(self) -> None:
        for ps in self.sets:
            ps.query(ps.endpoint_fn(), ps.me.moved, 0.0)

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
