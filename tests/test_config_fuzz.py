"""Hypothesis fuzz of the config loaders (robots/*.toml) and the model loaders (mapping JSON,
subject params): random values at random keys of the shipped files, random extra keys and
deletions, and random whole documents. Every outcome is either a load whose values pass the
schema or a ConfigError / ModelError / RobotError; never another exception."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from footteleop.config import load_toml
from footteleop.errors import ConfigError, ModelError, RobotError
from footteleop.paths import robots_dir

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ALLOWED = (ConfigError, ModelError, RobotError)
FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


# ------------------------------------------------------------------ a small TOML writer
def _key(k) -> str:
    return json.dumps(str(k))


def _val(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_val(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    raise TypeError(type(v))


def _is_aot(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def toml_dumps(doc: dict) -> str:
    lines: list[str] = []

    def emit(table: dict, prefix: list[str]) -> None:
        for k, v in table.items():
            if not isinstance(v, dict) and not _is_aot(v):
                lines.append(f"{_key(k)} = {_val(v)}")
        for k, v in table.items():
            path = ".".join(_key(p) for p in prefix + [k])
            if isinstance(v, dict):
                lines.append(f"[{path}]")
                emit(v, prefix + [k])
            elif _is_aot(v):
                for item in v:
                    lines.append(f"[[{path}]]")
                    emit(item, prefix + [k])

    emit(doc, [])
    return "\n".join(lines) + "\n"


def test_writer_round_trips_the_shipped_files():
    for name in ("scene.toml", "teleop.toml", "foot_interface.toml"):
        doc = load_toml(robots_dir() / name)
        assert tomllib.loads(toml_dumps(doc)) == doc


# ------------------------------------------------------------------ strategies
scalars = st.one_of(
    st.booleans(), st.integers(-10**6, 10**6), st.integers(-2**63, 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, -1, 1e12, 1e-12, 1000]),
    st.text(max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=9), st.dictionaries(st.text(min_size=1, max_size=6), inner, max_size=3)),
    max_leaves=12)


def _paths(doc, prefix=()):
    """Every key path in doc (dict keys; list indices of arrays of tables and of values)."""
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            if isinstance(v, (dict, list)):
                out += _paths(v, prefix + (i,))
            else:
                out.append(prefix + (i,))
    return out


def _get_parent(doc, path):
    for p in path[:-1]:
        doc = doc[p]
    return doc


@st.composite
def mutated(draw, doc: dict, json_like: bool = False):
    """A deep copy of ``doc`` with one to three mutations: set, delete or add a key."""
    d = json.loads(json.dumps(doc, allow_nan=True))
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(d)
        op = draw(st.sampled_from(["set", "set", "set", "delete", "add"]))
        path = draw(st.sampled_from(paths)) if paths else ()
        if not path:
            op = "add"
        v = draw(st.one_of(st.none(), values) if json_like else values)
        if op == "set":
            _get_parent(d, path)[path[-1]] = v
        elif op == "delete":
            parent = _get_parent(d, path)
            if isinstance(parent, dict):
                del parent[path[-1]]
        else:
            parent = _get_parent(d, path) if path else d
            if isinstance(parent, dict):
                parent[draw(st.text(min_size=1, max_size=8))] = v
    return d


def _write_toml(path: Path, doc: dict) -> bool:
    try:
        path.write_text(toml_dumps(doc))
    except (TypeError, UnicodeEncodeError):     # None, or text the file system refuses
        return False
    return True


# ------------------------------------------------------------------ robots/*.toml
SCENE = load_toml(robots_dir() / "scene.toml")
TELEOP = load_toml(robots_dir() / "teleop.toml")
FOOT = load_toml(robots_dir() / "foot_interface.toml")


@FUZZ
@given(doc=mutated(TELEOP))
def test_fuzz_teleop_toml(tmp_path, doc):
    from footteleop.command import load_command_config
    from footteleop.teleop.pipeline import PipelineConfig

    p = tmp_path / "teleop.toml"
    if not _write_toml(p, doc):
        return
    try:
        pc = PipelineConfig.load(p)
        cc = load_command_config(p)
    except ALLOWED:
        return
    assert 0 < pc.rate_hz <= 1e4 and pc.filter in ("one_euro", "moving_average", "none")
    for a in cc.axes:
        assert all(math.isfinite(x) for x in (a.gain, a.rate_gain, a.rate_max, *a.limits))
        assert a.limits[0] < a.limits[1] and a.rate_max > 0
    assert cc.force_min < cc.force_max and 0 < cc.deadman_tolerance <= cc.deadman_release
    assert math.isfinite(cc.input_timeout) and cc.input_timeout > 0


@FUZZ
@given(doc=mutated(FOOT))
def test_fuzz_foot_interface_toml(tmp_path, doc):
    from footteleop.device.config import DeviceConfig

    p = tmp_path / "foot_interface.toml"
    if not _write_toml(p, doc):
        return
    try:
        cfg = DeviceConfig.from_toml(p)
    except ALLOWED:
        return
    for a in (cfg.base_points, cfg.mobile_points, cfg.k, cfg.pretension, cfg.workspace):
        assert np.all(np.isfinite(a))
    assert np.all(cfg.k > 0) and cfg.travel > 0 and cfg.s0 > 0 and np.all(cfg.workspace > 0)


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(doc=mutated(SCENE))
def test_fuzz_scene_toml(tmp_path, doc):
    """The scene builds models and solves homes when valid: fewer examples."""
    from footteleop.robot import load_scene

    p = tmp_path / "scene.toml"
    if not _write_toml(p, doc):
        return
    try:
        s = load_scene(p)
    except ALLOWED:
        return
    assert np.all(np.isfinite(s.rcm_limits)) and np.all(s.rcm_limits[:, 0] < s.rcm_limits[:, 1])
    assert all(math.isfinite(v) for v in s.ik.values())
    for a in s.arms:
        assert np.all(np.isfinite(a.q_home)) and np.all(a.q_home >= a.q_min) and np.all(a.q_home <= a.q_max)
        assert a.rcm_error(a.q_home) < 1e-5


@FUZZ
@given(doc=st.dictionaries(st.text(min_size=1, max_size=10), values, max_size=6))
def test_fuzz_random_documents(tmp_path, doc):
    from footteleop.command import load_command_config
    from footteleop.device.config import DeviceConfig
    from footteleop.robot import load_scene

    p = tmp_path / "any.toml"
    if not _write_toml(p, doc):
        return
    for load in (load_scene, load_command_config, DeviceConfig.from_toml):
        with pytest.raises(ALLOWED):
            load(p)


# ------------------------------------------------------------------ subject models
def _models():
    """One valid saved model per method, without a fit (loading never refits): the kinematic
    model's fields with each method's params (shapes as the fits write them)."""
    from footteleop.device import FootInterface
    from footteleop.mapping import KinematicMapping

    m = KinematicMapping()
    m.home, m.fitted = FootInterface.default().home_forces.copy(), True
    base = m.to_dict()
    rng = np.random.default_rng(0)
    W = rng.normal(size=(4, 8)).tolist()
    return {
        "kinematic": base,
        "ridge": {**base, "method": "ridge",
                  "params": {"W": W, "sigma": [1.0] * 8, "lambda": 10.0, "targets": "progress"}},
        "ica": {**base, "method": "ica", "seed": 0,
                "params": {"T": W, "zscore_mean": [5.6] * 8, "zscore_sigma": [0.5] * 8,
                           "n_components": 1, "random_state": 0, "max_iter": 1000, "tol": 1e-4}},
    }


MODELS = _models()


@FUZZ
@given(method=st.sampled_from(sorted(MODELS)), data=st.data())
def test_fuzz_mapping_models(tmp_path, method, data):
    from footteleop.mapping import load_model

    doc = data.draw(mutated(MODELS[method], json_like=True))
    p = tmp_path / "model.json"
    p.write_text(json.dumps(doc, allow_nan=True))
    try:
        m = load_model(p)
    except ALLOWED as exc:
        assert str(p) in str(exc) and "\n" not in str(exc)
        return
    assert np.all(np.isfinite(m.home)) and np.all(m.hi > 0) and np.all(m.lo > 0)
    zb = m.zero_band
    assert zb.shape == (4, 2) and np.all(np.isfinite(zb)) and np.all(zb[:, 0] < zb[:, 1])
    D = m.transform(np.tile(m.home, (3, 1)) + 1.0)
    assert D.shape == (3, 4)


@FUZZ
@given(data=st.data())
def test_fuzz_subject_params(data):
    from footteleop.subjects import SubjectParams, draw_params

    doc = data.draw(mutated(draw_params(2).to_dict(), json_like=True))
    try:
        p = SubjectParams.from_dict(doc, "params.json")
    except ALLOWED as exc:
        assert "params.json" in str(exc) and "\n" not in str(exc)
        return
    assert 0 < p.sample_rate_hz <= 1e4
    assert np.all(np.isfinite(np.asarray(p.mixing, float))) and np.shape(p.mixing) == (4, 4)
    assert np.shape(p.even) == (8, 4) and len(p.lag) == 4 and len(p.diag_balance) == 12
