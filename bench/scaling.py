"""Time and cost error against N: homotopy and IPOPT at N = 25 ... 400 on the seed's Fig. 1."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from cases import Case
from harness import Timing, time_calls
from solvers import Bvp, Homotopy, Ipopt, mesh_size

from homotopy_core import solve_approach


@dataclass
class ScalingRow:
    """One N: timings, costs and relative cost errors against the fine reference."""

    nodes: int
    homotopy: Timing
    homotopy_cost: float
    homotopy_converged: bool
    ipopt: Timing
    ipopt_cost: float
    ipopt_converged: bool
    ipopt_iterations: int
    ipopt_build: float
    """Seconds to build the nlpsol for this N (not in the solve timings)."""


@dataclass
class Reference:
    """The fine reference cost of the continuous problem and a cross-check."""

    bvp_cost: float
    bvp_mesh: int
    tol: float
    homotopy_1600_cost: float


def reference(case: Case, tol: float = 1e-10) -> Reference:
    """solve_bvp at ``tol`` started from the N = 400 homotopy answer; and the N = 1600 homotopy."""
    res = solve_approach(case.x0, case.y0, case.psi0, case.rf, nodes=400)
    start = np.vstack((res.kappa, res.psi, res.x, res.y, res.lam.T))
    answer = Bvp(tol=tol, max_nodes=200_000).solve(case, start=start, r0=res.r)
    if not answer.converged:
        raise RuntimeError(f"reference solve_bvp failed: {answer.detail}")
    fine = solve_approach(case.x0, case.y0, case.psi0, case.rf, nodes=1600)
    return Reference(answer.cost, mesh_size(answer), tol, fine.cost)


def run_scaling(case: Case, nodes_list: list[int], repeats_h: int, repeats_i: int) -> list[ScalingRow]:
    """Both discretised solvers at each N (homotopy warm-up call first at each N)."""
    rows = []
    for n in nodes_list:
        hom = Homotopy(nodes=n)
        hom.solve(case)  # first call at a new N allocates; not timed
        t_h, a_h = time_calls(lambda s=hom: s.solve(case), repeats_h)
        t0 = time.perf_counter()
        ipo = Ipopt(nodes=n)
        build = time.perf_counter() - t0
        t_i, a_i = time_calls(lambda s=ipo: s.solve(case), repeats_i)
        rows.append(ScalingRow(n, t_h, a_h.cost, a_h.converged, t_i, a_i.cost, a_i.converged, a_i.iterations, build))
    return rows


def slope(rows: list[ScalingRow], attr: str, cpu: bool = False) -> float:
    """Least-squares slope of log(median time) against log(N) (wall clock, or CPU time)."""
    n = np.log([r.nodes for r in rows])
    t = np.log([getattr(r, attr).cpu_median if cpu else getattr(r, attr).median for r in rows])
    return float(np.polyfit(n, t, 1)[0])


def linear_fit(rows: list[ScalingRow], attr: str) -> tuple[float, float, float]:
    """Least-squares ``t = a + b N`` on the CPU medians: (a [s], b [s per interval], max relative residual)."""
    n = np.array([r.nodes for r in rows], dtype=float)
    t = np.array([getattr(r, attr).cpu_median for r in rows])
    b, a = np.polyfit(n, t, 1)
    return float(a), float(b), float(np.max(np.abs(a + b * n - t) / t))
