"""Independent checks of a claimed convergence, and a common footing for comparing costs.

Two checks, applied to every answer a solver reports as converged:

1. **Flown BC error** (independent of every solver's discretisation): fly the answer's
   input u(r) - linear between the answer's grid points - from the exact initial state.
   kappa and psi are integrated exactly (kappa piecewise quadratic, psi cubic), x and y by
   composite Simpson on 16 sub-intervals per interval. The error is the max-norm of
   (kappa, psi, x, y) at rF (all four should be 0).
2. **Discrete extremal**: sample the answer's states at the N = 100 nodes, take the
   least-squares costates of seed Eq. 17, evaluate the discretised necessary conditions f
   (homotopy_core's trapezoidal system), then run up to 10 Newton steps on f. The answer is
   near an extremal of the N = 100 problem if Newton converges (max|f| <= 1e-10); how far
   it moved the path (psi, x, y) is reported (above :data:`MOVE_TOL` the answer is not
   resolved by N = 100, which is not a fault of a continuous answer). For the homotopy this
   re-checks its own criterion; for IPOPT (a different, direct discretisation) and
   solve_bvp (continuous) it is the other method's conditions.

A claimed convergence is **wrong** when check 1 exceeds :data:`BC_TOL` or check 2 fails.
The polished cost (trapezoid of u**2/2 at the discrete extremal) puts all three solvers
on the same N = 100 footing: a relative gap above 1e-3 to the best polished cost of the
case means another local optimum (the raw continuous cost of solve_bvp is lower than any
N = 100 cost by the discretisation error, ~0.2 %, which is not a different optimum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from cases import Case
from solvers import Answer

from homotopy_core import ApproachProblem
from homotopy_core.approach.costate import estimate_costates
from homotopy_core.approach.layout import KAPPA, LAM1, PSI, X, Y, n_unknowns, split
from homotopy_core.reference.discretisation import StructuredSolver, residual, trapezoid_weights
from homotopy_core.result import SingularSystemError

SUBSTEPS = 16
BC_TOL = 1e-2
"""Flown terminal error above which a claimed convergence is wrong (N = 100 answers fly to ~1e-4-1e-3)."""
MOVE_TOL = 0.05
"""Largest change of (psi, x, y) under the Newton polish for the answer to count as an extremal."""
NEWTON_TOL = 1e-10
NEWTON_MAX = 10
CHECK_NODES = 100


@dataclass
class Verdict:
    """Result of the independent checks of one answer."""

    flown_bc_error: float
    f_at_answer: float
    """max|f| of the N = 100 necessary conditions at the answer (least-squares costates)."""
    polished: bool
    move: float
    polished_cost: float

    @property
    def ok(self) -> bool:
        return self.flown_bc_error <= BC_TOL and self.polished


def flown_bc_error(case: Case, r: np.ndarray, u: np.ndarray) -> float:
    """Terminal error flying u (linear between the points r) from the exact initial state."""
    if not (np.isfinite(u).all() and np.isfinite(r).all()):
        return math.inf
    h = np.diff(r)
    du = np.diff(u)
    kappa = np.concatenate(([0.0], np.cumsum(0.5 * h * (u[:-1] + u[1:]))))
    dpsi = h * kappa[:-1] + h * h * (2.0 * u[:-1] + u[1:]) / 6.0
    psi = case.psi0 + np.concatenate(([0.0], np.cumsum(dpsi)))
    s = np.linspace(0.0, 1.0, SUBSTEPS + 1)[None, :] * h[:, None]  # (intervals, SUBSTEPS + 1)
    psi_sub = psi[:-1, None] + kappa[:-1, None] * s + 0.5 * u[:-1, None] * s**2 + (du / h)[:, None] * s**3 / 6.0
    simpson = np.ones(SUBSTEPS + 1)
    simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
    weights = simpson[None, :] * (h / (3.0 * SUBSTEPS))[:, None]
    x_end = case.x0 + float(np.sum(weights * np.cos(psi_sub)))
    y_end = case.y0 + float(np.sum(weights * np.sin(psi_sub)))
    return float(max(abs(kappa[-1]), abs(psi[-1]), abs(x_end), abs(y_end)))


def _states_on_nodes(answer: Answer, rf: float, nodes: int) -> np.ndarray:
    """z with the answer's states on the uniform N-interval grid (costates zero)."""
    z = np.zeros(n_unknowns(nodes))
    zn, _ = split(z, nodes)
    r = np.linspace(0.0, rf, nodes + 1)
    for var, values in ((KAPPA, answer.kappa), (PSI, answer.psi), (X, answer.x), (Y, answer.y)):
        zn[:, var] = np.interp(r, answer.r, values)
    return z


def discrete_extremal(case: Case, answer: Answer, nodes: int = CHECK_NODES) -> tuple[float, bool, float, float]:
    """(max|f| at the answer, Newton converged, path move, polished cost) on the N-node problem."""
    problem = ApproachProblem(case.x0, case.y0, case.psi0, case.rf, nodes)
    try:
        z0 = estimate_costates(_states_on_nodes(answer, case.rf, nodes), problem)
    except SingularSystemError:
        return math.inf, False, math.inf, math.nan
    f_start = float(np.max(np.abs(residual(z0, problem))))
    solver = StructuredSolver(nodes, case.rf)
    z = z0
    converged = False
    for _ in range(NEWTON_MAX):
        f = residual(z, problem)
        if not np.isfinite(f).all():
            break
        if np.max(np.abs(f)) <= NEWTON_TOL:
            converged = True
            break
        try:
            z = z + solver.solve(z, -f)
        except SingularSystemError:
            break
    zn, zn0 = split(z, nodes)[0], split(z0, nodes)[0]
    move = float(np.max(np.abs(zn[:, [PSI, X, Y]] - zn0[:, [PSI, X, Y]])))
    u = -zn[:, LAM1]
    cost = float(0.5 * trapezoid_weights(nodes, case.rf / nodes) @ (u * u)) if converged else math.nan
    return f_start, converged, move if np.isfinite(move) else math.inf, cost


def verify(case: Case, answer: Answer) -> Verdict:
    """Both checks of the module docstring for one answer."""
    f_start, polished, move, cost = discrete_extremal(case, answer)
    return Verdict(flown_bc_error(case, answer.r, answer.u), f_start, polished, move, cost)
