"""The one-sample path ``Mapping.step`` (the 1 kHz loop) equals the batch reference
``transform`` for every built-in method and every structure of ``combo`` (RFF or not, the
interaction block or not), after a JSON round trip and a copy, with home and scales read live.

Speed is not asserted here (a busy 2-core VM); ``bench profile`` reports it (docs/benchmarks.md).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from footteleop.device import FootInterface
from footteleop.mapping import ComboMapping, ComboPriorMapping, fit_mapping, load_model
from footteleop.recording import read_recording

DEV = FootInterface.default()
#: one point of combo's grid, so that each structure fits in ~1 s
ONE = dict(lambdas=(300.0,), diagonal_weights=(1.0,))


@pytest.fixture(scope="module")
def rec():
    return read_recording("subject03.csv")


@pytest.fixture(scope="module")
def forces(rec):
    # every movement of every block (singles, diagonals), the rests, and a few beyond them
    F = rec.forces[::23]
    return np.vstack([F, F[:40] * 1.5, F[:40] - 3.0])


@pytest.fixture(scope="module")
def combos(rec):
    """combo with each structure: (RFF, interactions) in all four combinations."""
    out = {}
    for ell in (4.0, math.inf):
        for protocol in ("v2", "v1"):
            m = ComboMapping(ells=(ell,), **ONE).fit(rec, DEV, protocol=protocol)
            out[math.isfinite(ell), protocol == "v2"] = m
    return out


def _steps(m, F):
    return np.array([m.step(f) for f in F])


def test_combo_structures_are_the_ones_asked_for(combos):
    for (rff, inter), m in combos.items():
        assert (m.Om.shape[0] == 64) == rff
        assert (m.W1 is not None) == inter
        assert m.W.shape == (4, 8 + 12 * inter + 64 * rff)


@pytest.mark.parametrize("rff", [True, False])
@pytest.mark.parametrize("inter", [True, False])
def test_combo_step_equals_transform(combos, forces, rff, inter):
    m = combos[rff, inter]
    ref = m.transform(forces)
    assert np.abs(ref).max() > 0.5                  # the samples drive the model
    np.testing.assert_allclose(_steps(m, forces), ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.step(m.home), 0.0, rtol=0, atol=1e-12)


def test_combo_step_reads_home_and_scales_live(combos, forces):
    m = copy.deepcopy(combos[True, True])
    m.set_home(m.home + 0.25)                       # a re-tare (teleop's set_home)
    m.hi = m.hi * 1.7                               # a re-assigned scale (model_choice.py)
    m.lo = m.lo * 0.6
    np.testing.assert_allclose(_steps(m, forces[:100]), m.transform(forces[:100]), rtol=0, atol=1e-12)
    assert not np.allclose(m.transform(forces[:100]), combos[True, True].transform(forces[:100]))


def test_combo_copies_keep_their_own_scratch(combos, forces):
    """Copies (shallow and deep) and two models stepped in turn do not share results."""
    a = combos[True, True]
    for b in (copy.copy(a), copy.deepcopy(a)):
        assert b._d.base is b._phi and b._arg.base is b._y      # views rebuilt, not copied
        b.set_home(a.home + 1.0)
        ra, rb = [], []
        for f in forces[:60]:
            ra.append(a.step(f))
            rb.append(b.step(f))
        np.testing.assert_allclose(ra, a.transform(forces[:60]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(rb, b.transform(forces[:60]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("rff", [True, False])
@pytest.mark.parametrize("inter", [True, False])
def test_combo_json_round_trip_steps_the_same(combos, forces, tmp_path, rff, inter):
    m = combos[rff, inter]
    back = load_model(m.save(tmp_path / "m.json"))
    np.testing.assert_array_equal(back.transform(forces), m.transform(forces))
    np.testing.assert_allclose(_steps(back, forces), m.transform(forces), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(_steps(back, forces), _steps(m, forces))    # to the bit


@pytest.fixture(scope="module")
def prior_model(rec):
    return ComboPriorMapping(ells=(4.0,), rhos=(0.2,), alphas=(0.5,), **ONE).fit(rec, DEV)


@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.0])
def test_combo_prior_step_equals_transform(prior_model, forces, alpha):
    m = copy.deepcopy(prior_model)
    m.rho, m.alpha = 0.2, 0.0
    plain = m.transform(forces)
    m.alpha = alpha                                 # every strength of the prior, not just the chosen
    ref = m.transform(forces)
    np.testing.assert_allclose(_steps(m, forces), ref, rtol=0, atol=1e-12)
    # with a prior, it moved samples: the comparison covers its float path
    assert (np.abs(plain - ref).max() > 1e-2) == (alpha > 0)


@pytest.mark.parametrize("name", ["ridge", "kinematic", "ica"])
def test_other_methods_step_equals_transform(rec, forces, name):
    m = fit_mapping(name, rec, DEV)
    # kinematic: recorded forces only (the device model refuses the scaled ones)
    F = rec.forces[::23] if name == "kinematic" else forces
    np.testing.assert_allclose(_steps(m, F), m.transform(F), rtol=0, atol=1e-12)


def test_step_accepts_what_it_accepted(combos):
    m = combos[True, True]
    f = m.home + 0.4
    want = m.step(f)
    np.testing.assert_array_equal(m.step(f.tolist()), want)            # a list
    np.testing.assert_array_equal(m.step(f[None, :]), want)           # a (1, 8) row
    np.testing.assert_array_equal(m.step(f.astype(np.float32)), m.step(f.astype(np.float32).astype(float)))
    assert m.step(f) is not m.step(f)                                  # a fresh array per call
    with pytest.raises(ValueError):
        m.step(np.zeros(7))


def test_kinematic_step_follows_home_and_falls_back_like_the_batch(rec):
    """The home pose is recomputed after a re-tare; where the single-sample pose refuses the
    lengths the batch fallback (Gauss-Newton least squares) gives the row, as in ``_raw``."""
    from footteleop.errors import KinematicsError

    dev = FootInterface.default()
    m = fit_mapping("kinematic", rec, dev)
    F = rec.forces[::97]
    m.step(F[0])
    m.set_home(rec.forces[len(rec) // 2])
    np.testing.assert_allclose(_steps(m, F), m.transform(F), rtol=0, atol=1e-12)

    def refuse(*a, **k):
        raise KinematicsError("refused (test)")

    dev.pose_from_forces = refuse             # instance attribute: this device only
    np.testing.assert_allclose(_steps(m, F), np.array([m.transform(f)[0] for f in F]),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["kinematic", "ica", "ridge", "combo", "combo_prior"])
def test_a_fitted_model_and_its_saved_copy_have_one_layout(rec, tmp_path, name):
    """Every matrix of a fitted model has the memory order its JSON copy loads with (C): a
    transposed (F-order) view takes another BLAS path in ``F @ W.T``, which on some CPUs differs
    in the last bit, so the model a session fitted and the one it saved would step apart."""
    m = fit_mapping(name, rec)
    back = load_model(m.save(tmp_path / "m.json"))
    for k, v in vars(m).items():
        w = getattr(back, k, None)
        if isinstance(v, np.ndarray) and v.ndim == 2 and isinstance(w, np.ndarray):
            assert v.flags["C_CONTIGUOUS"] == w.flags["C_CONTIGUOUS"], (name, k)
    F = rec.forces[::23]                 # physical forces (the kinematic model checks them)
    np.testing.assert_array_equal(back.transform(F), m.transform(F))
