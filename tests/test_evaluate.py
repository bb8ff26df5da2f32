"""``footteleop evaluate`` on a shipped subject: JSON shape; bad recordings exit 2."""

from __future__ import annotations

import json

from footteleop.cli import main
from footteleop.mapping import DEFAULT_MAPPING, MAPPINGS


def test_evaluate_json_shape(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["evaluate", "subject03.csv", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["subject"] == "subject03" and d["default"] == DEFAULT_MAPPING
    assert set(d["methods"]) == set(MAPPINGS)
    for r in d["methods"].values():
        assert set(r) == {"set1", "set2", "set3"}
        assert all(0.0 <= a <= 1.0 for a in r.values())
    text = capsys.readouterr().out
    assert "synthetic" in text and DEFAULT_MAPPING in text


def test_evaluate_one_method_and_bad_file(tmp_path, capsys):
    out = tmp_path / "k.json"
    assert main(["evaluate", "subject03.csv", "--method", "kinematic", "--json", str(out)]) == 0
    assert list(json.loads(out.read_text())["methods"]) == ["kinematic"]
    assert f"evaluate: wrote {out}" in capsys.readouterr().err       # says where it wrote
    bad = tmp_path / "bad.csv"
    bad.write_text("t,f1\n0,1\n")
    assert main(["evaluate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv:1" in err and err.count("\n") == 1
