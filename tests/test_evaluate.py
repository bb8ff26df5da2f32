"""``footteleop evaluate`` on a shipped subject: JSON shape; bad recordings exit 2."""

from __future__ import annotations

import json

from footteleop.cli import main
from footteleop.mapping import DEFAULT_MAPPING, MAPPINGS


def test_evaluate_json_shape(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["evaluate", "subject03.csv", "--no-loto", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["subject"] == "subject03" and d["default"] == DEFAULT_MAPPING
    assert d["normalise"] == "calibration" and d["other"]["normalise"] == "block"
    assert set(d["methods"]) == set(MAPPINGS) == set(d["other"]["methods"])
    assert d["protocols"][DEFAULT_MAPPING] == "v2" and d["protocols"]["kinematic"] == "v1"
    for r in d["methods"].values():
        assert set(r) == {"set1", "set2", "set3", "set3_heldout"}
        assert all(0.0 <= a <= 1.0 for a in r.values())
    text = capsys.readouterr().out
    assert "synthetic" in text and DEFAULT_MAPPING in text
    # calibration scales first, the paper's per-block min-max second, both labelled
    assert text.index("calibration scales") < text.index("per-block min-max")
    assert "set1 (train)" in text and "set1 LOTO" in text


def test_evaluate_one_method_and_bad_file(tmp_path, capsys):
    out = tmp_path / "k.json"
    assert main(["evaluate", "subject03.csv", "--method", "kinematic", "--json", str(out)]) == 0
    r = json.loads(out.read_text())["methods"]
    assert list(r) == ["kinematic"] and 0.0 <= r["kinematic"]["set1_loto"] <= 1.0
    assert f"evaluate: wrote {out}" in capsys.readouterr().err       # says where it wrote
    bad = tmp_path / "bad.csv"
    bad.write_text("t,f1\n0,1\n")
    assert main(["evaluate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv:1" in err and err.count("\n") == 1
