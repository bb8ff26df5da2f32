"""Direction codes: order, sign conventions, intent vectors."""

import numpy as np
import pytest

from footteleop import directions as d
from footteleop.errors import FootTeleopError


def test_orders_match_paper():
    assert d.SINGLE == ("F", "B", "L", "R", "TU", "TD", "LT", "RT")
    assert d.DIAGONAL == ("LF", "RF", "LB", "RB", "LTU", "RTU", "LTD", "RTD",
                          "FTU", "BTU", "FTD", "BTD")
    assert d.BLOCKS == ("single1", "single2", "diagonal")
    assert d.DOF_NAMES == ("x", "y", "phi", "theta")
    assert d.HOME == "home"


@pytest.mark.parametrize("code, vec", [
    ("F", (0, 1, 0, 0)), ("B", (0, -1, 0, 0)), ("L", (-1, 0, 0, 0)), ("R", (1, 0, 0, 0)),
    ("TU", (0, 0, 0, 1)), ("TD", (0, 0, 0, -1)), ("LT", (0, 0, 1, 0)), ("RT", (0, 0, -1, 0)),
    ("LF", (-1, 1, 0, 0)), ("RB", (1, -1, 0, 0)), ("LTU", (-1, 0, 0, 1)),
    ("RTD", (1, 0, 0, -1)), ("BTU", (0, -1, 0, 1)), ("FTD", (0, 1, 0, -1)),
    ("home", (0, 0, 0, 0)),
])
def test_intent(code, vec):
    np.testing.assert_array_equal(d.intent(code), vec)


def test_diagonals_are_sums_of_two_singles():
    for code in d.DIAGONAL:
        v = d.intent(code)
        assert np.count_nonzero(v) == 2
        a, b = code[0], code[1:]
        np.testing.assert_array_equal(v, d.intent(a) + d.intent(b))


def test_intent_returns_copy():
    v = d.intent("F")
    v[0] = 5
    assert d.intent("F")[0] == 0


def test_validity_and_errors():
    assert all(d.is_valid_code(c) for c in d.SINGLE + d.DIAGONAL + ("home",))
    for bad in ("f", "X", "", None, 3, "TLU"):
        assert not d.is_valid_code(bad)
    with pytest.raises(FootTeleopError, match="unknown direction code"):
        d.intent("FL")
    with pytest.raises(ValueError):
        d.intent("up")


def test_calibration_codes():
    assert d.calibration_codes("x") == ("L", "R")
    assert d.calibration_codes("y") == ("F", "B")
    assert d.calibration_codes("phi") == ("LT", "RT")
    assert d.calibration_codes("theta") == ("TU", "TD")
    assert d.calibration_codes(3) == ("TU", "TD")
    for i, name in enumerate(d.DOF_NAMES):
        a, b = d.calibration_codes(name)
        # the pair spans exactly DOF i, with opposite signs
        assert d.intent(a)[i] == -d.intent(b)[i] != 0
        assert np.count_nonzero(d.intent(a)) == 1
    with pytest.raises(FootTeleopError):
        d.calibration_codes("z")
    with pytest.raises(FootTeleopError):
        d.calibration_codes(4)


def test_block_codes():
    assert d.block_codes("single2") == d.SINGLE
    assert d.block_codes("diagonal") == d.DIAGONAL
    with pytest.raises(FootTeleopError):
        d.block_codes("single3")
    assert d.is_diagonal("LTU") and not d.is_diagonal("TU")
