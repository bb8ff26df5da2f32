"""Virtual subjects: protocol structure, determinism (bit for bit vs the shipped cohort)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from footteleop.cli import main
from footteleop.directions import BLOCKS, DIAGONAL, SINGLE
from footteleop.recording import read_recording
from footteleop.subjects import SubjectParams, cohort_params, draw_params, shipped_path


def test_simulate_regenerates_shipped_subject_bit_for_bit(tmp_path):
    out = tmp_path / "s.csv"
    p = cohort_params()[0]
    (tmp_path / "p.json").write_text(p.to_json())
    assert main(["simulate", "--params", str(tmp_path / "p.json"), "--out", str(out)]) == 0
    assert out.read_bytes() == shipped_path(1).read_bytes()


def test_shipped_recording_follows_protocol():
    rec = read_recording("subject09.csv")
    assert rec.synthetic and rec.subject == "subject09"
    assert rec.meta["model"].startswith("footteleop.subjects") and rec.meta["seed"] == "1009"
    assert rec.blocks() == list(BLOCKS)
    assert rec.sample_rate_hz == 50.0
    for block, codes in zip(BLOCKS, (SINGLE, SINGLE, DIAGONAL)):
        b = rec.select(block=block)
        assert np.allclose(np.diff(b.t), 0.02)
        rest = b.t[np.argmax(b.target != "home")] - b.t[0]
        assert rest >= 1.0  # each block starts with >= 1 s at rest
        order = [c for i, c in enumerate(b.target) if c != "home" and b.target[i - 1] == "home"]
        assert order == [c for c in codes for _ in range(3)]


def test_params_json_round_trip_and_new_seeds_differ():
    p = draw_params(7, subject="x")
    q = SubjectParams.from_dict(json.loads(p.to_json()))
    assert q == p
    assert draw_params(8).mixing != p.mixing
    assert draw_params(7, subject="x") == p


def test_params_recorded_in_metadata():
    rec = read_recording("subject01.csv")
    assert SubjectParams.from_dict(json.loads(rec.meta["params"])) == cohort_params()[0]
