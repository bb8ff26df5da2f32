"""Facts about the machine a benchmark ran on: CPU, cores, versions, date, BLAS threading.

A latency number means nothing without the machine; every report carries this block.
"""

from __future__ import annotations

import datetime as _dt
import importlib.metadata as _md
import os
import platform
import sys

#: Distributions whose versions matter for the numbers (name shown -> distribution name).
PACKAGES = {
    "numpy": "numpy",
    "pinocchio": "pin",
    "ruckig": "ruckig",
    "pin-pink": "pin-pink",
    "daqp": "daqp",
    "example-robot-data": "example-robot-data",
    "footteleop": "footteleop",
}

#: Environment variables that change how many threads BLAS / OpenMP use.
THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (Linux), else platform.processor()."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def version(dist: str) -> str:
    """Installed version of a distribution, or 'not installed'."""
    try:
        return _md.version(dist)
    except _md.PackageNotFoundError:
        return "not installed"


def machine_facts() -> dict:
    """A JSON-ready dict: cpu, cores, os, python, package versions, date (UTC), thread env."""
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        affinity = os.cpu_count()
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover
        load = None
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "cores_usable": affinity,
        "os": f"{platform.system()} {platform.release()}",
        "python": sys.version.split()[0],
        "versions": {name: version(dist) for name, dist in PACKAGES.items()},
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "env": {k: os.environ.get(k, "unset") for k in THREAD_ENV},
        "loadavg": load,
    }
