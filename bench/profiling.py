"""Where the homotopy's time goes: cProfile, and a direct breakdown without profiler overhead."""

from __future__ import annotations

import cProfile
import io
import pstats
import time
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
from cases import Case
from homotopy_core.approach import straight_line_guess
from homotopy_core.costate import estimate_costates
from homotopy_core.discretisation import StructuredSolver, residual
from homotopy_core.layout import PSI, split

from homotopy_core import ApproachProblem, _kernels, linear_solve_count, solve_approach


@dataclass
class Breakdown:
    """Median CPU seconds of one solve and of its parts (each part timed alone, in a loop)."""

    solve: float
    kernel: float
    """One ``_kernels.structured_solve`` call (fill + banded LU + Schur + assembly)."""
    wrapper: float
    """One ``StructuredSolver.solve`` (the kernel plus its Python wrapper)."""
    residual: float
    costate: float
    linear_solves: int
    residual_calls: int = 4
    """f(z0), two Newton corrections and the final check."""

    @property
    def python_per_stage(self) -> float:
        """Time per linear solve not spent in the kernel, residuals or costate estimate."""
        rest = self.solve - self.linear_solves * self.kernel - self.residual_calls * self.residual - self.costate
        return rest / self.linear_solves


def _per_call(fn: Callable[[], object], calls: int) -> float:
    """CPU seconds per call of ``fn`` over a block of ``calls`` calls (CPU time: robust to a busy machine)."""
    t0 = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - t0) / calls


def breakdown(case: Case, nodes: int = 100, rounds: int = 200) -> Breakdown:
    """Time the solve and each of its parts at the straight-line start of ``case``.

    The parts are timed in interleaved rounds (one solve, then a block of each part) and
    the medians over rounds are reported, so that machine noise hits all parts alike.
    """
    problem = ApproachProblem(case.x0, case.y0, case.psi0, case.rf, nodes)
    z = estimate_costates(straight_line_guess(problem), problem)
    b = -residual(z, problem)
    solver = StructuredSolver(nodes, case.rf)
    zn, lam = split(z, nodes)
    psi = np.ascontiguousarray(zn[:, PSI])
    out = np.empty_like(z)
    m = 4 * (nodes + 1)
    ab, rhs, piv = np.empty((m, _kernels.LDAB)), np.empty((m, 3)), np.empty(m, dtype=np.int64)
    h = case.rf / nodes
    count = linear_solve_count()
    parts: dict[str, Callable[[], object]] = {
        "solve": lambda: solve_approach(case.x0, case.y0, case.psi0, case.rf, nodes=nodes),
        "kernel": lambda: _kernels.structured_solve(psi, lam[0], lam[1], b, h, ab, rhs, piv, out),
        "wrapper": lambda: solver.solve(z, b),
        "residual": lambda: residual(z, problem),
        "costate": lambda: estimate_costates(straight_line_guess(problem), problem),
    }
    blocks = {"solve": 1, "kernel": count, "wrapper": count, "residual": 4, "costate": 1}
    samples: dict[str, list[float]] = {name: [] for name in parts}
    for _ in range(rounds):
        for name, fn in parts.items():
            samples[name].append(_per_call(fn, blocks[name]))
    med = {name: float(np.median(v)) for name, v in samples.items()}
    return Breakdown(med["solve"], med["kernel"], med["wrapper"], med["residual"], med["costate"], count)


@numba.njit(nogil=True)
def _noop(a, b, c, d, e, f, g, h, i) -> int:  # noqa: ANN001 (same argument types as structured_solve)
    return 0


def kernel_parts(case: Case, nodes: int = 100, calls: int = 2000, rounds: int = 5) -> dict[str, float]:
    """CPU seconds per call of the pieces of ``_kernels.structured_solve`` (each called alone).

    The in-place LU and triangular solves are re-run on fresh copies of their inputs; the
    copy time is measured and subtracted. "dispatch" is a do-nothing compiled function with
    the same arguments (the cost of calling into numba from Python), subtracted from each
    piece called on its own; "rest" is what the whole kernel takes beyond the pieces.
    """
    problem = ApproachProblem(case.x0, case.y0, case.psi0, case.rf, nodes)
    z = estimate_costates(straight_line_guess(problem), problem)
    b = -residual(z, problem)
    zn, lam = split(z, nodes)
    psi = np.ascontiguousarray(zn[:, PSI])
    sin, cos, h, m = np.sin(psi), np.cos(psi), case.rf / nodes, 4 * (nodes + 1)
    ab, rhs, piv, out = np.empty((m, _kernels.LDAB)), np.empty((m, 3)), np.empty(m, dtype=np.int64), np.empty_like(z)
    _kernels._fill(sin, cos, lam[0], lam[1], b, h, ab, rhs)
    ab0, rhs0 = ab.copy(), rhs.copy()
    _kernels.band_lu(ab, _kernels.BAND, _kernels.BAND, piv)
    factors = ab.copy()

    def lu() -> None:
        ab[:] = ab0
        _kernels.band_lu(ab, _kernels.BAND, _kernels.BAND, piv)

    def triangular() -> None:
        rhs[:] = rhs0
        _kernels.band_lu_solve(factors, _kernels.BAND, _kernels.BAND, piv, rhs)

    def copies() -> None:
        ab[:] = ab0
        rhs[:] = rhs0

    parts: dict[str, Callable[[], object]] = {
        "whole kernel": lambda: _kernels.structured_solve(psi, lam[0], lam[1], b, h, ab, rhs, piv, out),
        "dispatch": lambda: _noop(psi, lam[0], lam[1], b, h, ab, rhs, piv, out),
        "fill (band and 3 right-hand sides)": lambda: _kernels._fill(sin, cos, lam[0], lam[1], b, h, ab, rhs),
        "banded LU with pivoting": lu,
        "triangular solves, 3 right-hand sides": triangular,
        "copies": copies,
    }
    _noop(psi, lam[0], lam[1], b, h, ab, rhs, piv, out)  # compile
    med = {k: float(np.median([_per_call(fn, calls) for _ in range(rounds)])) for k, fn in parts.items()}
    copy = med.pop("copies")
    med["banded LU with pivoting"] -= copy * ab.size / (ab.size + rhs.size)
    med["triangular solves, 3 right-hand sides"] -= copy * rhs.size / (ab.size + rhs.size)
    for part in (
        "fill (band and 3 right-hand sides)",
        "banded LU with pivoting",
        "triangular solves, 3 right-hand sides",
    ):
        med[part] -= med["dispatch"]  # each was called from Python on its own
    named = sum(v for k, v in med.items() if k != "whole kernel")
    med["rest (sin/cos, Schur complement, assembly of dz)"] = med["whole kernel"] - named
    return med


def cprofile_top(case: Case, solves: int = 200, top: int = 12) -> tuple[list[tuple[str, int, float, float]], float]:
    """cProfile of ``solves`` solves: rows (function, calls, tottime per solve, cumtime per solve) and total."""
    args = (case.x0, case.y0, case.psi0, case.rf)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(solves):
        solve_approach(*args)
    prof.disable()
    stats = pstats.Stats(prof, stream=io.StringIO())
    rows = []
    for (filename, line, func), (_cc, nc, tt, ct, _callers) in stats.stats.items():  # type: ignore[attr-defined]
        short = f"{filename.rsplit('/', 1)[-1]}:{line}({func})" if line else func
        rows.append((short, nc // solves, tt / solves, ct / solves))
    rows.sort(key=lambda row: -row[2])
    total = sum(row[2] for row in rows)
    return rows[:top], total
