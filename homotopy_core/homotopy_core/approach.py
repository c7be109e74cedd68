"""Solve the approach problem by the seed's homotopy method, at a fixed, known cost.

Pipeline (each step a short function below)::

    initial guess z0 (straight line, or a previous solution re-gridded)
      -> costates by least squares (Eq. 17) when the guess has none
      -> f0 = f(z0), RK4 over alpha in [0, 1] of dz/dalpha = -J(z)^-1 f0 (Eq. 15)
         and a fixed number of Newton corrections
      -> ApproachResult (status, never an exception)

From the straight line all but the checks and the result object is one compiled call
(``_kernels.solve_from_line``); from a previous solution the re-gridding is numpy and
the rest one compiled call (``_kernels.homotopy_unpacked``).
"""

from __future__ import annotations

import functools
import math
import numbers
from typing import NamedTuple

import numpy as np

from . import _kernels
from ._linear import SINGULAR_BAND, SINGULAR_SCHUR, SOLVED
from .homotopy import HomotopyOptions
from .layout import KAPPA, LAM1, LAM2, PSI, X, Y, n_unknowns, split
from .problem import ApproachProblem
from .result import STATUS_MESSAGES, ApproachResult, SolveStatus

TWO_PI = 2.0 * math.pi
HEADING_BUMP = 0.3
"""Largest heading bump [rad] added to the straight-line guess when |psi0| is small.

With psi = 0 at every node the Jacobian is singular (d cos psi / d psi = 0, so the
x-quadrature row and the lam3 column vanish): the seed's guess cannot start a
straight-in. The guess's heading gets ``b sin(pi r / rF)``, b = (HEADING_BUMP - |psi0|)
toward the centreline (sign of -y0, + on it), and nothing once |psi0| >= HEADING_BUMP:
continuous in psi0, and the seed's guess unchanged for the turns of its figures."""


DEFAULT_OPTIONS = HomotopyOptions()
"""The seed's method: 20 RK4 steps (delta alpha = 0.05), 2 Newton steps, tol 1e-8."""


@functools.lru_cache(maxsize=32, typed=True)
def _options(steps: int, newton_steps: int, tol: float) -> HomotopyOptions:
    """Validated options, built once per distinct (typed) value (raises as HomotopyOptions)."""
    return HomotopyOptions(steps=steps, newton_steps=newton_steps, tol=tol)


class TurnPair(NamedTuple):
    """Solutions onto the same final heading turning each way (seed Fig. 3)."""

    right: ApproachResult
    """psi0 in [0, 2 pi): net clockwise (or no) turn."""
    left: ApproachResult
    """psi0 in [-2 pi, 0): net counter-clockwise turn."""


def heading_bump(problem: ApproachProblem) -> float:
    """Amplitude b [rad] of the straight-line guess's heading bump (see HEADING_BUMP)."""
    return max(HEADING_BUMP - abs(problem.psi0), 0.0) * (-1.0 if problem.y0 > 0.0 else 1.0)


def straight_line_guess(problem: ApproachProblem) -> np.ndarray:
    """The seed's initial guess: every state linear in r, costates zero.

    For |psi0| < HEADING_BUMP the heading also gets a bump (see HEADING_BUMP).

    Returns
    -------
    ndarray, shape (6 (N + 1) + 2,)
    """
    p = problem
    return _kernels.straight_line(p.kappa0, p.psi0, p.x0, p.y0, heading_bump(p), p.nodes)


def regrid_guess(previous: ApproachResult, problem: ApproachProblem, length_scale: float = 1.0) -> np.ndarray:
    """A previous solution as the guess for a new problem (warm start).

    The previous path is aligned at its end (the threshold): the new downrange rF
    samples the last rF of it (held at its start value if rF is longer). States and
    costates are interpolated linearly onto the new grid.

    Parameters
    ----------
    previous : ApproachResult
    problem : ApproachProblem
    length_scale : float
        Previous length unit in new units (L_old / L_new): lengths scale by it,
        kappa by 1/length_scale, lam1, lam2, (lam3, lam4) by its -2, -3, -4th powers.

    Returns
    -------
    ndarray, shape (6 (N + 1) + 2,)
    """
    a = length_scale
    r_new = np.linspace(0.0, problem.rf, problem.nodes + 1)
    r_old = _aligned(previous, r_new, problem.rf, a)
    z = np.empty(n_unknowns(problem.nodes))
    zn, glob = split(z, problem.nodes)
    fields = {
        KAPPA: previous.kappa / a,
        PSI: previous.psi,
        X: previous.x * a,
        Y: previous.y * a,
        LAM1: previous.lam[:, 0] / a**2,
        LAM2: previous.lam[:, 1] / a**3,
    }
    for var, values in fields.items():
        zn[:, var] = np.interp(r_old, previous.r, values)
    glob[:] = previous.lam[0, 2:] / a**4
    return z


def guess_heading(previous: ApproachResult, rf: float, length_scale: float = 1.0) -> float:
    """Initial heading [rad] of :func:`regrid_guess` for a new downrange ``rf``.

    The warm start continues ``previous`` from the point ``rf`` before its end; of the two
    2 pi branches of a new psi0 (:func:`turn_branches`) the one within pi of this heading is
    the one that guess fits (the other is a full turn away from it).
    """
    return float(np.interp(_aligned(previous, 0.0, rf, length_scale), previous.r, previous.psi))


def _aligned(previous: ApproachResult, r_new: np.ndarray | float, rf: float, a: float) -> np.ndarray | float:
    """Downrange in ``previous`` (its units) of new downrange ``r_new``, both paths ending at the threshold.

    ``a`` is L_old / L_new; points before the start of ``previous`` are held at its start.
    """
    return np.clip((r_new + previous.rf * a - rf) / a, 0.0, previous.rf)


class _Run(NamedTuple):
    """What a compiled solve returns (see _kernels.homotopy_unpacked)."""

    status: SolveStatus
    linear_solves: int
    fallback_solves: int
    unpacked: tuple
    """_kernels.unpack's (r, kappa, psi, x, y, u, lam, bc_error, cost, residual norm)."""


_STATUS_OF_CODE = {
    SOLVED: SolveStatus.SUCCESS,
    SINGULAR_BAND: SolveStatus.SINGULAR_JACOBIAN,
    SINGULAR_SCHUR: SolveStatus.SINGULAR_JACOBIAN,
    _kernels.NON_FINITE: SolveStatus.NON_FINITE,
}
_GUESS_FAILURES = {
    SINGULAR_BAND: (SolveStatus.SINGULAR_JACOBIAN, "singular normal equations of the costate estimate"),
    SINGULAR_SCHUR: (SolveStatus.SINGULAR_JACOBIAN, "singular normal equations of the costate estimate"),
    _kernels.NON_FINITE: (SolveStatus.NON_FINITE, "non-finite initial guess"),
}


@functools.lru_cache(maxsize=8)
def _no_history(nodes: int) -> np.ndarray:
    """The empty (0, 2, N + 1) history array of a solve that records nothing (never written)."""
    return np.empty((0, 2, nodes + 1))


def _result(
    problem: ApproachProblem,
    options: HomotopyOptions,
    run: _Run,
    costate_solves: int,
    history: np.ndarray | None,
) -> ApproachResult:
    """Package a run; a SUCCESS of the iteration is downgraded if f is above tolerance."""
    r, kappa, psi, x, y, u, lam, bc_error, cost, res_norm = run.unpacked
    status = run.status
    if status is SolveStatus.SUCCESS and not res_norm <= options.tol:
        status = SolveStatus.NOT_CONVERGED
    message = STATUS_MESSAGES[status]
    if status is SolveStatus.NOT_CONVERGED:
        message += f" (|f| = {res_norm:.3g} > tol = {options.tol:.3g})"
    return ApproachResult(
        converged=status is SolveStatus.SUCCESS,
        status=status,
        message=message,
        cost=cost,
        residual_norm=res_norm,
        bc_error=bc_error,
        linear_solves=run.linear_solves,
        costate_solves=costate_solves,
        fallback_solves=run.fallback_solves,
        r=r,
        kappa=kappa,
        psi=psi,
        x=x,
        y=y,
        u=u,
        lam=lam,
        psi0=problem.psi0,
        history=history,
    )


def _failed(problem: ApproachProblem, status: SolveStatus, reason: str) -> ApproachResult:
    """Result for data the method cannot start from (NaN arrays, nothing solved)."""
    n = problem.nodes if isinstance(problem.nodes, int) and problem.nodes > 0 else 1
    nan = np.full(n + 1, np.nan)
    return ApproachResult(
        converged=False,
        status=status,
        message=f"{STATUS_MESSAGES[status]}: {reason}",
        cost=math.nan,
        residual_norm=math.inf,
        bc_error=np.full(8, np.nan),
        linear_solves=0,
        costate_solves=0,
        fallback_solves=0,
        r=nan.copy(),
        kappa=nan.copy(),
        psi=nan.copy(),
        x=nan.copy(),
        y=nan.copy(),
        u=nan.copy(),
        lam=np.full((n + 1, 4), np.nan),
        psi0=problem.psi0,
    )


def solve(
    problem: ApproachProblem,
    options: HomotopyOptions | None = None,
    *,
    guess: ApproachResult | None = None,
    guess_length_scale: float = 1.0,
    record: bool = False,
) -> ApproachResult:
    """Solve one approach problem with the fixed-cost homotopy.

    Parameters
    ----------
    problem : ApproachProblem
    options : HomotopyOptions, optional
    guess : ApproachResult, optional
        Previous solution to warm-start from (see :func:`regrid_guess`); its costates
        are used, so no costate estimate is made. Default: the straight line.
    guess_length_scale : float
        ``L_old / L_new`` when the guess was solved in other length units.
    record : bool
        Keep the path at every RK4 step in ``result.history``.

    Returns
    -------
    ApproachResult
        Never raises for numerical trouble or bad data: see ``status``.
    """
    options = options or DEFAULT_OPTIONS
    reason = problem.invalid_reason()
    if reason:
        return _failed(problem, SolveStatus.INVALID_INPUT, reason)
    reason = problem.infeasible_reason()
    if reason:
        return _failed(problem, SolveStatus.INFEASIBLE, reason)
    p = problem
    history = np.full((options.steps + 1, 2, p.nodes + 1), np.nan) if record else _no_history(p.nodes)
    steps, newton_steps = options.steps, options.newton_steps
    if guess is None:
        guess_code, code, solves, fallbacks, unpacked = _kernels.solve_from_line(
            p.kappa0, p.psi0, p.x0, p.y0, heading_bump(p), p.rf, p.nodes, steps, newton_steps, history
        )
        if guess_code != SOLVED:
            return _failed(problem, *_GUESS_FAILURES[guess_code])
        costate_solves = 1
    elif not (isinstance(guess_length_scale, numbers.Real) and 0.0 < guess_length_scale < math.inf):
        reason = f"guess_length_scale must be finite and > 0, got {guess_length_scale!r}"
        return _failed(problem, SolveStatus.INVALID_INPUT, reason)
    else:
        z0 = regrid_guess(guess, problem, guess_length_scale)
        if not np.isfinite(z0).all():
            return _failed(problem, SolveStatus.NON_FINITE, "non-finite initial guess")
        code, solves, fallbacks, unpacked = _kernels.homotopy_unpacked(
            z0, p.kappa0, p.psi0, p.x0, p.y0, p.rf, steps, newton_steps, history
        )
        costate_solves = 0
    run = _Run(_STATUS_OF_CODE[code], int(solves), int(fallbacks), unpacked)
    return _result(problem, options, run, costate_solves, history if record else None)


def solve_approach(
    x0: float,
    y0: float,
    psi0: float,
    rf: float,
    *,
    nodes: int = 100,
    steps: int = 20,
    newton_steps: int = 2,
    tol: float = 1e-8,
    kappa0: float = 0.0,
    guess: ApproachResult | None = None,
    record: bool = False,
) -> ApproachResult:
    """Minimum integral of squared curvature rate from (x0, y0, psi0) to the threshold.

    Nondimensional: threshold at the origin, landing along +x, path length ``rf``,
    initial curvature ``kappa0`` (the seed's 0: wings level).
    ``psi0``'s 2 pi branch selects the turn (see :func:`solve_both_turns`). The cost is
    ``4 * steps + newton_steps`` linear solves with the Jacobian, whatever the data
    (:func:`linear_solve_count`).

    Examples
    --------
    >>> import math
    >>> res = solve_approach(-1.0, -0.5, 3 * math.pi / 4, 2.0)   # seed Fig. 1
    >>> res.converged, res.linear_solves
    (True, 82)
    """
    try:
        options = _options(steps, newton_steps, tol)
    except (TypeError, ValueError) as exc:
        return _failed(ApproachProblem(x0, y0, psi0, rf, nodes, kappa0), SolveStatus.INVALID_INPUT, str(exc))
    return solve(ApproachProblem(x0, y0, psi0, rf, nodes, kappa0), options, guess=guess, record=record)


def turn_branches(psi0: float) -> tuple[float, float]:
    """(right, left) 2 pi branches of a heading: in [0, 2 pi) and [-2 pi, 0); NaN for NaN or inf."""
    if not math.isfinite(psi0):
        return math.nan, math.nan  # each solve then reports INVALID_INPUT
    right = math.fmod(psi0, TWO_PI)
    if right < 0.0:
        right += TWO_PI
    if right >= TWO_PI:  # -tiny + 2 pi rounds to 2 pi
        right = 0.0
    return right, right - TWO_PI


def solve_both_turns(x0: float, y0: float, psi0: float, rf: float, **kwargs) -> TurnPair:
    """Solve the right- and the left-turn problems (seed Fig. 3); kwargs as solve_approach."""
    right, left = turn_branches(psi0)
    return TurnPair(
        right=solve_approach(x0, y0, right, rf, **kwargs),
        left=solve_approach(x0, y0, left, rf, **kwargs),
    )


def linear_solve_count(steps: int = 20, newton_steps: int = 2) -> int:
    """Linear solves with the Jacobian in one solve, known before solving."""
    return HomotopyOptions(steps=steps, newton_steps=newton_steps).linear_solves
