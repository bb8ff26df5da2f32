"""Device statics: J vs finite differences, wrench = energy gradient, K vs FD, energy minimum."""

import numpy as np
from hypothesis import given, settings, strategies as st

from footteleop.device import FootInterface

DEV = FootInterface.default()
WS = DEV.workspace
H = 1e-6


def poses(n=40, seed=0, scale=0.95):
    rng = np.random.default_rng(seed)
    P = rng.uniform(-scale, scale, (6 * n, 4)) * WS
    P = P[DEV._reachable(P)]
    # stay clear of bottoming so central differences stay in the smooth region
    dL = DEV.inverse_kinematics_batch(P[:, :3]) - DEV.home_lengths
    return P[dL.max(axis=1) < DEV.config.travel - 1e-4][:n]


def fd(fun, X, h=H):
    cols = []
    for j in range(len(X)):
        e = np.zeros(len(X))
        e[j] = h
        cols.append((fun(X + e) - fun(X - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_structure_matrix_is_dL_dX():
    for P in poses():
        J = DEV.structure_matrix(*P[:3])
        num = fd(lambda X: DEV.inverse_kinematics(*X), P[:3])  # (6, 3)
        np.testing.assert_allclose(J, num.T, atol=1e-8)
        # unit guide directions in the force rows
        np.testing.assert_allclose(np.linalg.norm(J[:2], axis=0), 1.0, atol=1e-12)


def test_wrench_is_energy_gradient():
    for P in poses():
        W = DEV.wrench(*P)
        num = fd(lambda X: DEV.elastic_energy(*X), P)
        if P[3] == 0:
            continue
        np.testing.assert_allclose(W, num, atol=1e-6, rtol=1e-6)


def test_wrench_balances_home_and_restores():
    np.testing.assert_allclose(DEV.wrench(0, 0, 0, 0), np.zeros(4), atol=1e-13)
    assert DEV.wrench(0.01, 0, 0, 0)[0] > 0  # the foot pushes right to hold x+
    assert DEV.wrench(0, -0.01, 0, 0)[1] < 0
    assert DEV.wrench(0, 0, 0.1, 0)[2] > 0
    assert DEV.wrench(0, 0, 0, 0.1)[3] > 0
    # J_s f with the paper's layout: M_x = f7 b7 - f8 b8
    f = DEV.forces_from_pose(0, 0, 0, -0.05)
    b7, b8 = DEV.config.levers
    assert np.isclose(DEV.wrench(0, 0, 0, -0.05)[3], f[6] * b7 - f[7] * b8)


def test_stiffness_matches_fd_of_J_f():
    def W3(X):
        return DEV.structure_matrix(*X) @ DEV.forces_from_pose(*X, 0.0)[:6]

    for P in poses():
        K = DEV.stiffness(*P)
        np.testing.assert_allclose(K[:3, :3], fd(W3, P[:3]), rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose(K[:3, :3], K[:3, :3].T, atol=1e-9)


def test_stiffness_at_home_positive_definite_and_pretension_term():
    K = DEV.stiffness(0, 0, 0, 0)
    assert np.all(np.linalg.eigvalsh(K) > 0)
    J = DEV.structure_matrix(0, 0, 0)
    C = np.diag(DEV.config.k)
    # pulling springs: pretension adds lateral stiffness on top of J C J^T (sec. IV-B, singularities)
    assert np.all(np.diag(K[:3, :3] - J @ C @ J.T) > 0)


def test_energy_single_minimum_at_home():
    n = 41
    g = [np.linspace(-w, w, n) for w in WS[:3]]
    x, y, p = np.meshgrid(*g, indexing="ij")
    E = DEV.elastic_energy(x, y, p)
    assert E[n // 2, n // 2, n // 2] == 0.0
    finite = np.isfinite(E)
    assert np.all(E[finite] >= 0) and np.sum(E[finite] == 0) == 1
    # no other grid local minimum among reachable points (26-neighbourhood; inf outside)
    Ep = np.pad(E, 1, constant_values=np.inf)
    is_min = np.ones_like(E, dtype=bool)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dp in (-1, 0, 1):
                if dx == dy == dp == 0:
                    continue
                nb = Ep[1 + dx : n + 1 + dx, 1 + dy : n + 1 + dy, 1 + dp : n + 1 + dp]
                is_min &= E < nb
    is_min &= finite
    assert np.argwhere(is_min).tolist() == [[n // 2] * 3]
    # pitch: convex, minimum at 0
    th = np.linspace(-WS[3], WS[3], 201)
    Et = DEV.elastic_energy(0, 0, 0, th)
    assert np.argmin(Et) == 100 and np.all(np.diff(np.sign(np.diff(Et))) >= 0)


@settings(max_examples=100, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_energy_descends_towards_home(ux, uy, up):
    """Along the ray to home the energy decreases monotonically (no trapped local minimum)."""
    X = np.array([ux, uy, up]) * WS[:3]
    if not DEV.reachable(*X):
        return
    t = np.linspace(0, 1, 50)[:, None]
    E = DEV.elastic_energy(*(t * X).T)
    assert np.all(np.diff(E) >= -1e-15)
