"""Machine and library versions for the report."""

from __future__ import annotations

import datetime
import os
import platform
from importlib.metadata import PackageNotFoundError, version


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _mhz() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("cpu MHz"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def _version(dist: str) -> str:
    try:
        return version(dist)
    except PackageNotFoundError:
        try:
            module = __import__(dist)
            return str(getattr(module, "__version__", "unknown"))
        except ImportError:
            return "not installed"


def machine_info() -> dict[str, str]:
    """CPU, cores, OS, Python and the versions of the numerical libraries."""
    info = {
        "date (UTC)": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M"),
        "CPU": f"{_cpu_model()} ({_mhz()} MHz reported), {os.cpu_count()} logical cores",
        "OS": platform.platform(),
        "Python": platform.python_version(),
    }
    for dist in ("numpy", "scipy", "numba", "casadi", "homotopy-core"):
        info[dist] = _version(dist)
    return info


def load_text() -> str:
    """System load averages, to show how busy the shared machine was."""
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"
