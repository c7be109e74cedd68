"""Solver statuses and result objects.

Solvers never raise for a numerical failure: they return a result whose ``status``
and ``message`` say what happened, in the style of :class:`scipy.optimize.OptimizeResult`
and python-control's ``OptimalControlResult``. ``converged`` is true only for
:attr:`SolveStatus.SUCCESS`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np


class SolveStatus(enum.IntEnum):
    """Outcome of a solve."""

    SUCCESS = 0
    """Residual and boundary errors below tolerance."""
    NOT_CONVERGED = 1
    """Finished the fixed number of steps with the residual above tolerance."""
    SINGULAR_JACOBIAN = 2
    """A linear system of the homotopy or of the corrector was singular."""
    NON_FINITE = 3
    """A non-finite value appeared in the iterate."""
    INVALID_INPUT = 4
    """The problem data were not finite or out of the domain of the method."""
    INFEASIBLE = 5
    """No solution can exist (e.g. a path shorter than the distance to the threshold)."""


STATUS_MESSAGES = {
    SolveStatus.SUCCESS: "converged",
    SolveStatus.NOT_CONVERGED: "residual above tolerance after the fixed number of steps",
    SolveStatus.SINGULAR_JACOBIAN: "singular Jacobian",
    SolveStatus.NON_FINITE: "non-finite value in the iterate",
    SolveStatus.INVALID_INPUT: "invalid problem data",
    SolveStatus.INFEASIBLE: "infeasible problem",
}


class SingularSystemError(ArithmeticError):
    """A linear system of the continuation could not be solved."""


@dataclass
class SolveResult:
    """What every solver returns: whether it converged, why not, and the cost it reached.

    Attributes
    ----------
    converged : bool
        True only when ``status`` is :attr:`SolveStatus.SUCCESS`.
    status : SolveStatus
    message : str
        ``STATUS_MESSAGES[status]``, or the reason in the solver's words.
    cost : float
        The objective at the returned iterate (NaN when there is none).
    """

    converged: bool
    status: SolveStatus
    message: str
    cost: float

    @staticmethod
    def outcome(status: SolveStatus, message: str, cost: float) -> dict[str, object]:
        """The base fields of a result, for a solver's constructor: converged only for
        :attr:`SolveStatus.SUCCESS`, ``status``, ``message`` and ``cost``."""
        return {"converged": status is SolveStatus.SUCCESS, "status": status, "message": message, "cost": cost}

    @staticmethod
    def failure(status: SolveStatus, reason: str) -> dict[str, object]:
        """The base fields of a result that reached no solution (``status`` other than SUCCESS), for a
        solver's constructor: not converged, ``status``, the message "<the status's>: <reason>", cost NaN."""
        return SolveResult.outcome(status, f"{STATUS_MESSAGES[status]}: {reason}", math.nan)


@dataclass
class ApproachResult(SolveResult):
    """Solution of the nondimensional approach problem (the paper's Eq. 19-25).

    All arrays have shape ``(nodes + 1,)`` and are nondimensional: lengths in units of
    the problem's reference length, ``kappa`` in 1/length, ``u`` in 1/length**2.

    Attributes
    ----------
    cost : float
        J = integral of u**2 / 2 over r (trapezoidal rule); the other base fields: :class:`SolveResult`.
    residual_norm : float
        Max-norm of the discretised necessary conditions f at the returned iterate.
    bc_error : ndarray, shape (8,)
        Boundary-condition errors ``[kappa(0)-kappa0, psi(0)-psi0, x(0)-x0, y(0)-y0,
        kappa(rF), psi(rF), x(rF), y(rF)]``.
    linear_solves : int
        Linear solves with the Jacobian (one elimination each) this solve used.
    linear_solve_bound : int
        The most it could have used, known from the options before solving.
    costate_solves : int
        Least-squares solves of the costate estimate (seed Eq. 17): 1 on a cold start.
    fallback_solves : int
        Of ``linear_solves``, those that took the pivoted banded LU: refused by both faster
        sweeps, shooting and the Riccati sweep (see :mod:`homotopy_core.approach._linear`).
    r, kappa, psi, x, y, u : ndarray, shape (nodes + 1,)
        Downrange, curvature, heading, position and curvature rate.
    lam : ndarray, shape (nodes + 1, 4)
        Costates lambda_1..lambda_4 (lambda_3, lambda_4 are constant).
    psi0 : float
        Initial heading of the problem solved (its 2*pi branch selects the turn).
    history : ndarray, shape (rows, 2, nodes + 1) or None
        Path ``(x, y)`` after every accepted homotopy step (row 0: the guess), when recorded:
        alpha = 0, 1/steps, ..., 1 with the fixed steps; NaN rows after the last one.
    """

    residual_norm: float
    bc_error: np.ndarray
    linear_solves: int
    costate_solves: int
    fallback_solves: int
    r: np.ndarray
    kappa: np.ndarray
    psi: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    psi0: float
    history: np.ndarray | None = field(default=None, repr=False)
    linear_solve_bound: int = 0

    @property
    def turn_direction(self) -> int:
        """+1 for a net left (counter-clockwise) turn, -1 for right, 0 for none."""
        return int(np.sign(-self.psi0))

    @property
    def rf(self) -> float:
        """Final downrange."""
        return float(self.r[-1])
