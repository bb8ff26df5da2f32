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


def test_reproduce_json_shape_and_both_normalisations(tmp_path, capsys):
    """``reproduce --normalise block --json``: today's shape ({"default", "methods": {name:
    {"setN": {"mean", "sd", "per_subject"}}}}), set1_loto beside set1, the other normalisation
    under "other"; the printout gives calibration scales first."""
    import shutil

    from footteleop.paths import SUBJECTS_DIR

    d = tmp_path / "cohort"
    d.mkdir()
    shutil.copy(SUBJECTS_DIR / "subject05.csv", d)
    out = tmp_path / "t.json"
    assert main(["reproduce", "--dir", str(d), "--normalise", "block", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["default"] == DEFAULT_MAPPING and doc["normalise"] == "block"
    assert set(doc["methods"]) == set(MAPPINGS) and doc["other"]["normalise"] == "calibration"
    for m, r in doc["methods"].items():
        assert {"set1", "set1_loto", "set2", "set3"} <= set(r)
        for v in r.values():
            assert set(v) == {"mean", "sd", "per_subject"} and list(v["per_subject"]) == ["subject05"]
    text = capsys.readouterr().out
    assert text.index("calibration scales") < text.index("per-block min-max")
    assert "set 1 (training)" in text and "set 1 (LOTO)" in text
