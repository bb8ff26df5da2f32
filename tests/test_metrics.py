"""Metrics: SPARC/LDLJ reference values, foot point, foot-path error, direction accuracy."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from footteleop.directions import DIAGONAL, SINGLE, intent
from footteleop.errors import FootTeleopError
from footteleop.metrics import (
    MetricError, apply_zero_band, direction_accuracy, direction_accuracy_by_code,
    direction_flags, foot_path_error, foot_point, ldlj, path_errors, sparc,
)

T = np.arange(200) * 0.01 - 1.0  # -1 : 0.01 : 0.99
V = np.exp(-5 * T**2)


# ---- smoothness ------------------------------------------------------------------------------
def test_sparc_reference_value():
    assert len(V) == 200
    assert sparc(V, 100.0) == pytest.approx(-1.41403, abs=1e-5)


def test_ldlj_reference_value():
    assert ldlj(V, 100.0) == pytest.approx(-5.81636, abs=1e-5)


def test_smoothness_orders_movements():
    # a bumpy (two-peak) profile is less smooth than the single bell by both measures
    bumpy = V + 0.5 * np.exp(-40 * (T - 0.4) ** 2)
    assert sparc(bumpy, 100.0) < sparc(V, 100.0)
    assert ldlj(bumpy, 100.0) < ldlj(V, 100.0)
    # scale invariance (dimensionless)
    assert sparc(3 * V, 100.0) == pytest.approx(sparc(V, 100.0))
    assert ldlj(3 * V, 100.0) == pytest.approx(ldlj(V, 100.0))


def test_smoothness_errors():
    with pytest.raises(MetricError):
        sparc(np.zeros(50), 100)
    with pytest.raises(FootTeleopError):
        ldlj([1.0, 2.0], 100)
    with pytest.raises(MetricError):
        ldlj(np.ones(10), 100)  # zero jerk


# ---- foot point ------------------------------------------------------------------------------
def test_foot_point_ranges_and_signs():
    d = 0.115
    D = np.array([[0.02, -0.01, np.radians(12.5), np.radians(10)],
                  [0.0, 0.0, -np.radians(12.5), -np.radians(10)]])
    P = foot_point(D)
    assert P[0, 0] == 0.02 and P[0, 1] == -0.01
    chord = np.hypot(d * np.sin(np.radians(12.5)), d - d * np.cos(np.radians(12.5)))
    assert chord == pytest.approx(0.025, abs=1e-4)  # the paper's +-2.5 cm
    assert P[0, 2] == pytest.approx(0.8 * chord) and P[1, 2] == pytest.approx(-0.8 * chord)
    assert P[0, 3] == pytest.approx(0.0200, abs=1e-4)  # d sin 10 deg = 2 cm
    assert P[1, 3] < 0
    np.testing.assert_array_equal(foot_point(np.zeros(4)), np.zeros(4))


# ---- foot-path error -------------------------------------------------------------------------
def test_path_error_on_and_off_path():
    s = np.linspace(0, 0.02, 11)
    on = np.outer(s, intent("LF")) / np.sqrt(2)
    assert foot_path_error(on, "LF") == pytest.approx(0, abs=1e-15)
    off = on + np.array([0, 0, 0, 0.003])  # 3 mm off along theta, orthogonal to LF
    assert foot_path_error(off, "LF") == pytest.approx(0.003)
    # a point behind home projects onto home: error = its norm
    assert path_errors(np.array([[0.0, -0.01, 0, 0]]), "F")[0] == pytest.approx(0.01)
    # diagonal offset: (0.01, 0) for LF path (-1, 1)/sqrt2 -> behind home -> 0.01
    assert path_errors(np.array([[0.01, 0.0, 0, 0]]), "LF")[0] == pytest.approx(0.01)
    # (0, 0.01) for LF: projection 0.01/sqrt2 along u, distance 0.01/sqrt2
    assert path_errors(np.array([[0.0, 0.01, 0, 0]]), "LF")[0] == pytest.approx(0.01 / np.sqrt(2))
    with pytest.raises(MetricError):
        foot_path_error(on, "home")
    with pytest.raises(MetricError):
        foot_path_error(on[:0], "F")


@settings(max_examples=50, deadline=None)
@given(code=st.sampled_from(SINGLE + DIAGONAL), seed=st.integers(0, 1000))
def test_path_error_bounded_by_norm(code, seed):
    P = np.random.default_rng(seed).normal(0, 0.01, (20, 4))
    e = path_errors(P, code)
    assert np.all(e <= np.linalg.norm(P, axis=1) + 1e-15) and np.all(e >= 0)


# ---- zero band and direction accuracy --------------------------------------------------------
BAND = np.array([[-0.3, 0.3], [-0.3, 0.3], [-0.4, 0.4], [-0.4, 0.4]])


def test_apply_zero_band():
    D = np.array([[0.3, -0.31, 0.39, -0.5]])
    np.testing.assert_array_equal(apply_zero_band(D, BAND), [[0, -0.31, 0, -0.5]])
    with pytest.raises(MetricError):
        apply_zero_band(D, BAND[:3])


def test_single_direction_7_of_10():
    D = np.zeros((10, 4))
    D[:7, 1] = 0.8  # correct F
    D[7] = [0.5, 0.8, 0, 0]  # x leaks -> wrong
    D[8] = [0, -0.5, 0, 0]  # wrong sign
    D[9] = [0, 0.8, 0.5, 0]  # phi counts for single directions
    assert direction_accuracy(D, ["F"] * 10) == pytest.approx(0.7)


def test_non_moving_and_home_samples_excluded():
    D = np.zeros((12, 4))
    D[:3, 0] = -1  # L correct
    D[3, 0] = 1  # L wrong
    codes = ["L"] * 8 + ["home"] * 4
    D[8:] = 1.0  # home samples would be wrong if counted
    assert direction_accuracy(D, codes) == pytest.approx(0.75)  # 4 zero L samples don't count
    assert np.isnan(direction_accuracy(np.zeros((3, 4)), ["R"] * 3))
    c, m, k = direction_flags(D, codes)
    assert m.sum() == 4 and k.sum() == 8 and not c[8:].any()


def test_xy_diagonals_on_rotated_axis():
    for code in ("LF", "RF", "LB", "RB"):
        g = intent(code)
        D = np.array([0.7 * g, 0.7 * g + [0, 0, 0.9, 0], 0.7 * g + [0, 0, 0, 0.9],
                      [0.7 * g[0], 0, 0, 0]])
        # on the diagonal: correct; phi ignored; theta counts; single component: off diagonal
        np.testing.assert_array_equal(direction_flags(D, [code] * 4)[0], [1, 1, 0, 0])
    # phi alone is not a movement for diagonals
    assert np.isnan(direction_accuracy(np.array([[0, 0, 0.9, 0]]), ["LF"]))


def test_xtheta_ytheta_diagonals():
    # rotation in the (x, theta) / (y, theta) plane
    assert direction_accuracy(np.array([[-0.6, 0, 0.5, 0.6]]), ["LTU"]) == 1
    assert direction_accuracy(np.array([[-0.6, 0.5, 0, 0.6]]), ["LTU"]) == 0  # y leaks
    assert direction_accuracy(np.array([[0, -0.6, 0, 0.6]]), ["BTU"]) == 1
    assert direction_accuracy(np.array([[0, 0.6, 0, 0.6]]), ["BTU"]) == 0
    assert direction_accuracy(np.array([[0, 0.6, 0, -0.6]]), ["FTD"]) == 1


def test_band_applied_after_rotation():
    # raw LF sample slightly off the diagonal: rotated y' = (x + y)/sqrt2 = 0.07, inside band
    raw = np.array([[-0.5, 0.6, 0.2, 0.1]])
    assert direction_accuracy(apply_zero_band(raw, BAND), ["LF"]) == 0  # band first: y' != 0
    assert direction_accuracy(raw, ["LF"], band=BAND) == 1  # band after rotation
    # single directions: band= gives the same as banding first
    rng = np.random.default_rng(0)
    R = rng.uniform(-1, 1, (200, 4))
    codes = rng.choice(SINGLE, 200)
    assert direction_accuracy(R, codes, band=BAND) == direction_accuracy(
        apply_zero_band(R, BAND), codes)


def test_quadrant_rule():
    raw = np.array([[-0.5, 0.6, 0.0, 0.0], [-0.5, 0.0, 0.0, 0.0]])
    c, m, _ = direction_flags(raw, ["LF", "LF"], rule="quadrant")
    assert list(c) == [True, False] and list(m) == [True, True]


def test_by_code_and_errors():
    D = np.zeros((6, 4))
    D[0:2, 1] = 1  # F correct x2
    D[2, 1] = -1  # F wrong
    D[3:6] = [1, -1, 0, 0]  # RB correct x3
    out = direction_accuracy_by_code(D, ["F"] * 3 + ["RB"] * 3)
    assert list(out) == ["F", "RB"]
    assert out["F"] == pytest.approx(2 / 3) and out["RB"] == 1.0
    assert direction_accuracy(D, ["F"] * 3 + ["RB"] * 3) == pytest.approx(5 / 6)
    with pytest.raises(MetricError, match="unknown direction code"):
        direction_accuracy(D, ["F"] * 5 + ["X"])
    with pytest.raises(MetricError):
        direction_accuracy(D, ["F"] * 5)
    with pytest.raises(MetricError):
        direction_accuracy(D, ["F"] * 6, rule="strict")
