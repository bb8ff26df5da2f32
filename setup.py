"""Build hook: the wheel carries a copy of the top-level robots/ folder as package data.

robots/ (TOML configs, URDFs) is the one source of truth in the repo; an editable install reads
it in place (footteleop.paths). A built wheel gets a copy at ``footteleop/data/robots`` made here
at build time, so nothing is committed twice and the copy cannot drift.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent


class build_py_with_robots(build_py):
    """build_py, then robots/ -> <build_lib>/footteleop/data/robots (not for editable installs,
    which find the repo's robots/ next to the package)."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        src = ROOT / "robots"
        if not src.is_dir():          # building from an sdist made without robots/
            raise SystemExit(f"footteleop build: {src} not found; build from a clone")
        dst = Path(self.build_lib) / "footteleop" / "data" / "robots"
        if dst.exists():
            shutil.rmtree(dst)
        shutil.copytree(src, dst, ignore=shutil.ignore_patterns(".*", "__pycache__", "*.pyc"))


setup(cmdclass={"build_py": build_py_with_robots})
