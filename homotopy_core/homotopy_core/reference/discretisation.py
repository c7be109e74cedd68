"""Necessary conditions of the approach problem discretised into f(z) = 0 (seed 3.1, Eq. 26-27).

Hamiltonian (Eq. 26) ``H = u**2/2 + lam1 u + lam2 kappa + lam3 cos psi + lam4 sin psi``;
optimality (Eq. 27) ``u = -lam1``; costates (Eq. 11)::

    d lam1/dr = -lam2,   d lam2/dr = lam3 sin psi - lam4 cos psi,   d lam3/dr = d lam4/dr = 0.

With the limits inside (:mod:`homotopy_core.approach.limits`, the array ``con`` of
:mod:`homotopy_core.approach._limits`), ``u`` is the saturated input U(lam1) and the bank barrier adds
``-mu B'(kappa)`` to d lam1/dr; the Jacobian gains dU/dlam1 (for the -1) and -mu B''(kappa)
entries, on the same pattern plus one entry per node.

The two-point BVP in the eight variables is discretised with the trapezoidal rule on N
equal intervals (h = rF / N). lam3 and lam4 are constant, so they enter as two scalars
instead of 2 (N + 1) node values tied by ``lam_{k+1} - lam_k = 0``: an exact reduction of
the seed's discretisation.

Unknowns z, shape (6 (N + 1) + 2,), node-major::

    z = [kappa_0, psi_0, x_0, y_0, lam1_0, lam2_0,  kappa_1, ...,  lam2_N,  lam3, lam4]

Equations f(z), shape (6 N + 8,): the four initial boundary conditions, then for each
interval k the trapezoidal equations of (kappa, psi, x, y, lam1, lam2), then the four
final boundary conditions. The Jacobian is banded with a border of two columns::

        z_0     z_1     z_2    ...   z_N   lam3 lam4
      [ B0                                          ]  <- kappa_0, psi_0, x_0, y_0
      [ D_0     E_0                          b  b   ]  <- interval 0
      [         D_1     E_1                  b  b   ]  <- interval 1
      [                 ...     ...          .  .   ]
      [                       D_N-1   E_N-1  b  b   ]  <- interval N-1
      [                               BN            ]  <- kappa_N, psi_N, x_N, y_N

Fast linear solves (:class:`StructuredSolver`) exploit more structure than the band:
x and y appear only in their own quadrature equations and in the boundary conditions,
so they are eliminated into two rows on psi (``sum_j w_j sin psi_j dpsi_j`` etc., w the
trapezoidal weights) and recovered afterwards by a cumulative sum. What remains is a
banded system of 4 (N + 1) unknowns (kappa, psi, lam1, lam2) with lower and upper
bandwidth 3, bordered by the two constant costates and the two quadrature rows. It is
solved by two-sided shooting (a sweep from each end, a 6 x 6 system in the middle); when
shooting would lose accuracy, by a Riccati sweep, and when that refuses, by the pivoted
banded LU: :mod:`homotopy_core.approach._linear`.

:func:`residual` and :func:`jacobian` here are the readable numpy references; the solve
itself runs the compiled residual of :mod:`homotopy_core.approach._kernels`, which the tests
compare with this one.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..approach import _linear
from ..approach._limits import EXPONENT, K_MAX, MU, S_MAX, fill_coefficients, unconstrained
from ..approach.layout import KAPPA, LAM1, LAM2, N_BC, NODE_VARS, PSI, X, Y, n_equations, n_unknowns, split
from ..approach.problem import ApproachProblem
from ..result import SingularSystemError


def trapezoid_weights(nodes: int, h: float) -> np.ndarray:
    """Weights of the composite trapezoidal rule, shape (N + 1,)."""
    w = np.full(nodes + 1, h)
    w[[0, -1]] = 0.5 * h
    return w


def saturated_input(lam1: np.ndarray, con: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(U(lam1), dU/dlam1) of the input with the roll-rate saturation (numpy reference)."""
    s, m = con[S_MAX], con[EXPONENT]
    if not s < np.inf:
        return -lam1, np.full_like(lam1, -1.0)
    q = (lam1 / s) ** m
    return -lam1 * (1.0 + q) ** (-1.0 / m), -((1.0 + q) ** (-1.0 / m - 1.0))


def barrier_terms(kappa: np.ndarray, con: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mu B'(kappa), mu B''(kappa)) of the bank barrier (numpy reference; NaN outside |kappa| < K)."""
    k, mu = con[K_MAX], con[MU]
    if not k < np.inf:
        return np.zeros_like(kappa), np.zeros_like(kappa)
    gap = np.where(np.abs(kappa) < k, k * k - kappa * kappa, np.nan)
    return mu * 2.0 * kappa / gap, mu * 2.0 * (k * k + kappa * kappa) / gap**2


def residual(z: np.ndarray, problem: ApproachProblem, con: np.ndarray | None = None) -> np.ndarray:
    """Discretised necessary conditions f(z).

    Parameters
    ----------
    z : ndarray, shape (6 (N + 1) + 2,)
    problem : ApproachProblem
    con : ndarray, shape (4,), optional
        The limits inside (homotopy_core.approach._limits); default none.

    Returns
    -------
    ndarray, shape (6 N + 8,)
    """
    con = unconstrained() if con is None else con
    n = problem.nodes
    h = problem.rf / n
    zn, (lam3, lam4) = split(z, n)
    kappa, psi, lam1, lam2 = zn[:, KAPPA], zn[:, PSI], zn[:, LAM1], zn[:, LAM2]
    cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    rate = np.empty((n + 1, NODE_VARS))  # right-hand sides of the 6 node ODEs
    rate[:, KAPPA] = saturated_input(lam1, con)[0]
    rate[:, PSI] = kappa
    rate[:, X] = cos_psi
    rate[:, Y] = sin_psi
    rate[:, LAM1] = -lam2 - barrier_terms(kappa, con)[0]
    rate[:, LAM2] = lam3 * sin_psi - lam4 * cos_psi
    intervals = np.diff(zn, axis=0) - 0.5 * h * (rate[:-1] + rate[1:])
    start = zn[0, :N_BC] - (problem.kappa0, problem.psi0, problem.x0, problem.y0)
    return np.concatenate((start, intervals.ravel(), zn[-1, :N_BC]))


def jacobian(z: np.ndarray, problem: ApproachProblem, con: np.ndarray | None = None) -> sp.csr_array:
    """Sparse Jacobian df/dz, shape (6 N + 8, 6 (N + 1) + 2), assembled from COO triplets.

    The reference the compiled kernels are tested against: checked against finite
    differences of :func:`residual`, it checks the structured solver and the costate
    estimate (its lam columns are P of seed Eq. 16). The solver itself never assembles it.
    ``con`` as in :func:`residual`.
    """
    con = unconstrained() if con is None else con
    n = problem.nodes
    h = problem.rf / n
    zn, (lam3, lam4) = split(z, n)
    psi = zn[:, PSI]
    cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    # d(rate_row)/d(var) at a node, as (row var, column var, values over nodes).
    local = [
        (KAPPA, LAM1, saturated_input(zn[:, LAM1], con)[1]),
        (PSI, KAPPA, np.ones(n + 1)),
        (X, PSI, -sin_psi),
        (Y, PSI, cos_psi),
        (LAM1, LAM2, np.full(n + 1, -1.0)),
        (LAM1, KAPPA, -barrier_terms(zn[:, KAPPA], con)[1]),
        (LAM2, PSI, lam3 * cos_psi + lam4 * sin_psi),
    ]
    rows, cols, vals = [], [], []
    k = np.arange(n)
    row0 = N_BC + NODE_VARS * k
    for var in range(NODE_VARS):  # the difference terms z_{k+1} - z_k
        rows += [row0 + var, row0 + var]
        cols += [NODE_VARS * (k + 1) + var, NODE_VARS * k + var]
        vals += [np.ones(n), -np.ones(n)]
    for row_var, col_var, d in local:  # the -h/2 (rate_k + rate_{k+1}) terms
        for shift in (0, 1):
            rows.append(row0 + row_var)
            cols.append(NODE_VARS * (k + shift) + col_var)
            vals.append(-0.5 * h * d[k + shift])
    glob = NODE_VARS * (n + 1)
    rows += [row0 + LAM2, row0 + LAM2]
    cols += [np.full(n, glob), np.full(n, glob + 1)]
    vals += [-0.5 * h * (sin_psi[:-1] + sin_psi[1:]), 0.5 * h * (cos_psi[:-1] + cos_psi[1:])]
    bc = np.arange(N_BC)
    end_row = N_BC + NODE_VARS * n
    rows += [bc, end_row + bc]
    cols += [bc, NODE_VARS * n + bc]
    vals += [np.ones(N_BC), np.ones(N_BC)]
    shape = (n_equations(n), n_unknowns(n))
    coo = sp.coo_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape)
    return coo.tocsr()


class StructuredSolver:
    """Solves ``J(z) dz = b`` for the approach Jacobian in O(N), one system at a time.

    Owns the work arrays (no allocation per solve). Each solve is one call of
    :func:`homotopy_core.approach._linear.linear_solve`: two-sided shooting, or the pivoted banded
    LU when shooting would lose accuracy. See the module docstring for the elimination.
    """

    def __init__(self, nodes: int, rf: float, con: np.ndarray | None = None) -> None:
        self.nodes = nodes
        self.h = rf / nodes
        self.con = unconstrained() if con is None else con
        self._work = _linear.workspace(nodes)

    def solve(self, z: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Solve J(z) dz = b.

        Parameters
        ----------
        z : ndarray, shape (6 (N + 1) + 2,)
            Point at which the Jacobian is taken.
        b : ndarray, shape (6 N + 8,)

        Returns
        -------
        ndarray, shape (6 (N + 1) + 2,)

        Raises
        ------
        SingularSystemError
            If J(z) is singular (decided by the pivoted LU).
        """
        zn, lam = split(z, self.nodes)
        out = np.empty(n_unknowns(self.nodes))
        fill_coefficients(np.ascontiguousarray(zn[:, KAPPA]), np.ascontiguousarray(zn[:, LAM1]), self.con,
                          self._work[5])
        code, _ = _linear.linear_solve(
            np.ascontiguousarray(zn[:, PSI]),
            lam[0],
            lam[1],
            np.ascontiguousarray(b, dtype=float),
            self.h,
            self._work,
            out,
        )
        if code == _linear.SINGULAR_BAND:
            raise SingularSystemError("singular banded system")
        if code == _linear.SINGULAR_SCHUR:
            raise SingularSystemError("singular Schur complement of the constant costates")
        return out
