"""Third-party inputs and mappings by entry point (footteleop.registry), with no change here.

tests/plugin_pkg is a tiny plugin distribution: scheme ``sine://`` and mapping ``springs``. It is
built and installed with pip into a temporary folder, and footteleop finds both through
``importlib.metadata`` entry points only.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import tomllib
from collections import Counter

import numpy as np
import pytest

from build_helpers import ROOT, copy_tree, pip
from footteleop import registry
from footteleop.cli import main
from footteleop.errors import ConfigError, InputError, ModelError
from footteleop.input import open_input
from footteleop.input.openers import BUILTIN
from footteleop.mapping import DEFAULT_MAPPING, MAPPINGS, fit_mapping, load_model, resolve_name

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plugin")
    src = copy_tree(ROOT / "tests" / "plugin_pkg", tmp / "src")
    site = tmp / "site"
    pip("install", "--no-deps", "--target", str(site), str(src))
    assert any(p.name.startswith("footteleop_example_plugin") and p.suffix == ".dist-info"
               for p in site.iterdir())
    return site


@pytest.fixture
def with_plugin(plugin_site, monkeypatch):
    monkeypatch.syspath_prepend(str(plugin_site))
    return plugin_site


def _env(site):
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}


def test_cli_teleop_drives_the_arm_from_a_plugin_scheme(plugin_site, tmp_path):
    report = tmp_path / "r.json"
    p = subprocess.run([sys.executable, "-m", "footteleop", "teleop", "--input",
                        "sine://pedal?seconds=4&rate=500", "--no-viewer", "--no-keys",
                        "--auto-engage", "--duration", "20", "--report", str(report)],
                       env=_env(plugin_site), cwd=tmp_path, capture_output=True, text=True,
                       timeout=300, stdin=subprocess.DEVNULL)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    rep = json.loads(report.read_text())
    assert rep["input"]["uri"].startswith("sine://")
    assert rep["input"]["received"] == 2000                  # 4 s at 500 Hz, every one
    assert rep["loop"]["ended"] == "stream_end" and rep["loop"]["engages"] >= 1
    assert rep["pipeline"]["joint_limit_violations"] == 0
    assert f"wrote report {report.name}" in p.stderr or str(report) in p.stderr


def test_cli_evaluate_with_a_plugin_mapping(plugin_site, tmp_path):
    out = tmp_path / "e.json"
    p = subprocess.run([sys.executable, "-m", "footteleop", "evaluate", "subject09.csv",
                        "--method", "springs", "--json", str(out)], env=_env(plugin_site),
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "method springs" in p.stdout and "ridge" not in p.stdout
    doc = json.loads(out.read_text())
    acc = doc["methods"]["springs"]
    assert set(acc) >= {"set1", "set2", "set3"} and all(0 <= acc[s] <= 1 for s in acc)


def test_plugin_source_in_process_moves_the_tip(with_plugin):
    from footteleop import FootTeleoperator, FootTeleoperatorConfig

    src = open_input("sine://x?seconds=2")
    assert type(src).__module__ == "footteleop_example_plugin.source"
    pans, reasons = [], []
    cfg = FootTeleoperatorConfig(input="sine://x?seconds=6&amplitude=0.6")
    with FootTeleoperator(cfg) as foot:
        assert foot.engage()
        end = time.perf_counter() + 3.5
        while time.perf_counter() < end:
            a = foot.get_action()
            pans.append(a["rcm.pan"])
            reasons.append(a["clutch.reason"])
            time.sleep(0.01)
    # rad: the right/left push swings the pan
    assert np.ptp(pans) > 0.01, f"pan range {np.ptp(pans)}; clutch {Counter(reasons)}"


def test_plugin_mapping_fits_saves_and_loads(with_plugin, tmp_path):
    from footteleop.recording import read_recording

    assert resolve_name("springs") == "springs"
    m = fit_mapping("springs", read_recording("subject09.csv"))
    path = m.save(tmp_path / "m.json")
    m2 = load_model(path)
    assert type(m2).__name__ == "SpringsMapping"
    F = read_recording("subject09.csv").forces[:200]
    assert np.allclose(m.transform(F), m2.transform(F))


def test_unknown_scheme_lists_plugins(with_plugin):
    with pytest.raises(InputError, match=r"plugins: sine:"):
        open_input("nosuch://x")


def _fake_dist(site, name: str, entries: str):
    d = site / f"{name.replace('-', '_')}-0.1.dist-info"
    d.mkdir(parents=True)
    (d / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (d / "entry_points.txt").write_text(entries)


def test_conflicting_names_are_an_error_naming_both(tmp_path, monkeypatch, capsys):
    _fake_dist(tmp_path, "rogue-pedal", "[footteleop.inputs]\nudp = os:getcwd\n"
                                        "[footteleop.mappings]\nridge = os:getcwd\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ConfigError, match=r"'udp' is registered by both footteleop .* and "
                                          r"rogue-pedal"):
        open_input("udp://127.0.0.1:0")
    open_input("replay:subject09.csv")                   # other names still work
    assert main(["teleop", "--input", "udp://127.0.0.1:0", "--no-viewer"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rogue-pedal" in err[0] and "footteleop" in err[0]
    assert MAPPINGS["ridge"].name == "ridge"             # the built-in table is untouched


def test_a_broken_plugin_is_one_line(tmp_path, monkeypatch):
    _fake_dist(tmp_path, "broken-daq", "[footteleop.inputs]\ndaq = no_such_module_xyz:Source\n"
                                       "[footteleop.mappings]\nbad = os:getcwd\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ConfigError, match="broken-daq.*failed to load"):
        open_input("daq://x")
    with pytest.raises(ModelError, match="not a footteleop Mapping"):
        fit_mapping("bad", None)


def test_builtins_without_entry_points(monkeypatch):
    """An editable install of an older checkout has no entry points: the tables still work."""
    monkeypatch.setattr(registry, "_entry_points", lambda group: [])
    assert set(registry.plugins(registry.INPUTS, BUILTIN)) == set(BUILTIN)
    assert type(open_input("udp://127.0.0.1:0")).__name__ == "UdpSource"
    assert resolve_name("ours") == DEFAULT_MAPPING


def test_pyproject_registers_every_builtin():
    """The built-ins register by entry point like a plugin, and agree with the in-code tables
    (a mapping added to MAPPINGS needs its line in pyproject.toml too)."""
    import importlib

    eps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    for group, table in (("footteleop.inputs", BUILTIN), ("footteleop.mappings", MAPPINGS)):
        declared = eps[group]
        assert set(declared) == set(table), f"{group}: pyproject {sorted(declared)} vs code {sorted(table)}"
        for name, value in declared.items():
            mod, attr = value.split(":")
            assert getattr(importlib.import_module(mod), attr) is table[name], name
