"""Layout of the discretised approach unknowns z and equations f (see discretisation).

z, shape (6 (N + 1) + 2,), node-major: (kappa, psi, x, y, lam1, lam2) at each node,
then the constant costates (lam3, lam4). f, shape (6 N + 8,): 4 initial boundary
conditions, 6 trapezoidal equations per interval (same variable order), 4 final ones.
"""

from __future__ import annotations

import numpy as np

KAPPA, PSI, X, Y, LAM1, LAM2 = range(6)
NODE_VARS = 6
"""Unknowns per node: kappa, psi, x, y, lam1, lam2."""
N_GLOBAL = 2
"""Global unknowns: the constant costates lam3, lam4."""
N_BC = 4
"""Boundary conditions at each end: kappa, psi, x, y."""


def n_unknowns(nodes: int) -> int:
    """Length of z for N = ``nodes`` intervals."""
    return NODE_VARS * (nodes + 1) + N_GLOBAL


def n_equations(nodes: int) -> int:
    """Length of f for N = ``nodes`` intervals (equal to :func:`n_unknowns`)."""
    return 2 * N_BC + NODE_VARS * nodes


def split(z: np.ndarray, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Views of z as node values, shape (N + 1, 6), and costates (lam3, lam4), shape (2,)."""
    return z[:-N_GLOBAL].reshape(nodes + 1, NODE_VARS), z[-N_GLOBAL:]
