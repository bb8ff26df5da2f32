"""Bounding capsules of a Panda arm and its instrument, fitted to the collision meshes.

One capsule per rigid body of the 7-DOF arm: ``link0`` .. ``link7``, ``hand`` (the gripper's
hand and both locked fingers, all fixed to joint 7) and ``shaft`` (the instrument, radius
``shaft_radius`` from the mount point to the tip). Each link capsule bounds every vertex of that
body's collision geometry (example-robot-data's panda collision meshes; the fingers' boxes by
their corners), expressed in the body's parent joint frame:

    axis     the direction of least capsule volume (principal and coordinate axes, refined)
    radius   r = max_i rho_i, rho_i the distance of vertex i from the axis line
    ends     with s_i the vertex's coordinate along the axis, the tightest segment [s0, s1] whose
             capsule still holds every vertex: a vertex beyond an end must lie in that end's
             hemisphere, (s0 - s_i)^2 + rho_i^2 <= r^2, so
             s0 = min_i (s_i + sqrt(r^2 - rho_i^2)),  s1 = max_i (s_i - sqrt(r^2 - rho_i^2))

so the capsule contains the mesh (a conservative stand-in: distances between capsules are lower
bounds of the distances between the meshes). Lengths in m.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import RobotError


class Capsule(NamedTuple):
    name: str          # body name: link0 .. link7, hand, shaft
    joint: int         # parent joint id in the arm's model (0: fixed to the world)
    a: np.ndarray      # (3,) m, segment end in the joint frame
    b: np.ndarray      # (3,) m, the other end
    radius: float      # m


def _fit_axis(X: np.ndarray, u: np.ndarray) -> tuple[float, float, float]:
    """(s0, s1, r) of the tightest capsule about the line c + s u holding the centred points X."""
    s = X @ u
    rho = np.linalg.norm(X - s[:, None] * u, axis=1)
    r = float(rho.max())
    h = np.sqrt(np.maximum(r * r - rho * rho, 0.0))
    s0, s1 = float((s + h).min()), float((s - h).max())
    if s0 > s1:                        # a near-spherical cloud: one point suffices
        s0 = s1 = 0.5 * (s0 + s1)
    return s0, s1, r


def fit_capsule(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(a, b, r): a bounding capsule of ``points`` (n, 3) m (module docstring). The axis is the
    one of least volume pi r^2 (s1 - s0) + 4/3 pi r^3 among the three principal directions, the
    three coordinate axes of the points' frame and a local search around the best of them."""
    P = np.asarray(points, float).reshape(-1, 3)
    if len(P) < 2:
        raise RobotError("fit_capsule: need at least 2 points")
    c = P.mean(axis=0)
    X = P - c

    def volume(u):
        s0, s1, r = _fit_axis(X, u)
        return np.pi * r * r * (s1 - s0) + 4.0 / 3.0 * np.pi * r ** 3

    _, V = np.linalg.eigh(X.T @ X)
    cands = [V[:, k] for k in range(3)] + [np.eye(3)[k] for k in range(3)]
    u = min(cands, key=volume)
    step = 0.2
    rng = np.random.default_rng(0)     # deterministic: the same capsules on every load
    for _ in range(6):                 # shrink a cone of random trial axes around the best
        trials = u + step * rng.standard_normal((24, 3))
        trials /= np.linalg.norm(trials, axis=1)[:, None]
        best = min(trials, key=volume)
        if volume(best) < volume(u):
            u = best
        step *= 0.5
    s0, s1, r = _fit_axis(X, u)
    return c + s0 * u, c + s1 * u, r


_FITS: dict = {}


def _body(name: str) -> str:
    """'panda_link3_0' -> 'link3'; the hand and both fingers -> 'hand'."""
    base = name.rsplit("_", 1)[0].removeprefix("panda_")
    return "hand" if base in ("hand", "leftfinger", "rightfinger") else base


def _vertices(go: pin.GeometryObject) -> np.ndarray:
    """The object's vertices (n, 3) in its parent joint frame."""
    g = go.geometry
    if hasattr(g, "vertices"):
        V = np.asarray(g.vertices(), float) * np.asarray(go.meshScale, float)
    elif hasattr(g, "halfSide"):
        h = np.asarray(g.halfSide, float)
        V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * h
    elif type(g).__name__ in ("Cylinder", "Capsule", "Sphere", "Cone"):
        # primitives (a URDF without meshes, e.g. robots/iiwa14.urdf): points on a polygon
        # circumscribing each rim (radius / cos(pi/n)), so their bounding capsule contains
        # the solid; a sphere / capsule end adds its poles
        n = 16
        r = float(g.radius) / np.cos(np.pi / n)
        h = float(getattr(g, "halfLength", 0.0))
        a = 2 * np.pi * np.arange(n) / n
        ring = np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros(n)])
        zs = (-h, h) if h > 0 else (0.0,)
        V = np.vstack([ring + [0.0, 0.0, z] for z in zs])
        if type(g).__name__ in ("Capsule", "Sphere"):
            V = np.vstack([V, [[0.0, 0.0, h + g.radius], [0.0, 0.0, -h - g.radius]],
                           [ring + [0.0, 0.0, z] for z in (-h - 0.7 * g.radius,
                                                            h + 0.7 * g.radius)][0],
                           [ring + [0.0, 0.0, z] for z in (-h - 0.7 * g.radius,
                                                            h + 0.7 * g.radius)][1]])
    else:
        raise RobotError(f"collision geometry {go.name!r}: unsupported shape {type(g).__name__}")
    M = go.placement
    return V @ M.rotation.T + M.translation


def arm_capsules(arm) -> list[Capsule]:
    """The capsules of ``arm`` (footteleop.robot.Arm): links in kinematic order, then the hand,
    then the shaft. Raises RobotError if the arm has no collision geometry."""
    cm = arm.collision_model
    if cm is None or len(cm.geometryObjects) == 0:
        raise RobotError(f"arm {arm.name!r} has no collision geometry to fit capsules to")
    bodies: dict[str, tuple[int, list[np.ndarray]]] = {}
    for go in cm.geometryObjects:
        body = _body(go.name)
        j, pts = bodies.setdefault(body, (int(go.parentJoint), []))
        if int(go.parentJoint) != j:
            raise RobotError(f"collision body {body!r} of arm {arm.name!r} spans two joints")
        pts.append(_vertices(go))
    order = sorted(bodies, key=lambda b: (bodies[b][0], b))
    caps = []
    for body in order:
        j, pts = bodies[body]
        P = np.vstack(pts)
        key = (P.shape, hash(P.tobytes()))
        if key not in _FITS:          # the three arms share their links: fit each once
            _FITS[key] = fit_capsule(P)
        a, b, r = _FITS[key]
        caps.append(Capsule(body, j, a, b, r))
    fl = arm.model.frames[arm.flange_frame]
    M = fl.placement
    a = M.act(np.array([0.0, 0.0, arm.mount_offset]))
    b = M.act(np.array([0.0, 0.0, arm.mount_offset + arm.shaft_length]))
    caps.append(Capsule("shaft", int(fl.parentJoint), a, b, float(arm.shaft_radius)))
    return caps
