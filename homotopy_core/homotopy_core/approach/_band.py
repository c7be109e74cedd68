"""Compiled banded LU with partial pivoting (LAPACK dgbtf2 / dgbtrs), for small bandwidths.

Why not LAPACK: at the sizes of this package (a few hundred unknowns, bandwidth 3) LAPACK's
``gbtrs`` spends most of its time in per-row BLAS calls (measured ~35 us per solve with three
right-hand sides at N = 100). These loops do the same arithmetic without calls or
allocation, release the GIL and are cached per machine.

Band storage is LAPACK's, transposed so that each column's band is contiguous:
``A[i, j]`` lives at ``ab[j, kl + ku + i - j]`` (LAPACK: ``ab[kl + ku + i - j, j]``), with
``kl`` extra entries for the fill-in of row interchanges.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def band_rows(kl: int, ku: int) -> int:
    """Entries per column of the band storage (``2 kl + ku + 1``: kl of them for fill-in)."""
    return 2 * kl + ku + 1


@numba.njit(cache=True, nogil=True)
def put(ab: np.ndarray, kl: int, ku: int, i: int, j: int, v: float) -> None:
    """Store ``A[i, j] = v`` in band storage."""
    ab[j, kl + ku + i - j] = v


@numba.njit(cache=True, nogil=True)
def band_lu(ab: np.ndarray, kl: int, ku: int, piv: np.ndarray) -> int:
    """In-place banded LU with partial pivoting (LAPACK dgbtf2). Returns 0 or 1 + column."""
    n = ab.shape[0]
    kv = kl + ku
    ju = 0
    for j in range(n):
        km = min(kl, n - 1 - j)
        col = ab[j]
        jp = 0
        big = abs(col[kv])
        for r in range(1, km + 1):
            if abs(col[kv + r]) > big:
                big = abs(col[kv + r])
                jp = r
        piv[j] = j + jp
        if big == 0.0 or not np.isfinite(big):
            return j + 1
        ju = max(ju, min(j + ku + jp, n - 1))
        if jp != 0:
            for c in range(j, ju + 1):
                t = ab[c, kv + jp + j - c]
                ab[c, kv + jp + j - c] = ab[c, kv + j - c]
                ab[c, kv + j - c] = t
        inv = 1.0 / col[kv]
        for r in range(1, km + 1):
            col[kv + r] *= inv
        for c in range(j + 1, ju + 1):
            a_jc = ab[c, kv + j - c]
            if a_jc != 0.0:
                for r in range(1, km + 1):
                    ab[c, kv + j + r - c] -= col[kv + r] * a_jc
    return 0


@numba.njit(cache=True, nogil=True)
def band_lu_solve(ab: np.ndarray, kl: int, ku: int, piv: np.ndarray, rhs: np.ndarray) -> None:
    """Solve with the factors of :func:`band_lu` (LAPACK dgbtrs), rhs shape (n, nrhs), in place."""
    n = ab.shape[0]
    kv = kl + ku
    nrhs = rhs.shape[1]
    for j in range(n):
        p = piv[j]
        if p != j:
            for q in range(nrhs):
                t = rhs[p, q]
                rhs[p, q] = rhs[j, q]
                rhs[j, q] = t
        for r in range(1, min(kl, n - 1 - j) + 1):
            lv = ab[j, kv + r]
            for q in range(nrhs):
                rhs[j + r, q] -= lv * rhs[j, q]
    for j in range(n - 1, -1, -1):
        inv = 1.0 / ab[j, kv]
        for q in range(nrhs):
            rhs[j, q] *= inv
        for i in range(max(0, j - kv), j):
            uv = ab[j, kv + i - j]
            for q in range(nrhs):
                rhs[i, q] -= uv * rhs[j, q]
