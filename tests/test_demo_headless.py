"""The third-hand demo run headless as a subprocess (verbatim command line), and its report."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from footteleop.paths import resolve_recording
from footteleop.recording import read_recording

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "demos" / "third_hand.py"
DURATION = 20.0   # s of subject 9 (single1 block: F, B, L, R, TU, ... movements)


def run_demo(*args, timeout=900):   # generous: a loaded host runs the replay slowly
    return subprocess.run([sys.executable, str(DEMO), *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    path = tmp_path_factory.mktemp("demo") / "report.json"
    p = run_demo("--replay", "subject09.csv", "--speed", "0", "--no-viewer", "--report", path,
                 "--duration", DURATION)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    return json.loads(path.read_text()), p


def test_report_has_the_documented_fields(report):
    r, _ = report
    for key in ("arms", "samples", "mapping", "rcm_error_mm", "tracking_error_mm",
                "joint_limit_violations", "cycle_us", "synthetic", "per_arm"):
        assert key in r, key
    assert sorted(r["arms"]) == ["foot", "left", "right"]
    assert set(r["per_arm"]) == {"foot", "left", "right"}
    from footteleop.mapping import DEFAULT_MAPPING

    assert r["mapping"] == DEFAULT_MAPPING              # the default mapping
    assert r["synthetic"] is True                       # the shipped cohort is synthetic
    assert r["subject"] == "subject09"
    assert r["subject_model"] == "fitted on single1"
    assert r["interrupted"] is False
    for k in ("p50", "p99"):
        assert r["cycle_us"][k] > 0
    assert r["cycle_us"]["p50"] <= r["cycle_us"]["p99"]


def test_every_recorded_sample_in_the_cut_reached_the_pipeline(report):
    r, _ = report
    rec = read_recording(resolve_recording("subject09.csv"))
    n = int(np.sum(rec.t <= rec.t[0] + DURATION + 1e-9))
    assert r["samples"] == n
    assert r["cycles"] == int(round(DURATION * r["control_rate_hz"])) + 1


def test_accuracy_and_limits_of_all_three_arms(report):
    r, _ = report
    assert r["rcm_error_mm"]["max"] < 0.5
    assert r["tracking_error_mm"]["p99"] < 1.0
    assert r["joint_limit_violations"] == 0
    for name, a in r["per_arm"].items():
        assert a["rcm_error_mm"]["max"] < 0.5, name
        assert a["tracking_error_mm"]["p99"] < 1.0, name
        assert a["joint_limit_violations"] == 0, name
    assert r["per_arm"]["foot"]["pipeline"]["joint_limit_violations"] == 0
    # against the operator's command (the foot arm; docs/demo.md): keys there, mapping kept
    assert r["mapping_shifts"] == 0
    assert r["command_tracking_error_mm"]["max"] >= r["command_tracking_error_mm"]["p50"] >= 0.0
    assert 0.0 <= r["saturated_fraction"] <= 1.0 and "roll_error_deg" in r
    # top level = worst arm
    assert r["rcm_error_mm"]["max"] == max(a["rcm_error_mm"]["max"] for a in r["per_arm"].values())


def test_all_three_arms_actually_moved(report):
    """Zero errors are easy for an arm that stays at home: each must have moved."""
    r, _ = report
    for name in ("foot", "left", "right"):
        assert r["per_arm"][name]["max_joint_excursion_rad"] > 0.02, name


def test_prints_a_summary_and_no_viewer_url(report):
    _, p = report
    assert "viewer at" not in p.stdout
    assert "cycles" in p.stdout and "synthetic" in p.stdout
