"""Building and installing packages inside tests, offline: no build isolation (setuptools and
wheel come from the test environment, so nothing is downloaded) and no dependencies."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import footteleop

#: the checkout under test (the package's parent folder)
ROOT = Path(footteleop.__file__).resolve().parents[1]


def _offline_build() -> list[str]:
    """pip flags for a build without network: no isolation when setuptools can build wheels
    here (setuptools >= 70.1 has bdist_wheel; older ones need the wheel package)."""
    import setuptools

    major, minor = (int(x) for x in setuptools.__version__.split(".")[:2])
    ok = (major, minor) >= (70, 1) or importlib.util.find_spec("wheel") is not None
    return ["--no-build-isolation"] if ok else []


def pip(*args, cwd=None, timeout=600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    p = subprocess.run([sys.executable, "-m", "pip", *args, *_offline_build()], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"pip {' '.join(args)} failed:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


def copy_tree(src: Path, dst: Path, names=None) -> Path:
    """A clean copy (no build/, egg-info, caches) so a build never writes into the repo."""
    ignore = shutil.ignore_patterns("build", "dist", "*.egg-info", "__pycache__", "*.pyc", ".*")
    dst.mkdir(parents=True, exist_ok=True)
    for name in names or [p.name for p in src.iterdir()]:
        s = src / name
        if s.is_dir():
            shutil.copytree(s, dst / name, ignore=ignore)
        elif s.exists():
            shutil.copy2(s, dst / name)
    return dst
