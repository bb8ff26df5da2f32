"""The 1 kHz hot path's float/list fast paths against independent array forms of the same
equations: deadband and hybrid law (vectorised NumPy references), mapping step = transform, RCM
target = the pin.exp3 product, IK step = a dense solve of the three levels, guard reasons, and
the pipeline's step loop = its replay on subject 9 (synthetic) with the key invariants.
(The speed itself is measured by ``footteleop bench profile``, not here.)"""

import math

import numpy as np
import pinocchio as pin
import pytest

from footteleop.command import Deadband, HybridLaw, SampleGuard, load_command_config
from footteleop.ik import RcmIK
from footteleop.paths import resolve_recording
from footteleop.recording import read_recording
from footteleop.robot import load_scene
from footteleop.teleop import Pipeline

DT = 1e-3


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def rec():
    try:
        return read_recording(resolve_recording("subject09.csv"))
    except Exception:
        from footteleop.subjects.cohort import cohort_params
        from footteleop.subjects.model import simulate

        return simulate(cohort_params()[8])


def _law_reference(L, u, excess, t, dt, state):
    """The hybrid law of command/law.py written on arrays (r0, u0, rho in ``state``): two
    passes, the second with tilt's lower limit at the coupled floor of the first's insertion
    (insertion does not depend on tilt, so the second pass keeps it)."""
    r0, u0, rho, t_latch = state
    lo = L.lo.copy()
    for _ in range(2 if L.tilt_floor is not None else 1):
        raw = L.sg * (u - u0) + r0 + rho
        w = np.clip(L.sk * excess[L.source], -L.rate_max, L.rate_max)
        if L.engage_ramp > 0:
            w = w * min(1.0, max((t - t_latch) / L.engage_ramp, 0.0))
        a = np.clip((L.hi - raw) * L._inv_brake, 0, 1) * L.rate_max
        b = np.clip((raw - lo) * L._inv_brake, 0, 1) * L.rate_max
        w = np.maximum(np.minimum(w, a), -b)
        raw = raw + w * dt
        r = np.clip(raw, lo, L.hi)
        if L.tilt_floor is not None:
            lo[1] = max(L.lo[1], float(L.tilt_floor.floor(r[2])))
    rho = rho + w * dt
    w = np.where(r != raw, 0.0, w)
    return r, w, (r0, u0, rho, t_latch)


@pytest.mark.parametrize("floor", [False, True], ids=["box", "tilt_floor"])
def test_law_and_deadband_float_paths_equal_array_references(floor):
    from footteleop.tilt_floor import TiltFloor

    cfg = load_command_config()
    r_init = [0.0, 0.0, 0.1, 0.0]
    if floor:   # the shipped [rcm] floor, the command started shallow so the sines cross it
        fl = TiltFloor.from_limits(math.radians(-20), 0.02, math.radians(-12), 0.04)
        cfg = cfg.with_limits([-2, math.radians(-20), 0.02, -2], [2, 1, 0.2, 2], fl)
        r_init = [0.0, math.radians(-10), 0.04, 0.0]
    a = cfg.arrays()
    L = HybridLaw(a["source"], a["sign"], a["gain"], a["rate_gain"], a["rate_max"], a["lo"],
                  a["hi"], cfg.engage_ramp, cfg.limit_brake, r_init=r_init,
                  tilt_floor=cfg.tilt_floor)
    db = Deadband(L.source, [[-0.3, 0.2], [-0.1, 0.4], [0.0, 0.0], [-0.5, 0.5]])
    rng = np.random.default_rng(1)
    n = 6000
    tt = np.arange(n) * DT
    # D = (x, y, phi, theta) drive pan, insertion, roll, tilt: with the floor, tilt and insertion
    # in phase so that both go low together
    m = 1.6 * np.sin(2 * np.pi * tt[:, None] / 6.0 + [0.0, 1.0, 2.0, 1.3 if floor else 3.0])
    m += rng.normal(0, 0.02, (n, 4))                              # past +-1 for ~2 s each way
    ex = np.maximum(0.0, np.abs(m) - 1.0) * 50.0 * np.sign(m)   # isometric beyond the boundary
    U = db.batch(m)                                              # vectorised reference
    L.latch(np.zeros(4), 0.0)
    state = (L.r0.copy(), L.u0.copy(), L.rho.copy(), 0.0)
    near = np.inf
    on_floor = 0
    for k in range(n):
        u = db.step(m[k])
        assert np.array_equal(u, U[k])
        r, w = L.step(u, ex[k], 0.1 + k * DT, DT)
        r_ref, w_ref, state = _law_reference(L, U[k], ex[k], 0.1 + k * DT, DT, state)
        assert np.allclose(r, r_ref, rtol=0, atol=1e-12) and np.allclose(w, w_ref, rtol=0, atol=1e-12)
        assert np.allclose(L.rho, state[2], rtol=0, atol=1e-12)
        near = min(near, float(np.min(np.minimum(r - L.lo, L.hi - r))))
        if floor and r[1] <= L.tilt_lower(r[2]) and L.tilt_lower(r[2]) > L.lo[1] + 1e-3:
            on_floor += 1
    assert near < 1e-4                                           # the brake zone was exercised
    assert (on_floor > 100) == floor, on_floor                   # and the raised floor


def test_mapping_step_equals_transform(rec):
    from footteleop.device import FootInterface
    from footteleop.mapping import fit_mapping

    model = fit_mapping("ridge", rec, FootInterface.default())
    F = rec.forces[:: 50][:400]
    D = model.transform(F)
    S = np.array([model.step(f) for f in F])
    assert (D < 0).any() and (D > 0).any()
    assert np.allclose(S, D, rtol=0, atol=1e-12)


def test_rcm_target_floats_equal_exp3_product(scene):
    ik = RcmIK(scene.arm("foot"), config=scene.ik)
    ez, rng = np.array([0.0, 0.0, 1.0]), np.random.default_rng(2)
    for _ in range(200):
        r = rng.uniform([-1, -0.4, 0.02, -2], [1, 0.4, 0.2, 2])
        R0 = pin.exp3(r[0] * ez) @ pin.exp3(r[1] * ik.rcm._u) @ ik.rcm.ref @ pin.exp3(r[3] * ez)
        R, t = ik.target(r)
        assert np.allclose(R, R0, rtol=0, atol=1e-14)
        assert np.allclose(t, ik.trocar + r[2] * R0[:, 2], rtol=0, atol=1e-14)


def _dense_levels(ik, q, r):
    """The module docstring of ik/solver.py written out with numpy.linalg, for an unlimited step."""
    m, d, f = ik.model, ik.data, ik.frame
    pin.computeJointJacobians(m, d, q)
    M = pin.updateFramePlacement(m, d, f)
    J = pin.getFrameJacobian(m, d, f, pin.LOCAL)
    Rt, tt = ik.target(r)
    R, t = M.rotation, M.translation
    w = R.T @ (ik.trocar - t)
    ep = R.T @ (tt - t)
    Mr = R.T @ Rt
    eroll = math.atan2(Mr[1, 0] - Mr[0, 1], Mr[0, 0] + Mr[1, 1])
    wr, wl = ik._wr, ik._wl
    T = np.zeros((6, 6))
    T[0] = [wr, 0, 0, 0, wr * w[2], -wr * w[1]]
    T[1] = [0, wr, 0, -wr * w[2], 0, wr * w[0]]
    T[2, 0] = T[3, 1] = T[4, 2] = 1.0
    T[5, 5] = wl
    Jw = T @ J
    Js = np.diag([1, 1, 1] + [ik.params["singular_length"]] * 3) @ J
    manip = math.sqrt(np.linalg.det(Js @ Js.T)) / ik.manip_home
    assert manip > ik._m_slow                                    # no slow-down in this test
    mu2 = ik._lam0
    tip = np.linalg.norm(ep)
    e = np.r_[wr * w[0], wr * w[1], ep * min(1.0, ik._tip_max / tip),
              wl * np.clip(eroll, -ik._roll_max, ik._roll_max)]
    z = ik._kp * (ik.q_home - q)                                 # q far from the limit zone
    J1, j2 = Jw[:5], Jw[5]
    A1 = J1 @ J1.T + mu2 * np.eye(5)
    dq1 = z + J1.T @ np.linalg.solve(A1, e[:5] - J1 @ z)
    N1 = np.eye(ik.nq) - J1.T @ np.linalg.solve(A1, J1)
    jt = N1 @ j2
    dqr = jt * (e[5] - j2 @ dq1) / (jt @ jt + mu2)
    return dq1 + dqr, manip


def test_ik_step_equals_a_dense_solve_of_the_levels(scene):
    arm = scene.arm("foot")
    ik = RcmIK(arm, config=scene.ik, rcm_limits=scene.rcm_limits)
    rng = np.random.default_rng(5)
    q = arm.q_home.copy()
    checked = 0
    r = ik.home_rcm()
    for _ in range(60):
        r = r + rng.normal(0, [2e-4, 2e-4, 5e-5, 2e-4])         # a slow random walk: no limit
        res = ik.step(q, r)
        assert not res.limited
        dq, manip = _dense_levels(ik, q, r)
        assert np.allclose(res.dq, dq, rtol=0, atol=1e-10 * max(1.0, np.abs(dq).max()))
        assert res.manipulability == pytest.approx(manip, rel=1e-9)
        # r and the equivalent SE3 target give the same bits
        assert np.array_equal(ik.step(q, pin.SE3(*ik.target(r))).q, res.q)
        q = res.q
        checked += 1
    assert checked == 60


def test_guard_reasons_on_the_list_path():
    g = SampleGuard(-20.0, 120.0)
    ok = np.full(8, 5.0)
    assert g.step(ok, 0.0) is None
    for bad, why in ((np.r_[ok[:7], np.nan], "nan"), (np.r_[np.inf, ok[1:]], "nan"),
                     (np.r_[-np.inf, np.inf, ok[2:]], "nan"), (np.full(8, 1e308), "range"),
                     (np.r_[ok[:7], 121.0], "range"), (np.r_[-21.0, ok[1:]], "range"),
                     (ok[:7], "shape")):
        assert g.step(bad, 1.0) == why
    assert g.step(ok, 0.0) == "time"


def test_pipeline_step_loop_equals_replay_and_invariants(rec, scene):
    r1 = rec.select(block="diagonal")
    t = np.asarray(r1.t, float)
    F = np.asarray(r1.forces, float)
    keep = t <= t[0] + 6.0
    t, F = t[keep], F[keep]
    a = Pipeline.from_recording(rec, scene=scene)
    res = a.run(F, t=t)
    b = Pipeline(a.mapping.model, device=a.device, scene=scene, sample_hz=rec.sample_rate_hz)
    tk = res.t
    j = 0
    for k in range(len(tk)):                        # the same zero-order hold, by hand
        fresh = j < len(t) and t[j] <= tk[k] + 1e-12
        o = b.step(F[j] if fresh else None, float(tk[k]))
        j += fresh
        if o.reason in ("disengaged", "input_loss"):
            b.engage()
        assert np.array_equal(o.q, res.q[k]) and np.array_equal(o.r, res.r[k])
        assert np.array_equal(o.r_target, res.r_target[k]) and o.reason == res.reason[k]
    assert (res.reason == "").mean() > 0.9          # it really drove the arm
    assert np.ptp(res.r, axis=0)[[0, 3]].min() > 0.05      # pan and roll moved
    assert np.all(res.q >= a.q_min) and np.all(res.q <= a.q_max)
    assert np.all(np.abs(res.dq) <= a.qd_step * (1 + 1e-12))
    assert res.report["joint_limit_violations"] == 0 == res.report["velocity_limit_violations"]
    assert res.rcm_error.max() < 5e-5 and res.tip_error.max() < 2e-3


def test_command_step_then_account_equals_step(rec, scene):
    """The split cycle (joint command out between the two halves, as the live loop and the scene
    run it) gives the same commands, errors and report as ``step``; and command_step twice in a
    row accounts for the first cycle on its own."""
    r1 = rec.select(block="diagonal")
    t = np.asarray(r1.t, float)[:1500]
    F = np.asarray(r1.forces, float)[:1500]
    a = Pipeline.from_recording(rec, scene=scene)
    b = Pipeline(a.mapping.model, device=a.device, scene=scene, sample_hz=rec.sample_rate_hz)
    for k in range(len(t)):
        oa = a.step(F[k], float(t[k]))
        qa = (oa.q.copy(), oa.command_error, oa.smoothed_error, oa.reason, oa.saturated.copy())
        ob = b.command_step(F[k], float(t[k]))
        q_out = ob.q.copy()
        if k % 7:
            b.account()                      # else: the next command_step accounts first
        assert np.array_equal(q_out, qa[0]) and ob.reason == qa[3]
        if k % 7:
            assert (ob.command_error, ob.smoothed_error) == qa[1:3]
            assert np.array_equal(ob.saturated, qa[4])
        for p in (a, b):
            if p.out.reason in ("disengaged", "input_loss"):
                p.engage()
    b.account()
    ra, rb = a.report(), b.report()
    assert ra["cycles"] == rb["cycles"] == len(t)
    timing = {k for k in ra if "cycle" in k and "us" in k} | {"synthetic"}   # b: no recording
    same = {k: v for k, v in ra.items() if k not in timing}
    assert same == {k: v for k, v in rb.items() if k not in timing}
    assert ra["driving_cycles"] > 1000
    assert a.mapping_shifts == b.mapping_shifts


def test_no_import_inside_the_cycles(rec, scene):
    """After setup, cycles import nothing (a first import inside a cycle stalls it for
    milliseconds: daqp ~5 ms): the solver, the compiled kernels and the stages are all loaded
    by the constructors. Drives both IK forms (a far target makes the step box bind)."""
    import sys

    r1 = rec.select(block="diagonal")
    t = np.asarray(r1.t, float)[:600]
    F = np.asarray(r1.forces, float)[:600]
    p = Pipeline.from_recording(rec, scene=scene)
    before = set(sys.modules)
    for k in range(len(t)):
        o = p.step(F[k], float(t[k]))
        if o.reason in ("disengaged", "input_loss"):
            p.engage()
    ik = p.ik.ik
    ik.step(ik.q_home, ik.home_rcm() + np.array([0.5, 0.3, 0.05, 1.0]))    # the reference form
    assert ik.kernel_fallbacks >= 1
    assert set(sys.modules) - before == set()
