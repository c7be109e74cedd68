"""The three solvers of the benchmark, behind one interface: ``solve(case) -> Answer``.

1. :class:`Homotopy` - ``homotopy_core.solve_approach`` (trapezoidal rule on the necessary
   conditions, RK4 homotopy over alpha, fixed Newton corrector).
2. :class:`Ipopt` - CasADi + IPOPT on a direct transcription of seed Eq. 19-25 with the
   same trapezoidal rule on the same N: states (kappa, psi, x, y) and input u at the nodes,
   cost the trapezoid of u**2 / 2. The ``nlpsol`` is built once per N with the initial
   state and rF as NLP parameters, so a solve call does no symbolic work.
3. :class:`Bvp` - ``scipy.integrate.solve_bvp`` on the continuous 8-variable necessary
   conditions (u = -lam1), with analytic Jacobians.

All three start from the seed's straight line (states linear in r, kappa = u = 0; the BVP
also lam = 0; the homotopy estimates its costates from the line by seed Eq. 17).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from cases import Case
from scipy.integrate import simpson, solve_bvp

from homotopy_core import solve_approach

DENSE_POINTS = 1601
"""Uniform points at which the continuous (solve_bvp) answer is sampled for checks."""


@dataclass
class Answer:
    """A solver's answer on its grid, as the solver reports it."""

    solver: str
    converged: bool
    """Convergence as the solver reports it (not verified)."""
    cost: float
    r: np.ndarray
    kappa: np.ndarray
    psi: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    iterations: int
    """Homotopy: linear solves; IPOPT: iterations; solve_bvp: Newton iterations."""
    detail: str = ""
    fallbacks: int = 0
    """Homotopy: linear solves that took the pivoted LU instead of shooting."""


def straight_line(case: Case, nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The seed's initial guess on N intervals: (r, psi, x, y), each linear from the start to 0."""
    s = np.linspace(1.0, 0.0, nodes + 1)
    return case.rf * (1.0 - s), case.psi0 * s, case.x0 * s, case.y0 * s


class Homotopy:
    """homotopy_core's fixed-cost solver."""

    name = "homotopy"

    def __init__(self, nodes: int = 100, steps: int = 20, newton_steps: int = 2) -> None:
        self.nodes, self.steps, self.newton_steps = nodes, steps, newton_steps

    def solve(self, case: Case) -> Answer:
        """Solve one case from the straight line."""
        res = solve_approach(
            case.x0, case.y0, case.psi0, case.rf, nodes=self.nodes, steps=self.steps, newton_steps=self.newton_steps
        )
        return Answer(
            self.name,
            bool(res.converged),
            res.cost,
            res.r,
            res.kappa,
            res.psi,
            res.x,
            res.y,
            res.u,
            res.linear_solves,
            res.message,
            res.fallback_solves,
        )


class Ipopt:
    """CasADi + IPOPT on the trapezoidal direct transcription, built once for ``nodes``."""

    name = "ipopt"

    def __init__(self, nodes: int = 100, tol: float = 1e-8) -> None:
        import casadi as ca  # an optional (bench) dependency

        self.nodes = nodes
        n = nodes
        w = ca.SX.sym("w", 5, n + 1)  # rows kappa, psi, x, y, u; one column per node
        p = ca.SX.sym("p", 4)  # x0, y0, psi0, rf
        kappa, psi, x, y, u = (w[i, :] for i in range(5))
        hh = 0.5 * p[3] / n

        def defect(state: ca.SX, rate: ca.SX) -> ca.SX:
            return state[1:] - state[:-1] - hh * (rate[:-1] + rate[1:])

        dyn = ca.vertcat(defect(kappa, u), defect(psi, kappa), defect(x, ca.cos(psi)), defect(y, ca.sin(psi)))
        start = ca.vertcat(kappa[0], psi[0] - p[2], x[0] - p[0], y[0] - p[1])
        end = ca.vertcat(kappa[n], psi[n], x[n], y[n])
        g = ca.vertcat(start, ca.vec(dyn), end)
        u2 = u * u
        cost = hh * (ca.sum2(u2) * 2.0 - u2[0] - u2[n]) * 0.5
        opts = {"ipopt.tol": tol, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
        self._solver = ca.nlpsol("trapezoid", "ipopt", {"x": ca.vec(w), "p": p, "f": cost, "g": g}, opts)
        self._ng = int(g.numel())

    def guess(self, case: Case) -> np.ndarray:
        """Straight line, kappa = u = 0, as the flat vector of the NLP (node-major)."""
        _, psi, x, y = straight_line(case, self.nodes)
        w = np.zeros((self.nodes + 1, 5))
        w[:, 1], w[:, 2], w[:, 3] = psi, x, y
        return w.ravel()

    def solve(self, case: Case) -> Answer:
        """One IPOPT solve from the straight line."""
        sol = self._solver(x0=self.guess(case), p=[case.x0, case.y0, case.psi0, case.rf], lbg=0.0, ubg=0.0)
        stats = self._solver.stats()
        w = np.asarray(sol["x"]).reshape(self.nodes + 1, 5)
        r = np.linspace(0.0, case.rf, self.nodes + 1)
        return Answer(
            self.name,
            bool(stats["success"]),
            float(sol["f"]),
            r,
            w[:, 0],
            w[:, 1],
            w[:, 2],
            w[:, 3],
            w[:, 4],
            int(stats["iter_count"]),
            str(stats["return_status"]),
        )


def _bvp_rhs(_r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Continuous necessary conditions: (kappa, psi, x, y, lam1..lam4)' with u = -lam1."""
    kappa, psi, _, _, lam1, lam2, lam3, lam4 = s
    sin, cos = np.sin(psi), np.cos(psi)
    zero = np.zeros_like(psi)
    return np.vstack((-lam1, kappa, cos, sin, -lam2, lam3 * sin - lam4 * cos, zero, zero))


def _bvp_jac(_r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """d rhs / d s, shape (8, 8, m)."""
    psi, lam3, lam4 = s[1], s[6], s[7]
    sin, cos = np.sin(psi), np.cos(psi)
    jac = np.zeros((8, 8, psi.size))
    jac[0, 4] = -1.0
    jac[1, 0] = 1.0
    jac[2, 1] = -sin
    jac[3, 1] = cos
    jac[4, 5] = -1.0
    jac[5, 1] = lam3 * cos + lam4 * sin
    jac[5, 6] = sin
    jac[5, 7] = -cos
    return jac


class Bvp:
    """scipy.integrate.solve_bvp on the continuous 8-variable BVP."""

    name = "solve_bvp"

    def __init__(self, nodes: int = 100, tol: float = 1e-6, max_nodes: int = 10_000) -> None:
        self.nodes, self.tol, self.max_nodes = nodes, tol, max_nodes

    def solve(self, case: Case, start: np.ndarray | None = None, r0: np.ndarray | None = None) -> Answer:
        """Solve from the straight line with lam = 0 (or from ``start`` of shape (8, m) on ``r0``)."""
        if start is None:
            r0, psi, x, y = straight_line(case, self.nodes)
            start = np.zeros((8, self.nodes + 1))
            start[1], start[2], start[3] = psi, x, y
        sol = solve_bvp(
            _bvp_rhs,
            self._bc(case),
            r0,
            start,
            tol=self.tol,
            max_nodes=self.max_nodes,
            fun_jac=_bvp_jac,
            bc_jac=_bc_jac,
        )
        r = np.linspace(0.0, case.rf, DENSE_POINTS)
        s = sol.sol(r) if sol.sol is not None else np.full((8, r.size), np.nan)
        u = -s[4]
        cost = float(simpson(0.5 * u * u, x=r))
        detail = f"{sol.message} (mesh {sol.x.size})"
        return Answer(self.name, sol.status == 0, cost, r, s[0], s[1], s[2], s[3], u, int(sol.niter), detail)

    @staticmethod
    def _bc(case: Case) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """Boundary conditions of ``case`` (seed Eq. 23-24)."""

        def bc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return np.array([a[0], a[1] - case.psi0, a[2] - case.x0, a[3] - case.y0, b[0], b[1], b[2], b[3]])

        return bc


def mesh_size(answer: Answer) -> int:
    """Nodes of the final mesh of a :class:`Bvp` answer (from its ``detail``)."""
    return int(answer.detail.rsplit("mesh ", 1)[1].rstrip(")"))


def _bc_jac(_a: np.ndarray, _b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boundary-condition Jacobians (constant)."""
    da = np.zeros((8, 8))
    db = np.zeros((8, 8))
    da[:4, :4] = np.eye(4)
    db[4:, :4] = np.eye(4)
    return da, db


SOLVERS = (Homotopy.name, Ipopt.name, Bvp.name)
"""The solvers' names, in the order of the report's tables and the plot."""
