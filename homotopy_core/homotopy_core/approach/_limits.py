"""Compiled pieces of the limits inside the necessary conditions (see :mod:`homotopy_core.approach.limits`).

``con`` = (K, mu, S, m), a float array of shape (4,) that every kernel takes:

- the bank limit as a barrier ``mu B(kappa)``, ``B = -ln(1 - (kappa / K)**2)``, in the
  Lagrangian (K = inf: no barrier). It adds ``-mu B'(kappa)`` to d lam1 / dr and keeps every
  iterate with a finite residual inside ``|kappa| < K``;
- the roll-rate limit as a saturation of the input: ``u = -lam1 / (1 + (lam1 / S)**m)**(1/m)``
  (S = inf: ``u = -lam1``, the seed's Eq. 27), so ``|u| < S`` always. It is the input that
  minimises the Hamiltonian with the convex control cost whose derivative is the inverse of
  that map, so the necessary conditions keep their form (only the kappa row changes).
"""

from __future__ import annotations

import numba
import numpy as np

K_MAX, MU, S_MAX, EXPONENT = 0, 1, 2, 3
"""Positions in ``con``."""


@numba.njit(cache=True, nogil=True, inline="always")
def saturated(lam1: float, con: np.ndarray) -> tuple:
    """(u, du/dlam1) of the saturated input."""
    s = con[S_MAX]
    if not s < np.inf:
        return -lam1, -1.0
    q = (lam1 / s) ** con[EXPONENT]
    g = (1.0 + q) ** (-1.0 / con[EXPONENT])
    return -lam1 * g, -g / (1.0 + q)


@numba.njit(cache=True, nogil=True, inline="always")
def barrier(kappa: float, con: np.ndarray) -> tuple:
    """(mu B'(kappa), mu B''(kappa)) of the bank barrier; NaN outside |kappa| < K, zeros without one."""
    k = con[K_MAX]
    if not k < np.inf:
        return 0.0, 0.0
    gap = k * k - kappa * kappa
    if not gap > 0.0:
        return np.nan, np.nan
    mu = con[MU]
    return mu * 2.0 * kappa / gap, mu * 2.0 * (k * k + kappa * kappa) / (gap * gap)


@numba.njit(cache=True, nogil=True)
def fill_coefficients(kappa: np.ndarray, lam1: np.ndarray, con: np.ndarray, coef: np.ndarray) -> None:
    """coef[:, j] = (du/dlam1, -mu B''(kappa)) at every node (see homotopy_core.approach._linear)."""
    for j in range(kappa.shape[0]):
        coef[0, j] = saturated(lam1[j], con)[1]
        coef[1, j] = -barrier(kappa[j], con)[1]


def unconstrained() -> np.ndarray:
    """``con`` of the seed's problem: no barrier, no saturation."""
    return np.array([np.inf, 0.0, np.inf, 8.0])
