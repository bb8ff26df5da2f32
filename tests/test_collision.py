"""Collision avoidance: capsule fits, closed-form distances vs references, the velocity damper
in the IK on a scripted collision course (footteleop.ik.course), min_clearance_mm reports."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from footteleop.errors import ConfigError
from footteleop.robot import load_scene
from footteleop.robot.capsules import arm_capsules, fit_capsule
from footteleop.robot.collision import CollisionWorld
from footteleop.robot.distance import (segment_box, segment_box_ref, segment_segment,
                                       segment_segment_ref)

try:
    import coal
except ImportError:  # pragma: no cover
    import hppfcl as coal


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def world(scene):
    return CollisionWorld(scene)


# ------------------------------------------------------------------ distances (hot path vs refs)
def _coal_distance(g1, M1, g2, M2) -> float:
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    return coal.distance(g1, coal.Transform3s(M1.rotation, M1.translation),
                         g2, coal.Transform3s(M2.rotation, M2.translation), req, res)


def _capsule_placement(a, b) -> pin.SE3:
    """Placement of a coal capsule (axis z, centred) spanning a -> b."""
    u = (b - a) / np.linalg.norm(b - a)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, u)
    if np.linalg.norm(v) < 1e-12:
        R = np.eye(3) if u[2] > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        R = pin.exp3(v / np.linalg.norm(v) * math.atan2(np.linalg.norm(v), z @ u))
    return pin.SE3(R, 0.5 * (a + b))


def test_segment_segment_agrees_with_coal_and_sampling():
    rng = np.random.default_rng(1)
    worst_coal = worst_ref = 0.0
    for k in range(120):
        a1, b1, a2, b2 = rng.uniform(-0.2, 0.2, (4, 3))
        if k % 10 == 0:                       # near-parallel and crossing cases too
            b2 = a2 + (b1 - a1) + 1e-7 * rng.standard_normal(3)
        d, s, t = segment_segment(a1.tolist(), b1.tolist(), a2.tolist(), b2.tolist())
        assert 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0
        p, q = a1 + s * (b1 - a1), a2 + t * (b2 - a2)
        assert abs(np.linalg.norm(p - q) - d) < 1e-12          # d is the witnesses' distance
        ref = segment_segment_ref(a1, b1, a2, b2, n=401)
        assert d <= ref + 1e-10                                # never above a sampled pair
        worst_ref = max(worst_ref, ref - d)
        r1, r2 = 0.01, 0.02
        c = _coal_distance(coal.Capsule(r1, np.linalg.norm(b1 - a1)), _capsule_placement(a1, b1),
                           coal.Capsule(r2, np.linalg.norm(b2 - a2)), _capsule_placement(a2, b2))
        if d - r1 - r2 > 1e-4:                                  # coal: separated capsules only
            worst_coal = max(worst_coal, abs(c - (d - r1 - r2)))
    assert worst_ref < 5e-6
    assert worst_coal < 1e-6


def test_segment_box_agrees_with_coal_and_sampling():
    rng = np.random.default_rng(2)
    lo, hi = np.array([-0.1, -0.05, 0.0]), np.array([0.15, 0.05, 0.04])
    box = coal.Box(*(hi - lo))
    M_box = pin.SE3(np.eye(3), 0.5 * (lo + hi))
    worst = 0.0
    for k in range(300):
        a, b = rng.uniform(-0.3, 0.3, (2, 3))
        if k % 7 == 0:
            b = a.copy()                                        # a point
        d, t, c = segment_box(a.tolist(), b.tolist(), tuple(lo), tuple(hi))
        ref = segment_box_ref(a, b, lo, hi, n=20001)
        assert d <= ref + 1e-12
        worst = max(worst, ref - d)
        x = a + t * (b - a)
        assert abs(np.linalg.norm(x - np.array(c)) - d) < 1e-12
        if d > 1e-3 and np.linalg.norm(b - a) > 1e-6:
            r = 0.005
            cd = _coal_distance(coal.Capsule(r, np.linalg.norm(b - a)), _capsule_placement(a, b),
                                box, M_box)
            assert abs(cd - (d - r)) < 1e-6
    assert worst < 1e-4


# ------------------------------------------------------------------ capsule fits
def test_capsules_contain_every_collision_vertex(scene):
    arm = scene.arm("foot")
    caps = {c.name: c for c in arm_capsules(arm)}
    assert set(caps) == {f"link{i}" for i in range(8)} | {"hand", "shaft"}
    for go in arm.collision_model.geometryObjects:
        body = go.name.rsplit("_", 1)[0].removeprefix("panda_")
        body = "hand" if body in ("hand", "leftfinger", "rightfinger") else body
        c = caps[body]
        g = go.geometry
        V = (np.asarray(g.vertices()) if hasattr(g, "vertices") else
             np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * g.halfSide)
        V = V @ go.placement.rotation.T + go.placement.translation
        u = c.b - c.a
        s = np.clip((V - c.a) @ u / max(u @ u, 1e-300), 0.0, 1.0)
        dist = np.linalg.norm(V - (c.a + s[:, None] * u), axis=1)
        assert dist.max() <= c.radius + 1e-9, body
    assert caps["shaft"].radius == pytest.approx(arm.shaft_radius)
    assert np.linalg.norm(caps["shaft"].b - caps["shaft"].a) == pytest.approx(arm.shaft_length)


def test_fit_capsule_is_tight_on_a_sampled_capsule():
    rng = np.random.default_rng(3)
    a, b, r = np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.1, 0.3]), 0.04
    u = (b - a) / np.linalg.norm(b - a)
    d = rng.standard_normal((4000, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    P = a + rng.uniform(0, 1, (4000, 1)) * (b - a) + r * d          # points on its surface
    fa, fb, fr = fit_capsule(P)
    assert fr == pytest.approx(r, rel=0.03)
    assert np.linalg.norm(fb - fa) == pytest.approx(np.linalg.norm(b - a), rel=0.05)


def test_capsule_distance_is_a_lower_bound_of_the_mesh_distance(scene, world):
    """The capsules contain the meshes: capsule distances never exceed coal's mesh distances."""
    foot, right = scene.arm("foot"), scene.arm("right")
    gm = {a.name: a.collision_model for a in (foot, right)}
    data = {}
    for a in (foot, right):
        d = a.model.createData()
        pin.forwardKinematics(a.model, d, a.q_home)
        gd = pin.GeometryData(gm[a.name])
        pin.updateGeometryPlacements(a.model, d, gm[a.name], gd)
        data[a.name] = gd
    fb, rb = world.arms["foot"], world.arms["right"]
    checked = 0
    for i, go in enumerate(gm["foot"].geometryObjects):
        for j, ho in enumerate(gm["right"].geometryObjects):
            if not (go.name.startswith("panda_link7") or go.name.startswith("panda_hand")):
                continue
            mesh = _coal_distance(go.geometry, data["foot"].oMg[i], ho.geometry, data["right"].oMg[j])
            bi = fb.names.index("hand" if "hand" in go.name else "link7")
            bj = rb.names.index(_bodyname(ho.name))
            dc, _, _ = segment_segment(fb.A[bi].tolist(), fb.B[bi].tolist(), rb.A[bj].tolist(),
                                       rb.B[bj].tolist())
            assert dc - fb.radius[bi] - rb.radius[bj] <= mesh + 1e-9
            checked += 1
    assert checked > 10


def _bodyname(n):
    b = n.rsplit("_", 1)[0].removeprefix("panda_")
    return "hand" if b in ("hand", "leftfinger", "rightfinger") else b


# ------------------------------------------------------------------ pair sets, exclusions
def test_world_clearance_matches_brute_force(scene):
    w = CollisionWorld(scene)
    best = math.inf
    names = list(w.arms)
    for k, n in enumerate(names):
        a = w.arms[n]
        for m in names[k + 1:]:
            o = w.arms[m]
            for i in range(len(a.caps)):
                for j in range(len(o.caps)):
                    if a.fixed[i] and o.fixed[j]:
                        continue
                    d, _, _ = segment_segment(a.A[i].tolist(), a.B[i].tolist(), o.A[j].tolist(),
                                              o.B[j].tolist())
                    best = min(best, d - a.radius[i] - o.radius[j])
        for i in range(len(a.caps)):
            for b in w.boxes:
                if a.fixed[i] or (a.names[i] == "shaft" and b.name == "patient"):
                    continue
                d, _, _ = segment_box(a.A[i].tolist(), a.B[i].tolist(), b.lo, b.hi)
                best = min(best, d - a.radius[i])
    d, label = w.clearance()
    assert d == pytest.approx(best, abs=1e-12)
    assert " - " in label


def test_own_shaft_vs_patient_is_excluded_and_others_are_not(world):
    foot = world.arms["foot"]
    ex = world.box_excluded(foot)
    names = [b.name for b in world.boxes]
    i = foot.names.index("shaft")
    assert ex[i, names.index("patient")] and not ex[i, names.index("table")]
    assert ex[foot.names.index("link0")].all()              # fixed: constant distance
    assert not ex[foot.names.index("hand")].any()


def test_jacobian_row_matches_finite_difference(scene):
    """a dq = the change of the pair's distance to first order (data.J in WORLD, point p)."""
    from footteleop.ik.collision import CollisionLimit
    from footteleop.ik.course import _place

    w = CollisionWorld(scene)
    _place(scene, w, "right", (-0.02, -0.03, 0.86))
    foot = scene.arm("foot")
    lim = CollisionLimit(w, "foot", 1e-3, influence_distance=1.0)   # every pair a contact
    d = foot.model.createData()
    q = foot.q_home.copy()
    pin.computeJointJacobians(foot.model, d, q)
    cts = lim.update(q, d)
    G, h = lim.compute_qp_inequalities(d)
    rng = np.random.default_rng(4)
    dq = 1e-6 * rng.standard_normal(7)
    d2 = foot.model.createData()
    pin.forwardKinematics(foot.model, d2, q + dq)
    ends = lim._ends(d2)
    for k, c in enumerate(cts):
        if c.other in ("table", "patient") or c.d < 0:
            continue
        a, b = ends(c.body)
        oname, obody = c.other.split(".")
        o = w.arms[oname]
        j = o.names.index(obody)
        dd, _, _ = segment_segment(a, b, o.A[j].tolist(), o.B[j].tolist())
        change = dd - w.arms["foot"].radius[c.body] - o.radius[j] - c.d
        assert -G[k] @ dq == pytest.approx(change, abs=1e-10)


# ------------------------------------------------------------------ the collision course
COURSES = {"instrument": {}, "table": {},
           # the hand arm drives at the foot arm, which only holds its home target
           "moving": {"ramp_s": 0.5, "hold_s": 2.5, "hand_speed": 0.04}}


@pytest.mark.parametrize("kind", list(COURSES))
def test_collision_course_keeps_clearance_and_rcm(scene, kind):
    from footteleop.ik.course import run_course

    free = run_course(scene, kind, avoid=False, **COURSES[kind])
    held = run_course(scene, kind, avoid=True, **COURSES[kind])
    # without the rows the same course collides (the test can fail)
    assert free["min_clearance"] < 0.0
    assert held["min_clearance"] >= 0.005
    assert held["rcm_error_max"] <= 0.5e-3
    assert held["infeasible_cycles"] == 0 and held["projected_cycles"] > 0
    target = "table" if kind == "table" else "right.shaft"
    assert held["pair"].startswith("foot.shaft") and held["pair"].endswith(target)
    # the arm yields: the tip is held off, not driven through
    assert held["tip_error_final"] > 0.005


def test_scene_collision_config(tmp_path):
    from footteleop.paths import robot_file

    text = robot_file("scene.toml").read_text()
    bad = text.replace("security_distance = 0.005", "security_distance = 0.05")
    p = tmp_path / "scene.toml"
    p.write_text(bad)
    with pytest.raises(ConfigError, match="security_distance"):
        load_scene(p)
    p.write_text(text.replace("enabled = true", "enabled = 1"))
    with pytest.raises(ConfigError, match="enabled"):
        load_scene(p)


def test_disabled_collision_leaves_the_ik_untouched(tmp_path):
    from footteleop.ik.collision import collision_for
    from footteleop.paths import robot_file

    p = tmp_path / "scene.toml"
    p.write_text(robot_file("scene.toml").read_text().replace("enabled = true", "enabled = false"))
    s = load_scene(p)
    assert s.collision["enabled"] is False
    assert collision_for(s, s.arm("foot"), 1e-3) == (None, None)
