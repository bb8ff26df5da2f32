"""``combo`` (ours, the default) and calibration protocol v2: float path = reference, JSON, no
look at test data, protocol bookkeeping (docs/mapping.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from footteleop.device import FootInterface
from footteleop.directions import DIAGONAL
from footteleop.mapping import ComboMapping, fit_mapping, load_model
from footteleop.mapping.combo import features
from footteleop.mapping.protocol import (HELD_OUT_DIAGONALS, V2_DIAGONALS, calibration_data,
                                         calibration_rows)
from footteleop.recording import read_recording

DEV = FootInterface.default()


@pytest.fixture(scope="module")
def rec():
    return read_recording("subject03.csv")


@pytest.fixture(scope="module")
def model(rec):
    return fit_mapping("combo", rec, DEV)


def test_v2_protocol_rows(rec):
    cal = calibration_data(rec, "v2")
    assert set(cal.block) == {"single1", "diagonal"}
    assert set(cal.target[cal.block == "diagonal"]) == set(V2_DIAGONALS) | {"home"}
    assert not set(HELD_OUT_DIAGONALS) & set(cal.target)
    assert set(HELD_OUT_DIAGONALS) | set(V2_DIAGONALS) == set(DIAGONAL)
    assert len(calibration_data(rec, "v1")) == int(np.sum(rec.block == "single1"))
    # the rest after a held-out movement is dropped, the initial rest kept
    t = np.array(["home", "home", "LF", "LF", "home", "RF", "home", "RB", "home"], dtype=object)
    assert calibration_rows(t, V2_DIAGONALS).tolist() == [1, 1, 0, 0, 0, 1, 1, 0, 0]


def test_fit_never_reads_test_data(rec, model):
    """Scramble single2 and the held-out diagonals: the fitted model is the same to the bit."""
    bad = rec.subset(np.ones(len(rec), bool))
    bad.forces = bad.forces.copy()
    test = (rec.block == "single2") | ((rec.block == "diagonal") & np.isin(rec.target, HELD_OUT_DIAGONALS))
    bad.forces[test] = np.random.default_rng(0).uniform(0, 30, (int(test.sum()), 8))
    m2 = fit_mapping("combo", bad, DEV)
    assert m2.protocol == model.protocol == "v2"
    np.testing.assert_array_equal(m2.W, model.W)
    np.testing.assert_array_equal(m2.hi, model.hi)


def test_step_float_path_equals_reference(rec, model):
    F = rec.forces[::37][:200]
    ref = model.transform(F)
    z = (F - model.home) / model.sigma
    np.testing.assert_allclose(features(z, model.W1, model.Om, model.b) @ model.W.T, model.raw(F),
                               atol=1e-12)
    np.testing.assert_allclose(np.array([model.step(f) for f in F]), ref, rtol=0, atol=1e-12)
    assert np.allclose(model.step(model.home), 0.0, atol=1e-12)     # home maps to exactly 0


def test_json_round_trip_and_no_pickle(model, tmp_path):
    path = model.save(tmp_path / "k.json")
    d = json.loads(path.read_text())
    assert d["method"] == "combo" and d["protocol"] == "v2"
    assert "chosen" in d["info"] and "leave-one-diagonal-out" in d["info"]["cv"]
    back = load_model(path)
    assert isinstance(back, ComboMapping)
    f = model.home + 0.3
    np.testing.assert_array_equal(back.step(f), model.step(f))


def test_v2_mapping_on_a_v1_session_says_v1(rec):
    m = fit_mapping("combo", rec.select(block="single1"), DEV)
    assert m.protocol == "v1" and "leave-one-diagonal-out" not in m.info["cv"]
    assert m.W1 is None and not m.info["interactions"]
