"""Solve the approach problem by the seed's homotopy method, at a bounded cost known before solving.

Pipeline (each step a short function below)::

    initial guess z0 (straight line, a previous solution re-gridded, or a given iterate)
      -> costates by least squares (Eq. 17) when the guess has none
      -> f0 = f(z0), RK4 over alpha in [0, 1] of dz/dalpha = -J(z)^-1 f0 (Eq. 15)
         and Newton corrections until the tolerance (at most ``newton_steps``)
      -> with limits inside (a barrier): a few Newton steps on each smaller barrier weight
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

from ..result import STATUS_MESSAGES, ApproachResult, SolveResult, SolveStatus
from . import _kernels
from ._linear import SINGULAR_BAND, SINGULAR_SCHUR, SOLVED
from .layout import KAPPA, LAM1, LAM2, PSI, X, Y, n_unknowns, split
from .limits import BarrierOptions, constraint_array
from .options import RK4_STAGES, HomotopyOptions
from .problem import ApproachProblem

TWO_PI = 2.0 * math.pi
HEADING_BUMP = 0.3
"""Largest heading bump [rad] added to the straight-line guess when |psi0| is small.

With psi = 0 at every node the Jacobian is singular (d cos psi / d psi = 0, so the
x-quadrature row and the lam3 column vanish): the seed's guess cannot start a
straight-in. The guess's heading gets ``b sin(pi r / rF)``, b = (HEADING_BUMP - |psi0|)
toward the centreline (sign of -y0, + on it), and nothing once |psi0| >= HEADING_BUMP:
continuous in psi0, and the seed's guess unchanged for the turns of its figures."""


DEFAULT_OPTIONS = HomotopyOptions()
"""The seed's method: 20 RK4 steps (delta alpha = 0.05), then Newton (at most 6) to tol 1e-8."""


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
    alpha: float
    """The homotopy parameter reached (1 unless the continuation stopped early)."""
    unpacked: tuple
    """_kernels.unpack's (r, kappa, psi, x, y, u, lam, bc_error, cost, residual norm)."""


_STATUS_OF_CODE = {
    SOLVED: SolveStatus.SUCCESS,
    SINGULAR_BAND: SolveStatus.SINGULAR_JACOBIAN,
    SINGULAR_SCHUR: SolveStatus.SINGULAR_JACOBIAN,
    _kernels.NON_FINITE: SolveStatus.NON_FINITE,
    _kernels.STEP_BUDGET: SolveStatus.NOT_CONVERGED,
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


def _result(problem: ApproachProblem, options: HomotopyOptions, run: _Run, costate_solves: int,
            history: np.ndarray | None, bound: int) -> ApproachResult:
    """Package a run; a SUCCESS of the iteration is downgraded if f is above tolerance."""
    cost, res_norm = run.unpacked[-2:]
    status = run.status
    if status is SolveStatus.SUCCESS and not res_norm <= options.tol:
        status = SolveStatus.NOT_CONVERGED
    message = STATUS_MESSAGES[status]
    if status is SolveStatus.NOT_CONVERGED:
        message += f" (|f| = {res_norm:.3g} > tol = {options.tol:.3g})" if run.alpha >= 1.0 else \
            f" (the step control used its budget at alpha = {run.alpha:.3f})"
    return _packaged(problem, SolveResult.outcome(status, message, cost), run, costate_solves, history, bound)


def _failed(problem: ApproachProblem, status: SolveStatus, reason: str, bound: int = 0) -> ApproachResult:
    """Result for data the method cannot start from (NaN arrays, nothing solved)."""
    n = problem.nodes if isinstance(problem.nodes, int) and problem.nodes > 0 else 1
    per_node = [np.full(n + 1, np.nan) for _ in range(6)]  # r, kappa, psi, x, y, u
    unpacked = (*per_node, np.full((n + 1, 4), np.nan), np.full(8, np.nan), math.nan, math.inf)
    return _packaged(problem, SolveResult.failure(status, reason), _Run(status, 0, 0, 0.0, unpacked), 0, None, bound)


def _packaged(problem: ApproachProblem, base: dict[str, object], run: _Run, costate_solves: int,
              history: np.ndarray | None, bound: int) -> ApproachResult:
    """ApproachResult of the base fields (:meth:`SolveResult.outcome` or ``failure``), a run's iterate and counts."""
    r, kappa, psi, x, y, u, lam, bc_error, _, res_norm = run.unpacked
    return ApproachResult(
        **base,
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
        linear_solve_bound=bound,
    )


def solve_bound(options: HomotopyOptions, barrier: BarrierOptions | None = None) -> int:
    """Most linear solves of one :func:`solve` with these options, known before solving."""
    if barrier is None:
        return options.linear_solves
    return RK4_STAGES * barrier.step_budget(options.steps) + options.newton_steps + barrier.extra_solves()


def solve(
    problem: ApproachProblem,
    options: HomotopyOptions | None = None,
    *,
    guess: ApproachResult | np.ndarray | None = None,
    guess_length_scale: float = 1.0,
    record: bool = False,
    barrier: BarrierOptions | None = None,
) -> ApproachResult:
    """Solve one approach problem with the bounded-cost homotopy.

    Parameters
    ----------
    problem : ApproachProblem
    options : HomotopyOptions, optional
    guess : ApproachResult or ndarray, optional
        Previous solution to warm-start from (see :func:`regrid_guess`), whose costates are
        used (no costate estimate), or an iterate z of shape (6 (N + 1) + 2,) on the
        problem's grid. Default: the straight line.
    guess_length_scale : float
        ``L_old / L_new`` when the guess was solved in other length units.
    record : bool
        Keep the path at every accepted RK4 step in ``result.history``.
    barrier : BarrierOptions, optional
        Put ``problem.limits`` inside the necessary conditions (see
        :mod:`homotopy_core.approach.limits`); default: the seed's conditions without limits.

    Returns
    -------
    ApproachResult
        Never raises for numerical trouble or bad data: see ``status``. ``linear_solves`` is at
        most ``linear_solve_bound`` = :func:`solve_bound` of the options.
    """
    options = options or DEFAULT_OPTIONS
    bound = solve_bound(options, barrier)
    reason = problem.invalid_reason() or _barrier_reason(problem, barrier)
    if reason:
        return _failed(problem, SolveStatus.INVALID_INPUT, reason, bound)
    reason = problem.infeasible_reason()
    if reason:
        return _failed(problem, SolveStatus.INFEASIBLE, reason, bound)
    z0, failure = _start(problem, guess, guess_length_scale)
    if failure is not None:
        return _failed(problem, *failure, bound=bound)
    rows = (barrier.step_budget(options.steps) if barrier else options.steps) + 1
    history = np.full((rows, 2, problem.nodes + 1), np.nan) if record else _no_history(problem.nodes)
    run = _run(problem, options, barrier, z0, history)
    if not isinstance(run, _Run):
        return _failed(problem, *run, bound=bound)
    return _result(problem, options, run, int(z0 is None), history if record else None, bound)


def _barrier_reason(problem: ApproachProblem, barrier: BarrierOptions | None) -> str:
    if barrier is None:
        return ""
    if problem.limits is None:
        return "a solve with the barrier needs the problem's limits"
    reason = problem.limits.invalid_reason()
    if reason:
        return reason
    if not abs(problem.kappa0) < problem.limits.kappa_max:
        return f"initial curvature {problem.kappa0:.6g} is not inside the bank limit {problem.limits.kappa_max:.6g}"
    return ""


def _start(problem: ApproachProblem, guess: ApproachResult | np.ndarray | None,
           scale: float) -> tuple[np.ndarray | None, tuple | None]:
    """(z0 or None for the straight line, failure (status, reason) or None) of a solve."""
    if guess is None:
        return None, None
    n_z = n_unknowns(problem.nodes)
    if isinstance(guess, np.ndarray):
        z = np.array(guess, dtype=float)
        if z.shape != (n_z,):
            return z, (SolveStatus.INVALID_INPUT, f"guess of shape {z.shape}, expected ({n_z},)")
    elif not (isinstance(scale, numbers.Real) and 0.0 < scale < math.inf):
        return None, (SolveStatus.INVALID_INPUT, f"guess_length_scale must be finite and > 0, got {scale!r}")
    else:
        z = regrid_guess(guess, problem, scale)
    if not np.isfinite(z).all():
        return z, (SolveStatus.NON_FINITE, "non-finite initial guess")
    return z, None


def _run(problem: ApproachProblem, options: HomotopyOptions, barrier: BarrierOptions | None,
         z0: np.ndarray | None, history: np.ndarray) -> _Run | tuple:
    """The compiled solve (from the straight line when ``z0`` is None: one call, costates by Eq. 17
    in it); with a barrier, then its reductions of mu (Newton only). A (status, reason) tuple
    when the straight line's costate estimate fails."""
    p = problem
    bc = np.array([p.kappa0, p.psi0, p.x0, p.y0])
    mu = barrier.weight * p.limits.kappa_max * p.limits.rate_max / p.rf if barrier else 0.0
    con = constraint_array(p.limits if barrier else None, mu, barrier.exponent if barrier else 8.0)
    budget = barrier.step_budget(options.steps) if barrier else options.steps
    ctl = np.array([options.steps, options.newton_steps, budget], dtype=np.int64)
    if z0 is None:
        guess_code, code, solves, fallbacks, alpha, unpacked, z = _kernels.solve_from_line(
            bc, heading_bump(p), p.rf, p.nodes, con, ctl, options.tol, history)
        if guess_code != SOLVED:
            return _GUESS_FAILURES[guess_code]
    else:
        z = z0.copy()
        code, solves, fallbacks, alpha, unpacked = _kernels.homotopy_unpacked(z, bc, p.rf, con, ctl, options.tol,
                                                                               history)
    for _ in range(barrier.reductions if barrier else 0):
        if not (code == SOLVED and unpacked[-1] <= options.tol):
            break
        con[1] /= barrier.reduction_factor
        reduced = z.copy()
        ctl_r = np.array([0, barrier.reduction_newton, 0], dtype=np.int64)
        code_r, solves_r, fallbacks_r, _, unpacked_r = _kernels.homotopy_unpacked(
            reduced, bc, p.rf, con, ctl_r, options.tol, _no_history(p.nodes))
        solves, fallbacks = solves + solves_r, fallbacks + fallbacks_r
        if not (code_r == SOLVED and unpacked_r[-1] <= options.tol):
            break  # keep the last mu that converged
        z, unpacked = reduced, unpacked_r
    return _Run(_STATUS_OF_CODE[code], int(solves), int(fallbacks), float(alpha), unpacked)


def solve_approach(
    x0: float,
    y0: float,
    psi0: float,
    rf: float,
    *,
    nodes: int = 100,
    steps: int = 20,
    newton_steps: int = 6,
    tol: float = 1e-8,
    kappa0: float = 0.0,
    guess: ApproachResult | None = None,
    record: bool = False,
) -> ApproachResult:
    """Minimum integral of squared curvature rate from (x0, y0, psi0) to the threshold.

    Nondimensional: threshold at the origin, landing along +x, path length ``rf``,
    initial curvature ``kappa0`` (the seed's 0: wings level).
    ``psi0``'s 2 pi branch selects the turn (see :func:`solve_both_turns`). The cost is at
    most ``4 * steps + newton_steps`` linear solves with the Jacobian, whatever the data
    (:func:`linear_solve_count`): Newton stops at the tolerance.

    Examples
    --------
    >>> import math
    >>> res = solve_approach(-1.0, -0.5, 3 * math.pi / 4, 2.0)   # seed Fig. 1
    >>> res.converged, res.linear_solves <= linear_solve_count()
    (True, True)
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


def linear_solve_count(steps: int = 20, newton_steps: int = 6) -> int:
    """Most linear solves with the Jacobian of one solve, known before solving."""
    return HomotopyOptions(steps=steps, newton_steps=newton_steps).linear_solves
