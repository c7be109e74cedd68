"""Machine and library versions for the report."""

from __future__ import annotations

import datetime
import os
import platform
import time
from importlib.metadata import PackageNotFoundError, version

import numba
import numpy as np
from harness import Timing, time_calls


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


@numba.njit(nogil=True)
def _fixed_work(n: int) -> float:
    """A compute loop whose work is fixed by n (no memory traffic, no allocation)."""
    s = 0.0
    for i in range(n):
        s += np.sin(i * 1e-3)
    return s


def noise_floor(seconds: float, calls: int = 300) -> Timing:
    """Timings of a fixed compiled loop lasting about ``seconds``: what the machine alone adds.

    Any spread here (p99 / median) is the shared machine's (frequency, neighbours on the
    same core, hypervisor), not a solver's: it is the floor for the solvers' p99 / median.
    """
    n = 1000
    _fixed_work(n)
    while True:  # calibrate n so that one call lasts about `seconds`
        t0 = time.perf_counter()
        _fixed_work(n)
        elapsed = time.perf_counter() - t0
        if elapsed >= 0.1 * seconds:
            n = max(1, int(n * seconds / elapsed))
            break
        n *= 2
    timing, _ = time_calls(lambda: _fixed_work(n), calls)
    return timing
