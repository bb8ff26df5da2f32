"""Bounded reading (issue 14): hostile files end in one-line errors naming file and line, in
bounded memory and time, never a traceback or a hang. Recordings here are synthetic (constant
or shipped-cohort forces), written by footteleop.recording."""

import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

from footteleop.errors import InputError, ModelError, RecordingError
from footteleop.input.replay import ReplaySource, resample
from footteleop.mapping import fit_mapping, load_model
from footteleop.recording import Recording, read_recording, write_recording

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HEAD = "# footteleop-recording: 1\n# synthetic: true\nt,f1,f2,f3,f4,f5,f6,f7,f8,block,trial,target\n"
ROW = "0.000000,5.6,5.6,5.6,5.6,5.6,5.6,0.0,0.0,,,\n"


def write(tmp_path, text, name="r.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def one_line(exc) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("cell,what", [
    ("5_6", "column f1: '5_6' is not a number"),      # float("5_6") == 56.0
    ("1" * 1000, "is not a number (plain decimal, at most 40 characters)"),
    ("1" * 5001, "line longer than 4096 bytes"),       # a 5001-digit number
    (" 0x10", "column f1: '0x10' is not a number"),
    ("nan", "column f1: nan is not finite"),
    ("1e999", "column f1: 1e999 is not finite"),
], ids=["underscore", "1000-digit", "5001-digit", "hex", "nan", "overflow"])
def test_numbers_are_plain_decimals(tmp_path, cell, what):
    p = write(tmp_path, HEAD + ROW + ROW.replace("0.000000,5.6", f"0.020000,{cell}", 1))
    with pytest.raises(RecordingError) as e:
        read_recording(p)
    assert one_line(e).startswith(f"{p}:5: ") and what in str(e.value)


def test_trial_with_underscore(tmp_path):
    p = write(tmp_path, HEAD + "0.0,5.6,5.6,5.6,5.6,5.6,5.6,0.0,0.0,single1,1_0,home\n")
    with pytest.raises(RecordingError, match=r":4: trial '1_0' is not an integer"):
        read_recording(p)


@pytest.mark.parametrize("rate", ["abc", "nan", "-50", "1e12", "5_0"])
def test_bad_sample_rate_header(tmp_path, rate):
    p = write(tmp_path, HEAD.replace("# synthetic", f"# sample_rate_hz: {rate}\n# synthetic")
              + ROW)
    with pytest.raises(RecordingError) as e:
        read_recording(p)
    assert f"{p}:2: sample_rate_hz" in one_line(e)


def test_overlong_line_and_200_MB_one_line_file_in_bounded_memory(tmp_path):
    p = write(tmp_path, HEAD + "9" * 5000 + "\n")
    with pytest.raises(RecordingError, match=r":4: line longer than 4096 bytes"):
        read_recording(p)
    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:                  # 200 MB, one line (sparse after the start)
        fh.write(b"t" * 10000)
        fh.truncate(200 << 20)
    import tracemalloc

    tracemalloc.start()
    with pytest.raises(RecordingError, match=r"big.csv:1: line longer than 4096 bytes"):
        read_recording(big)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1 << 20                         # < 1 MB read for a 200 MB file


def test_folder_and_fifo_are_named_for_what_they_are(tmp_path):
    with pytest.raises(RecordingError, match="is a folder, not a recording file"):
        read_recording(tmp_path)
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    with pytest.raises(RecordingError, match=r"is a FIFO \(named pipe\), not a recording file"):
        read_recording(fifo)                     # checked before open(): no hang
    with pytest.raises(ModelError, match=r"is a FIFO \(named pipe\), not a model file"):
        load_model(fifo)
    with pytest.raises(ModelError, match="is a folder, not a model file"):
        load_model(tmp_path)


def test_deep_and_huge_json_models(tmp_path):
    deep = write(tmp_path, "[" * 100_000 + "]" * 100_000, "deep.json")
    with pytest.raises(ModelError) as e:
        load_model(deep)
    assert "nested deeper than 64 levels" in one_line(e)
    digits = write(tmp_path, '{"format": "footteleop-mapping", "x": ' + "1" * 5001 + "}",
                   "digits.json")
    with pytest.raises(ModelError) as e:
        load_model(digits)
    assert "unreadable JSON value" in one_line(e)


def test_absurd_time_spans_refused_before_allocating():
    t = np.array([0.0, 0.02, 1e12])
    F = np.full((3, 8), 5.6)
    with pytest.raises(InputError, match="over the limit"):
        resample(t, F, 1000.0)                   # asked for 7 PiB before
    with pytest.raises(InputError, match="over the limit"):
        ReplaySource("replay:x", t, F)


def test_time_jump_recording_in_the_pipeline_run(tmp_path):
    from footteleop.errors import ConfigError
    from footteleop.teleop import Pipeline

    rec = read_recording("subject09.csv")
    p = Pipeline.from_recording(rec, mapping="kinematic")
    with pytest.raises(ConfigError, match="over the limit"):
        p.run(np.full((3, 8), 5.6), t=np.array([0.0, 0.001, 1e12]))


def test_constant_forces_calibration_is_a_one_line_error():
    rec = read_recording("subject09.csv")
    const = Recording(rec.t, np.full_like(rec.forces, 5.6), rec.block, rec.trial, rec.target,
                      dict(rec.meta))
    with pytest.raises(ModelError) as e:
        fit_mapping("ica", const)
    assert "no variance" in one_line(e) or "no usable variance" in str(e.value)


def _cli(args, cwd, timeout=60):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, "-m", "footteleop", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def test_cli_hostile_files_one_line_no_traceback_no_hang(tmp_path):
    fifo = tmp_path / "model.json"
    os.mkfifo(fifo)
    bad_rate = write(tmp_path, HEAD.replace("# synthetic", "# sample_rate_hz: abc\n# synthetic")
                     + ROW, "rate.csv")
    cases = [
        (["teleop", "--input", "replay:subject09.csv", "--no-viewer", "--no-keys",
          "--subject-model", str(fifo), "--duration", "1"], "not a model file"),
        (["evaluate", str(bad_rate)], "sample_rate_hz 'abc'"),
        (["evaluate", str(tmp_path)], "is a folder"),
        (["emulate", "--replay", str(fifo), "--to", "udp://127.0.0.1:9"], "not a recording"),
    ]
    for args, msg in cases:
        r = _cli(args, tmp_path)              # a hang would raise TimeoutExpired
        assert r.returncode != 0, (args, r.stderr)
        assert "Traceback" not in r.stderr, r.stderr
        err = [ln for ln in r.stderr.strip().splitlines() if "error" in ln]
        assert len(err) == 1 and msg in err[0], (args, r.stderr)
