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

from homotopy_core import ApproachProblem, linear_solve_count, solve_approach, straight_line_guess
from homotopy_core.approach import _kernels, _limits, _linear
from homotopy_core.approach.costate import estimate_costates
from homotopy_core.approach.layout import PSI, split
from homotopy_core.reference.discretisation import residual


@dataclass
class Breakdown:
    """Median CPU seconds of one solve and of its parts (each part timed alone, in a loop)."""

    solve: float
    homotopy: float
    """The one compiled call: f(z0), RK4 over alpha, Newton (all the linear solves), result arrays."""
    linear_solve: float
    """One ``_linear.linear_solve`` (called from compiled code: no dispatch cost)."""
    costate: float
    """Straight-line guess and costate estimate (seed Eq. 17)."""
    linear_solves: int

    @property
    def python(self) -> float:
        """The rest of a solve: checks, the wrapper, packaging the result (Python)."""
        return self.solve - self.homotopy - self.costate

    @property
    def stage_overhead(self) -> float:
        """Per linear solve, time of the compiled homotopy not spent in the solve itself."""
        return self.homotopy / self.linear_solves - self.linear_solve


def _per_call(fn: Callable[[], object], calls: int) -> float:
    """CPU seconds per call of ``fn`` over a block of ``calls`` calls (robust to other processes here)."""
    t0 = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - t0) / calls


@numba.njit(nogil=True)
def _repeat_linear_solve(calls, psi, lam3, lam4, b, h, work, out) -> None:
    for _ in range(calls):
        _linear.linear_solve(psi, lam3, lam4, b, h, work, out)


def _start(case: Case, nodes: int) -> tuple[ApproachProblem, np.ndarray, np.ndarray]:
    """(problem, z0 with estimated costates, -f(z0)) at the straight-line start of ``case``."""
    problem = ApproachProblem(case.x0, case.y0, case.psi0, case.rf, nodes)
    z = estimate_costates(straight_line_guess(problem), problem)
    return problem, z, -residual(z, problem)


def breakdown(case: Case, nodes: int = 100, rounds: int = 200) -> Breakdown:
    """Time the solve and each of its parts at the straight-line start of ``case``.

    The parts are timed in interleaved rounds (one solve, then a block of each part) and
    the medians over rounds are reported, so that machine noise hits all parts alike.
    """
    problem, z0, b = _start(case, nodes)
    history = np.empty((0, 2, nodes + 1))
    bc = np.array([problem.kappa0, problem.psi0, problem.x0, problem.y0])
    ctl = np.array([20, 2, 20], dtype=np.int64)  # RK4 steps, Newton budget, step budget (no barrier: unused)
    work, out = _linear.workspace(nodes), np.empty_like(z0)
    psi, (lam3, lam4) = np.ascontiguousarray(split(z0, nodes)[0][:, PSI]), split(z0, nodes)[1]
    count = linear_solve_count(newton_steps=2)  # the "homotopy" part: tol 0, so every step is taken
    parts: dict[str, Callable[[], object]] = {
        "solve": lambda: solve_approach(case.x0, case.y0, case.psi0, case.rf, nodes=nodes),
        "homotopy": lambda: _kernels.homotopy_unpacked(z0.copy(), bc, case.rf, _limits.unconstrained(), ctl, 0.0,
                                                       history),
        "linear_solve": lambda: _repeat_linear_solve(count, psi, lam3, lam4, b, case.rf / nodes, work, out),
        "costate": lambda: estimate_costates(straight_line_guess(problem), problem),
    }
    samples: dict[str, list[float]] = {name: [] for name in parts}
    for _ in range(rounds):
        for name, fn in parts.items():
            samples[name].append(_per_call(fn, 1))
    med = {name: float(np.median(v)) for name, v in samples.items()}
    return Breakdown(med["solve"], med["homotopy"], med["linear_solve"] / count, med["costate"], count)


@numba.njit(nogil=True)
def _repeat_parts(calls, part, psi, lam3, lam4, b, h, work, out) -> None:
    """``calls`` times one piece of ``_linear.linear_solve`` (part 0..6), in compiled code."""
    sweep, trig, ab, rhs, piv, coef, ric, _ = work
    n = psi.shape[0] - 1
    m = n // 2
    q = np.zeros((2, 2, _linear.NC))
    a, u = np.empty((6, 6)), np.empty(6)
    for _ in range(calls):
        if part == 0:
            _linear.linear_solve(psi, lam3, lam4, b, h, work, out)
        elif part == 1:
            for j in range(n + 1):
                trig[0, j] = np.sin(psi[j])
                trig[1, j] = np.cos(psi[j])
        elif part == 2:
            _linear._sweep(trig[0], trig[1], lam3, lam4, coef, b, h, True, sweep[0], q[0])
            _linear._sweep(trig[0], trig[1], lam3, lam4, coef, b, h, False, sweep[1], q[1])
        elif part == 3:
            _linear._matching_system(sweep[0, m], sweep[1, n - m], q, _linear.quadrature_rhs(b, n), a, u)
            _linear._dense_solve(a, u)
        elif part == 4:
            _linear._combine(sweep[0], m + 1, u[0], u[1], u[4], u[5], 0, 1, out)
            _linear._combine(sweep[1], n - m, u[2], u[3], u[4], u[5], n, -1, out)
            _linear.recover_xy(trig[0], trig[1], b, h, u[4], u[5], out)
        elif part == 5:
            _linear.riccati_solve(trig[0], trig[1], lam3, lam4, coef, b, h, ric, rhs, out)
        else:
            _linear.band_solve(trig[0], trig[1], lam3, lam4, coef, b, h, ab, rhs, piv, out)


KERNEL_PARTS = (
    "whole linear_solve",
    "sin, cos of psi",
    "two shooting sweeps (5 columns each)",
    "6 x 6 matching system and its solve",
    "node values from the columns, x and y by cumulative sums",
    "Riccati sweep instead (when shooting is refused, for comparison)",
    "pivoted banded LU path instead (the fallback, for comparison)",
)


def kernel_parts(case: Case, nodes: int = 100, calls: int = 2000, rounds: int = 9) -> dict[str, float]:
    """CPU seconds per call of the pieces of ``_linear.linear_solve``, each repeated in compiled code.

    The least time over ``rounds`` blocks of ``calls`` calls (what the piece costs when the
    shared machine leaves it alone; a burst of other work inflates single blocks). "rest" is
    what the whole solve takes beyond its pieces (the Riccati sweep and the LU, not taken by the
    solve timed here, are not among them).
    """
    problem, z, b = _start(case, nodes)
    zn, (lam3, lam4) = split(z, nodes)
    psi = np.ascontiguousarray(zn[:, PSI])
    work, out, h = _linear.workspace(nodes), np.empty_like(z), case.rf / nodes
    _repeat_parts(1, 0, psi, lam3, lam4, b, h, work, out)  # compile; fills the work arrays
    med = {}
    for part, name in enumerate(KERNEL_PARTS):

        def block(p: int = part) -> None:
            _repeat_parts(calls, p, psi, lam3, lam4, b, h, work, out)

        med[name] = min(_per_call(block, 1) for _ in range(rounds)) / calls
    named = sum(med[name] for name in KERNEL_PARTS[1:-2])
    med["rest (calls, checks)"] = med[KERNEL_PARTS[0]] - named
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
