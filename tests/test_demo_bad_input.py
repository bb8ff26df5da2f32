"""Bad input to the third-hand demo: one line 'third_hand: error: ...', exit 2, no traceback."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "demos" / "third_hand.py"


def run_demo(*args):
    return subprocess.run([sys.executable, str(DEMO), *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def assert_one_line_error(p, *words):
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr and "Traceback" not in p.stdout
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("third_hand: error: "), lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert "viewer at" not in p.stdout        # failed before any server was started


def test_missing_recording():
    p = run_demo("--replay", "no_such_subject.csv", "--no-viewer", "--speed", "0")
    assert_one_line_error(p, "no_such_subject.csv", "not found")


@pytest.mark.parametrize("body, fault", [
    ("# footteleop-recording: 1\nt,f1,f2,f3,f4,f5,f6,f7,f8\n0,1,2,3,4,5,6,7,8\n"
     "0.02,1,2,oops,4,5,6,7,8\n", "not a number"),
    ("t,f1,f2,f3\n0,1,2,3\n", "missing column"),
    ("", "empty"),
])
def test_malformed_recording(tmp_path, body, fault):
    f = tmp_path / "bad.csv"
    f.write_text(body)
    p = run_demo("--replay", f, "--no-viewer", "--speed", "0")
    assert_one_line_error(p, str(f), fault)


def test_binary_file_as_recording(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    assert_one_line_error(run_demo("--replay", f, "--no-viewer"), str(f))


def test_unknown_mapping():
    p = run_demo("--replay", "subject09.csv", "--mapping", "telepathy", "--no-viewer")
    assert_one_line_error(p, "telepathy", "kinematic")


@pytest.mark.parametrize("content, fault", [
    ("this is not json", "not JSON"),
    ('{"hello": 1}', "not a footteleop mapping"),
    ('{"format": "footteleop-mapping", "method": "ridge"}', "missing key"),
    ('{"format": "footteleop-mapping", "method": "voodoo"}', "unknown mapping method"),
])
def test_bad_subject_model(tmp_path, content, fault):
    f = tmp_path / "model.json"
    f.write_text(content)
    p = run_demo("--replay", "subject09.csv", "--subject-model", f, "--no-viewer")
    assert_one_line_error(p, str(f), fault)


def test_missing_subject_model(tmp_path):
    p = run_demo("--subject-model", tmp_path / "nope.json", "--no-viewer")
    assert_one_line_error(p, "not found")


def main_error(capsys, *args):
    """Run the demo's main() in-process; (exit code, stderr lines)."""
    from footteleop.demo.cli import main

    code = main([str(a) for a in args])
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


def test_subject_model_with_wrong_array_sizes(tmp_path, capsys):
    """A model file of the right format whose arrays are the wrong size for 8 channels."""
    from footteleop.device import FootInterface
    from footteleop.mapping import fit_mapping
    from footteleop.paths import resolve_recording
    from footteleop.recording import read_recording

    m = fit_mapping("kinematic", read_recording(resolve_recording("subject09.csv")),
                    FootInterface.default())
    d = m.to_dict()
    d["home"] = d["home"][:5]
    f = tmp_path / "model.json"
    f.write_text(json.dumps(d))
    code, err = main_error(capsys, "--subject-model", f, "--no-viewer")
    assert code == 2 and len(err) == 1 and err[0].startswith("third_hand: error: "), err
    assert str(f) in err[0]


@pytest.mark.parametrize("args, word", [
    (("--speed", "-1"), "--speed"),
    (("--duration", "0"), "--duration"),
    (("--hands", "telekinesis"), "hand source"),
    (("--screenshot", "x.png", "--no-viewer"), "--no-viewer"),
])
def test_bad_flags(capsys, args, word):
    code, err = main_error(capsys, *args, "--no-viewer")
    assert code == 2 and len(err) == 1 and err[0].startswith("third_hand: error: "), err
    assert word in err[0]
