"""The seed's example of the direct method (section 5): the optimal launch problem.

Constant thrust acceleration 1, no gravity, from rest at the origin, final time 1;
states x, y, vx, vy and input the thrust angle theta::

    x' = vx,   y' = vy,   vx' = cos(theta),   vy' = sin(theta),

with y(1) = altitude (0.2), x(1) and vy(1) free; maximise J = vx(1). All quantities are
nondimensional (unit acceleration, unit final time).

The trapezoidal rule on N intervals turns the dynamics into phi_D(eta) = 0 with the
unknowns ordered node-wise, ``eta = [x_0, y_0, vx_0, vy_0, theta_0, x_1, ...]``, so that
the Jacobian is banded; :func:`solve_launch` hands it to :func:`~homotopy_core.direct.solve_direct`.
:func:`linear_tangent_optimum` is the independent analytic answer.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.sparse

from ..result import SolveResult, SolveStatus
from ..validation import whole_number
from .method import DirectOptions, DirectResult, solve_direct

NODE_SIZE = 5
"""Unknowns per node: x, y, vx, vy, theta."""
X, Y, VX, VY, THETA = range(NODE_SIZE)
ALTITUDE = 0.2
"""Final altitude y(1). The seed names it only as "the specified altitude" (指定高度); 0.2
gives the linear-tangent optimum J* = 0.9364, the seed's J = 0.937."""
GUESS_FINAL_STATE = (0.3, 0.2, 0.6, 0.4)
"""Final (x, y, vx, vy) of the crude initial guess: states linear in t from rest."""


@dataclass(frozen=True)
class LaunchTranscription:
    """Trapezoidal transcription of the launch problem (a :class:`~homotopy_core.direct.DirectProblem`).

    Constraints, in order (``m = 4 * nodes + 5``): the initial state x(0), y(0), vx(0),
    vy(0); the four trapezoidal defects of every interval; y(1) - altitude.

    Parameters
    ----------
    nodes : int
        Number of intervals N; ``n = 5 * (N + 1)`` unknowns.
    altitude : float
        Required y(1).
    """

    nodes: int
    altitude: float = ALTITUDE
    maximize: bool = True

    @property
    def size(self) -> int:
        """Number of unknowns n."""
        return NODE_SIZE * (self.nodes + 1)

    @property
    def t(self) -> np.ndarray:
        """Node times, shape (N + 1,)."""
        return np.linspace(0.0, 1.0, self.nodes + 1)

    def unpack(self, eta: np.ndarray) -> np.ndarray:
        """eta as a (N + 1, 5) array of nodes ``[x, y, vx, vy, theta]``."""
        return np.asarray(eta).reshape(self.nodes + 1, NODE_SIZE)

    def constraints(self, eta: np.ndarray) -> np.ndarray:
        """phi_D(eta), shape (4 N + 5,)."""
        z = self.unpack(eta)
        half_h = 0.5 / self.nodes
        rates = np.column_stack([z[:, VX], z[:, VY], np.cos(z[:, THETA]), np.sin(z[:, THETA])])
        defects = np.diff(z[:, :THETA], axis=0) - half_h * (rates[:-1] + rates[1:])
        return np.concatenate([z[0, :THETA], defects.ravel(), [z[-1, Y] - self.altitude]])

    def constraints_jacobian(self, eta: np.ndarray) -> scipy.sparse.csr_matrix:
        """d phi_D / d eta, sparse, shape (4 N + 5, 5 (N + 1))."""
        theta = self.unpack(eta)[:, THETA]
        half_h = 0.5 / self.nodes
        rows, cols, constant = _jacobian_pattern(self.nodes)
        k = np.arange(self.nodes)
        row_vx, row_vy = 4 + 4 * k + 2, 4 + 4 * k + 3
        left, right = NODE_SIZE * k + THETA, NODE_SIZE * (k + 1) + THETA
        theta_rows = np.concatenate([row_vx, row_vx, row_vy, row_vy])
        theta_cols = np.concatenate([left, right, left, right])
        theta_vals = half_h * np.concatenate(
            [np.sin(theta[:-1]), np.sin(theta[1:]), -np.cos(theta[:-1]), -np.cos(theta[1:])]
        )
        shape = (4 * self.nodes + 5, self.size)
        return scipy.sparse.csr_matrix(
            (
                np.concatenate([constant, theta_vals]),
                (np.concatenate([rows, theta_rows]), np.concatenate([cols, theta_cols])),
            ),
            shape=shape,
        )

    def cost(self, eta: np.ndarray) -> float:
        """J = vx(1)."""
        return float(self.unpack(eta)[-1, VX])

    def cost_gradient(self, eta: np.ndarray) -> np.ndarray:
        """dJ / d eta, shape (n,)."""
        grad = np.zeros(self.size)
        grad[NODE_SIZE * self.nodes + VX] = 1.0
        return grad

    def initial_guess(self) -> np.ndarray:
        """Crude eta0, shape (n,): states linear in t from rest at the origin to
        :data:`GUESS_FINAL_STATE`, theta constant along that final velocity. It violates the
        dynamics (x and y should be quadratic) and is meant to: STEP-1 starts from any eta0.
        """
        t = self.t[:, np.newaxis]
        states = t * np.asarray(GUESS_FINAL_STATE)
        theta = np.full((self.nodes + 1, 1), math.atan2(GUESS_FINAL_STATE[VY], GUESS_FINAL_STATE[VX]))
        return np.hstack([states, theta]).ravel()


@functools.cache
def _jacobian_pattern(nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows, columns and values of the theta-independent entries of d phi_D / d eta.

    Defect ``i`` of interval k (row ``4 + 4 k + i``) is
    ``s_i(k+1) - s_i(k) - h/2 (rate_i(k) + rate_i(k+1))`` with rate = (vx, vy, cos, sin).
    Built once per N (cached); callers must not modify the arrays.
    """
    half_h = 0.5 / nodes
    k = np.repeat(np.arange(nodes), 4)
    i = np.tile(np.arange(4), nodes)
    defect_rows = 4 + 4 * k + i
    entries = [(np.arange(4), np.arange(4), np.ones(4))]
    entries.append((defect_rows, NODE_SIZE * (k + 1) + i, np.ones(4 * nodes)))
    entries.append((defect_rows, NODE_SIZE * k + i, -np.ones(4 * nodes)))
    position = i < 2
    for node in (k, k + 1):
        entries.append((defect_rows[position], (NODE_SIZE * node + i + 2)[position], -half_h * np.ones(position.sum())))
    entries.append((np.array([4 * nodes + 4]), np.array([NODE_SIZE * nodes + Y]), np.ones(1)))
    rows, cols, vals = (np.concatenate(part) for part in zip(*entries, strict=True))
    return rows, cols, vals


@dataclass
class LaunchResult(SolveResult):
    """Solution of the launch problem by the direct homotopy (OptimizeResult style; ``cost``: vx(1) of the
    returned trajectory, the other base fields: :class:`SolveResult`).

    Arrays over time have shape ``(nodes + 1,)``, nondimensional.

    Attributes
    ----------
    cost_on_path : float
        J on the STEP-2 path at ``alpha``: ``j1_step1 + (j1_step2 - j1_step1) * alpha``.
    alpha : float
        Extrapolated singular alpha of STEP-2 (or where the solve stopped).
    constraint_norm : float
        Max-norm of phi_D (dynamics, initial state, final altitude).
    linear_solves : int
        Cholesky factorizations: ``DirectOptions.linear_solves``, fixed by the options, for a
        solve that runs to its end; fewer when it fails or STEP-2 stops early at the fold.
    t, x, y, vx, vy, theta : ndarray, shape (nodes + 1,)
    step1_history, step2_history : ndarray, shape (steps + 1, 5, nodes + 1) or None
        ``[x, y, vx, vy, theta]`` over t after every STEP-1 / STEP-2 step (``record=True``).
    step2_alpha : ndarray, shape (steps + 1,) or None
        alpha of every ``step2_history`` entry.
    determinant_history : ndarray, shape (k, 3) or None
        STEP-2 rows ``(alpha, log det(A A^T), sigma_min(A))`` (``record=True``).
    """

    cost_on_path: float
    alpha: float
    constraint_norm: float
    linear_solves: int
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    theta: np.ndarray
    step1_history: np.ndarray | None = field(default=None, repr=False)
    step2_history: np.ndarray | None = field(default=None, repr=False)
    step2_alpha: np.ndarray | None = field(default=None, repr=False)
    determinant_history: np.ndarray | None = field(default=None, repr=False)


def _trajectories(transcription: LaunchTranscription, history: np.ndarray | None) -> np.ndarray | None:
    """History of eta, shape (k, n), as (k, 5, N + 1) node arrays over t."""
    if history is None:
        return None
    return history.reshape(len(history), transcription.nodes + 1, NODE_SIZE).transpose(0, 2, 1)


def _launch_result(transcription: LaunchTranscription, direct: DirectResult, record: bool) -> LaunchResult:
    """LaunchResult from the generic direct result."""
    eta = direct.eta if direct.eta.shape == (transcription.size,) else np.full(transcription.size, np.nan)
    z = transcription.unpack(eta)
    recorded = record and direct.step2_history is not None
    return LaunchResult(
        converged=direct.converged,
        status=direct.status,
        message=direct.message,
        cost=direct.cost,
        cost_on_path=direct.cost_on_path,
        alpha=direct.alpha,
        constraint_norm=direct.constraint_norm,
        linear_solves=direct.linear_solves,
        t=transcription.t,
        x=z[:, X],
        y=z[:, Y],
        vx=z[:, VX],
        vy=z[:, VY],
        theta=z[:, THETA],
        step1_history=_trajectories(transcription, direct.step1_history),
        step2_history=_trajectories(transcription, direct.step2_history),
        step2_alpha=direct.monitor[:, 0] if recorded else None,
        determinant_history=direct.monitor if recorded else None,
    )


def solve_launch(
    *,
    nodes: int = 50,
    j1_step1: float = 0.8,
    j1_step2: float = 1.0,
    dalpha: float = 0.02,
    step1_steps: int = 50,
    corrector_steps: int = 2,
    altitude: float = ALTITUDE,
    record: bool = False,
) -> LaunchResult:
    """Maximum final horizontal velocity of the launch problem (seed section 5).

    STEP-1 goes from the crude :meth:`LaunchTranscription.initial_guess` to a trajectory
    with vx(1) = ``j1_step1``; STEP-2 aims at vx(1) = ``j1_step2`` and stops at the fold.

    Parameters
    ----------
    nodes : int
        Trapezoidal intervals N (at least 1; at N = 1 the Gram matrix is singular, reported as such).
    j1_step1, j1_step2 : float
        Targets of vx(1) below and above the optimum (seed: 0.8 and 1.0).
    dalpha : float
        Largest STEP-2 step (seed: 0.02).
    step1_steps : int
        RK4 steps of STEP-1.
    corrector_steps : int
        Gauss-Newton corrections after STEP-1 and at the optimum (0: the seed's method).
    altitude : float
        Required y(1), in [0, 0.5) (0.5 is the straight-up limit).
    record : bool
        Keep the trajectories over alpha and the STEP-2 determinant history.

    Returns
    -------
    LaunchResult
        Never raises: bad data give :attr:`SolveStatus.INVALID_INPUT`.
    """
    try:
        options = DirectOptions(step1_steps=step1_steps, dalpha=dalpha, corrector_steps=corrector_steps)
        transcription = LaunchTranscription(nodes=whole_number(nodes, "nodes", 1), altitude=float(altitude))
        if not 0.0 <= altitude < 0.5:
            raise ValueError(f"altitude must be in [0, 0.5), got {altitude!r}")
    except (TypeError, ValueError) as exc:
        return _invalid_launch(str(exc))
    with np.errstate(all="ignore"):
        direct = solve_direct(transcription, transcription.initial_guess(), j1_step1, j1_step2, options, record=record)
    return _launch_result(transcription, direct, record)


def _invalid_launch(message: str) -> LaunchResult:
    """LaunchResult for options that cannot be solved."""
    empty = np.empty(0)
    return LaunchResult(
        **SolveResult.failure(SolveStatus.INVALID_INPUT, message),
        cost_on_path=math.nan,
        alpha=0.0,
        constraint_norm=math.nan,
        linear_solves=0,
        t=empty,
        x=empty,
        y=empty,
        vx=empty,
        vy=empty,
        theta=empty,
    )


def _final_altitude(c: float) -> float:
    """y(1) under tan(theta) = c (1 - t): ``(c sqrt(1 + c**2) - asinh c) / (2 c**2)``."""
    if c < 1e-4:
        return c / 3.0 - c**3 / 10.0
    return (c * math.sqrt(1.0 + c * c) - math.asinh(c)) / (2.0 * c * c)


def linear_tangent_optimum(altitude: float = ALTITUDE, *, c_max: float = 1e6) -> tuple[float, float]:
    """Exact optimum of the continuous launch problem: the linear tangent law.

    Derivation. With H = l_x vx + l_y vy + l_vx cos(theta) + l_vy sin(theta), the costate
    equations give l_x, l_y constant, l_vx' = -l_x, l_vy' = -l_y. Maximising vx(1) with x(1)
    and vy(1) free gives l_x(1) = 0, l_vy(1) = 0 and l_vx(1) = 1, hence l_x = 0, l_vx = 1,
    l_vy = c (1 - t) with c = -l_y. Maximising H over theta (Pontryagin) gives
    tan(theta) = c (1 - t), cos(theta) = 1 / sqrt(1 + s**2 c**2) with s = 1 - t. Then::

        vx(1) = int_0^1 ds / sqrt(1 + c**2 s**2) = asinh(c) / c,
        y(1)  = int_0^1 (1 - t) sin(theta) dt = int_0^1 c s**2 / sqrt(1 + c**2 s**2) ds
              = (c sqrt(1 + c**2) - asinh c) / (2 c**2),

    (y(1) = int_0^1 vy dt = int_0^1 (1 - t) vy' dt by parts). y(1) rises monotonically
    from 0 (c = 0, level thrust) to 1/2 (c -> inf, vertical thrust), so ``brentq`` finds the
    unique c with y(1) = altitude.

    Parameters
    ----------
    altitude : float
        Required y(1), in (0, 0.5).
    c_max : float
        Upper end of the bracket for c.

    Returns
    -------
    c : float
        Slope of the linear tangent law.
    vx_final : float
        The optimal J = vx(1).
    """
    if not 0.0 < altitude < _final_altitude(c_max):
        raise ValueError(f"altitude must be in (0, 0.5), got {altitude!r}")
    c = scipy.optimize.brentq(lambda c: _final_altitude(c) - altitude, 0.0, c_max, xtol=1e-15, rtol=1e-15)
    return c, math.asinh(c) / c
