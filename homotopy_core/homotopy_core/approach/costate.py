"""Initial costate estimate (seed Eq. 16-17).

The discretised necessary conditions are affine in the costates Lambda = (lam1_k,
lam2_k, lam3, lam4) for given states X: ``f = P(X) Lambda + q(X)`` (Eq. 16), with P the
Lambda columns of the Jacobian and q = f(X, 0). P has more rows than columns, so no
Lambda makes f vanish for arbitrary X; we take the least-squares Lambda

    Lambda_hat = argmin || P Lambda + q ||_2 = -(P^T P)^-1 P^T q.

(The seed prints the minimum-norm formula -P^T (P P^T)^-1 q, which applies to the
transposed shape; with P tall, the least-squares form is the one that exists.) P^T P is
banded apart from the two constant-costate columns, so the normal equations are formed
and solved in O(N) by :func:`homotopy_core.approach._kernels.estimate_costates`. The
sparse Jacobian form above is kept as the reference the tests compare against.
"""

from __future__ import annotations

import numpy as np

from ..result import SingularSystemError
from . import _kernels
from .layout import LAM1, LAM2, N_GLOBAL, NODE_VARS
from .problem import ApproachProblem


def costate_columns(nodes: int) -> np.ndarray:
    """Indices in z of Lambda: lam1_k, lam2_k at every node, then lam3, lam4."""
    node = NODE_VARS * np.arange(nodes + 1)[:, None] + np.array([LAM1, LAM2])
    glob = NODE_VARS * (nodes + 1) + np.arange(N_GLOBAL)
    return np.concatenate((node.ravel(), glob))


def estimate_costates(z: np.ndarray, problem: ApproachProblem) -> np.ndarray:
    """Return a copy of z whose costates are the least-squares estimate for its states.

    Parameters
    ----------
    z : ndarray, shape (6 (N + 1) + 2,)
        Only the states kappa and psi are read (x, y enter no costate row).
    problem : ApproachProblem

    Returns
    -------
    ndarray, shape (6 (N + 1) + 2,)

    Raises
    ------
    SingularSystemError
        If the normal equations are singular (not expected: P has full column rank).
    """
    z = np.array(z, dtype=float)
    if _kernels.estimate_costates(z, problem.rf / problem.nodes) != _kernels.SOLVED:
        raise SingularSystemError("singular normal equations of the costate estimate")
    return z
