"""PairSet's temporal coherence (footteleop.robot.pairs) against its reference form: the cached
lower bounds never exceed the exact distances, the IK's contacts are exactly those of a fresh
evaluation of every pair, the report's minimum is exact below the threshold and within ``tol``
above it, and the IK with the cache steps bit for bit as without it. Motions are synthetic
(random walks and jumps of the joints)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from footteleop.ik.collision import CollisionLimit
from footteleop.robot import load_scene
from footteleop.robot.collision import CollisionWorld


@pytest.fixture(scope="module")
def scene():
    return load_scene()


def _walk(arm, rng, n, speed=0.6, jump_every=97):
    """n joint vectors: a random walk (rad/s scale ``speed``) with a jump now and then."""
    q = arm.q_home.copy()
    lo, hi = arm.model.lowerPositionLimit, arm.model.upperPositionLimit
    v = np.zeros_like(q)
    out = []
    for k in range(n):
        v = 0.98 * v + 0.02 * speed * rng.standard_normal(q.size) * 10.0
        q = np.clip(q + v * 1e-3, lo, hi)
        if k % jump_every == jump_every - 1:
            q = np.clip(q + 0.05 * rng.standard_normal(q.size), lo, hi)
        out.append(q.copy())
    return out


def _exact(lim, data):
    """Reference: every pair evaluated afresh at the state in ``data`` (Contact or None)."""
    return lim.pairs.exact(lim._ends(data))


@pytest.mark.parametrize("d_i", [0.02, 0.15])
def test_cached_bounds_contacts_and_minima_match_the_exact_form(scene, d_i):
    w = CollisionWorld(scene)
    foot, right = scene.arm("foot"), scene.arm("right")
    lim = CollisionLimit(w, "foot", 1e-3, influence_distance=d_i)
    tol = lim.pairs.tol
    data = foot.model.createData()
    rng = np.random.default_rng(7)
    Qf, Qr = _walk(foot, rng, 1500), _walk(right, rng, 1500, speed=0.3)
    m_arm = m_env = math.inf
    n_contacts = 0
    for k, (qf, qr) in enumerate(zip(Qf, Qr)):
        if k % 3 == 0:                       # the hand arm moves too (the columns' bound)
            w.update("right", qr, k * 1e-3)
        pin.forwardKinematics(foot.model, data, qf)
        cts = lim.update(qf, data)
        ref = _exact(lim, data)
        # the bounds are lower bounds of the exact distances (checked before observe)
        lbs = lim.pairs.lower_bounds(lim.moved_caps())
        for i, row in enumerate(ref):
            for c, ct in enumerate(row):
                if ct is not None:
                    assert lbs[i][c] <= ct.d + 1e-12
        lim.observe()
        flat = [ct for row in ref for ct in row if ct is not None]
        want = [(ct.body, ct.other, ct.d) for ct in flat if ct.d < d_i]
        assert [(ct.body, ct.other, ct.d) for ct in cts] == want
        n_contacts += len(want)
        m_arm = min([m_arm] + [ct.d for ct in flat if ct.other not in ("table", "patient")])
        m_env = min([m_env] + [ct.d for ct in flat if ct.other in ("table", "patient")])
        for got, true in ((lim.pairs.arm_min, m_arm), (lim.pairs.env_min, m_env)):
            assert true <= got <= true + tol + 1e-15
            if true < d_i:
                assert got == true
    # the coherence skipped most of the work, and the test saw contacts for the larger d_i
    assert lim.pairs.evaluations < 0.2 * len(Qf) * lim.pairs.n_pairs
    if d_i > 0.1:
        assert n_contacts > 0


def test_reach_bounds_every_capsule_point_motion(scene):
    """sum_i |dq_i| R[i, k] >= the largest displacement of capsule k's ends (random steps)."""
    w = CollisionWorld(scene)
    foot = scene.arm("foot")
    lim = CollisionLimit(w, "foot", 1e-3)
    d0, d1 = foot.model.createData(), foot.model.createData()
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(300):
        q0 = pin.randomConfiguration(foot.model)
        q1 = q0 + rng.uniform(-0.3, 0.3, q0.size) * (rng.random(q0.size) < 0.5)
        pin.forwardKinematics(foot.model, d0, q0)
        pin.forwardKinematics(foot.model, d1, q1)
        e0, e1 = lim._ends(d0), None
        P0 = [e0(i) for i in range(len(lim.bodies.caps))]
        e1 = lim._ends(d1)
        bound = np.abs(q1 - q0) @ lim.reach
        for k, (a0, b0) in enumerate(P0):
            a1, b1 = e1(k)
            moved = max(np.linalg.norm(np.subtract(a1, a0)), np.linalg.norm(np.subtract(b1, b0)))
            assert moved <= bound[k] + 1e-12
            worst = max(worst, moved / bound[k] if bound[k] > 0 else 0.0)
    assert worst > 0.5       # the bound is not vacuous


def test_ik_with_the_cache_steps_as_without_it(scene):
    """The instrument course (footteleop.ik.course): the IK with the coherent PairSet and with
    the reference form (every pair every cycle) give the same q, bit for bit."""
    from footteleop.ik import RcmIK
    from footteleop.ik.course import MEET, _place, r_at

    foot = scene.arm("foot")
    runs = []
    for coherent in (True, False):
        w = CollisionWorld(scene)
        _place(scene, w, "right", MEET, steps=1500)
        ik = RcmIK(foot, 1e-3, config=scene.ik)
        lim = CollisionLimit(w, "foot", 1e-3, config=scene.collision, coherent=coherent)
        ik.limit = lim
        tip0 = ik.target(ik.home_rcm())[1]
        goal = np.asarray(MEET) + 0.03 * (np.asarray(MEET) - tip0) / np.linalg.norm(MEET - tip0)
        q, Q = foot.q_home.copy(), []
        for k in range(1600):
            a = min(1.0, k / 1200)
            q = ik.step(q, r_at(ik, tip0 + a * (goal - tip0))).q
            lim.observe()
            Q.append(q.copy())
        runs.append((np.array(Q), lim.run_min, lim.counts(), lim.pairs.evaluations))
    (Qa, ma, ca, ea), (Qb, mb, cb, eb) = runs
    assert ca["projected_cycles"] > 0            # the rows acted: the test can fail
    assert np.array_equal(Qa, Qb)
    assert ca == cb and ma == mb and ma < 0.02   # below d_i the report is exact
    assert ea < 0.5 * eb


def test_primed_bounds_first_update_elsewhere_and_a_cheap_first_report(scene):
    """The bounds are primed at q_home in setup (CollisionLimit._prime): a run that starts far
    from home still gets exactly the contacts and minima of the reference form, home's distances
    never enter the run's minima, and the report's first query (and the first after reset_min)
    evaluates a few pairs, not all of them (PairSet._seed)."""
    w = CollisionWorld(scene)
    foot = scene.arm("foot")
    lim = CollisionLimit(w, "foot", 1e-3, influence_distance=0.15)
    assert lim.pairs.evaluations == 0 and math.isinf(lim.pairs.run_min)
    lim.observe()                                    # no update yet: nothing to report
    assert math.isinf(lim.pairs.run_min)
    data = foot.model.createData()
    rng = np.random.default_rng(11)
    lo, hi = foot.model.lowerPositionLimit, foot.model.upperPositionLimit
    for trial in range(3):
        # the first run starts at home (as the pipeline does), the others far from it (a jump
        # the primed bounds must cover); then a short walk
        jump = 0.0 if trial == 0 else 0.6
        q = np.clip(foot.q_home + rng.uniform(-jump, jump, foot.q_home.size), lo, hi)
        if trial:
            lim.reset()
        for k in range(40):
            q = np.clip(q + 2e-3 * rng.standard_normal(q.size), lo, hi)
            pin.forwardKinematics(foot.model, data, q)
            e0 = lim.pairs.evaluations
            cts = lim.update(q, data)
            ref = [ct for row in _exact(lim, data) for ct in row if ct is not None]
            assert [(c.body, c.other, c.d) for c in cts] == \
                [(c.body, c.other, c.d) for c in ref if c.d < 0.15]
            lim.observe()
            if k == 0:
                first = lim.pairs.evaluations - e0
                m_arm = m_env = math.inf
            m_arm = min([m_arm] + [c.d for c in ref if c.other not in ("table", "patient")])
            m_env = min([m_env] + [c.d for c in ref if c.other in ("table", "patient")])
            for got, true in ((lim.pairs.arm_min, m_arm), (lim.pairs.env_min, m_env)):
                assert true <= got <= true + lim.pairs.tol + 1e-15
        # a run that starts at home: its first cycle evaluates a few pairs, not all 215 (after
        # a jump of 0.6 rad per joint the bounds are spent and about half are evaluated)
        if trial == 0:
            assert first < 0.1 * lim.pairs.n_pairs, (first, lim.pairs.n_pairs)
