"""Machine and library versions for the report, and the machine's baseline loop."""

from __future__ import annotations

import datetime
import os
import platform
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version

import numba
import numpy as np
from harness import wall_time


def _cpuinfo(key: str) -> str | None:
    """The value of the first ``key`` line of /proc/cpuinfo, or None (no such line, or no such file)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith(key):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def _cpu_model() -> str:
    model = _cpuinfo("model name")
    return (platform.processor() or "unknown") if model is None else model


def _mhz() -> str:
    mhz = _cpuinfo("cpu MHz")
    return "unknown" if mhz is None else mhz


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
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "unset (OpenBLAS: one thread per core)"),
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


def baseline_loop(target: Callable[[], object], calls: int = 50) -> Callable[[], float]:
    """A fixed compiled loop lasting about as long as the median call of ``target``.

    Its work never varies, so any spread in its times (p99 / median) is the shared
    machine's (frequency, neighbours on the same host, hypervisor); timed next to a
    solver's calls it tells how fast the machine was at that moment (harness.time_calls).
    """
    seconds = float(np.median([wall_time(target) for _ in range(calls)]))
    n = _loop_length(seconds)
    return lambda: _fixed_work(n)


def _loop_length(seconds: float) -> int:
    """The n for which one ``_fixed_work(n)`` lasts about ``seconds`` now (median of a few calls)."""
    n = 1000
    while (elapsed := float(np.median([wall_time(lambda m=n: _fixed_work(m)) for _ in range(5)]))) < 0.1 * seconds:
        n *= 2
    return max(1, int(n * seconds / elapsed))


NOISE_LENGTHS = (1e-4, 4e-4, 1.6e-3, 6.4e-3)
"""Lengths [s] of the fixed loop in the machine's noise profile (an N = 100 solve is ~0.4 ms)."""


@dataclass(frozen=True)
class NoiseRow:
    """The fixed loop of one length, called back to back: its spread is the machine's alone."""

    seconds: float
    """Median wall time of one call [s]."""
    calls: int
    p95: float
    """p95 / median."""
    p99: float
    """p99 / median."""


def noise_profile(lengths: tuple[float, ...] = NOISE_LENGTHS, seconds_each: float = 1.0) -> list[NoiseRow]:
    """p95 and p99 over median of the fixed loop at several lengths, ``seconds_each`` of calls per length.

    The work never varies, so this is how much the shared machine alone spreads a call of
    each length: short disturbances of a fixed size weigh more in a short call.
    """
    rows = []
    for seconds in lengths:
        n = _loop_length(seconds)
        times = np.array([wall_time(lambda m=n: _fixed_work(m)) for _ in range(max(100, int(seconds_each / seconds)))])
        med = float(np.median(times))
        rows.append(NoiseRow(med, len(times), np.percentile(times, 95) / med, np.percentile(times, 99) / med))
    return rows
