"""Compiled (numba) kernels of the structured linear solve.

Why compiled: one solve of the reduced banded system has ~30 k flops, but LAPACK's
``gbtrs`` spends most of its time in per-row BLAS calls (measured ~35 us per solve with
three right-hand sides at N = 100), and the seed's fixed-cost homotopy needs 82 solves.
These kernels do the fill, the banded LU with partial pivoting, the Schur complement of
the constant costates and the recovery of (x, y) in a single call with no allocation.
Compilation happens once per machine (``cache=True``); :func:`homotopy_core.warm_up`
triggers it before the first real solve. The kernels release the GIL (``nogil=True``),
so a planning thread does not hold up the other threads of a ROS node.

Band storage is LAPACK's, transposed so that each column's band is contiguous:
``A[i, j]`` lives at ``ab[j, kl + ku + i - j]`` (LAPACK: ``ab[kl + ku + i - j, j]``), with
``kl`` extra entries for the fill-in of row interchanges.
"""

from __future__ import annotations

import numba
import numpy as np

from .layout import KAPPA as _KAPPA
from .layout import LAM1 as _LAM1
from .layout import LAM2 as _LAM2
from .layout import N_BC as _N_BC
from .layout import NODE_VARS as _NODE_VARS
from .layout import PSI as _PSI
from .layout import X as _X
from .layout import Y as _Y

BAND = 3
"""Lower and upper bandwidth of the reduced (kappa, psi, lam1, lam2) system."""
LDAB = 3 * BAND + 1
"""Rows of the band storage (kl extra rows for pivoting fill-in)."""
_KV = 2 * BAND  # row of the diagonal in band storage (kl + ku)
SCHUR_RCOND = 1e-13
"""Relative size below which the 2 x 2 Schur complement is treated as singular."""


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


@numba.njit(cache=True, nogil=True)
def _put(ab: np.ndarray, i: int, j: int, v: float) -> None:
    ab[j, _KV + i - j] = v


@numba.njit(cache=True, nogil=True)
def _fill(sin_psi, cos_psi, lam3, lam4, b, h, ab, rhs) -> None:  # noqa: ANN001 (numba signature)
    """Band of the reduced (kappa, psi, lam1, lam2) system and its three right-hand sides."""
    n = sin_psi.shape[0] - 1
    m = 4 * (n + 1)
    ab[:, :] = 0.0
    rhs[:, :] = 0.0
    hh = 0.5 * h
    _put(ab, 0, 0, 1.0)
    _put(ab, 1, 1, 1.0)
    _put(ab, m - 2, m - 4, 1.0)
    _put(ab, m - 1, m - 3, 1.0)
    rhs[0, 0] = b[_KAPPA]
    rhs[1, 0] = b[_PSI]
    end = _N_BC + _NODE_VARS * n
    rhs[m - 2, 0] = b[end + _KAPPA]
    rhs[m - 1, 0] = b[end + _PSI]
    for k in range(n):
        r = 2 + 4 * k
        c = 4 * k
        ck = lam3 * cos_psi[k] + lam4 * sin_psi[k]
        ck1 = lam3 * cos_psi[k + 1] + lam4 * sin_psi[k + 1]
        # psi equation: psi_{k+1} - psi_k - h/2 (kappa_k + kappa_{k+1})
        _put(ab, r, c + 1, -1.0)
        _put(ab, r, c, -hh)
        _put(ab, r, c + 5, 1.0)
        _put(ab, r, c + 4, -hh)
        # kappa equation: kappa_{k+1} - kappa_k + h/2 (lam1_k + lam1_{k+1})
        _put(ab, r + 1, c, -1.0)
        _put(ab, r + 1, c + 2, hh)
        _put(ab, r + 1, c + 4, 1.0)
        _put(ab, r + 1, c + 6, hh)
        # lam2 equation: lam2_{k+1} - lam2_k - h/2 (s_k + s_{k+1}), s = lam3 sin - lam4 cos
        _put(ab, r + 2, c + 3, -1.0)
        _put(ab, r + 2, c + 1, -hh * ck)
        _put(ab, r + 2, c + 7, 1.0)
        _put(ab, r + 2, c + 5, -hh * ck1)
        # lam1 equation: lam1_{k+1} - lam1_k + h/2 (lam2_k + lam2_{k+1})
        _put(ab, r + 3, c + 2, -1.0)
        _put(ab, r + 3, c + 3, hh)
        _put(ab, r + 3, c + 6, 1.0)
        _put(ab, r + 3, c + 7, hh)
        f = _N_BC + _NODE_VARS * k
        rhs[r, 0] = b[f + _PSI]
        rhs[r + 1, 0] = b[f + _KAPPA]
        rhs[r + 2, 0] = b[f + _LAM2]
        rhs[r + 3, 0] = b[f + _LAM1]
        rhs[r + 2, 1] = -hh * (sin_psi[k] + sin_psi[k + 1])
        rhs[r + 2, 2] = hh * (cos_psi[k] + cos_psi[k + 1])


@numba.njit(cache=True, nogil=True)
def structured_solve(psi, lam3, lam4, b, h, ab, rhs, piv, out) -> int:  # noqa: ANN001
    """Solve J(z) dz = b for the approach Jacobian; see discretisation's module docstring.

    Parameters
    ----------
    psi : ndarray, shape (N + 1,)
        Headings of z (the only node values the Jacobian depends on).
    lam3, lam4 : float
        Constant costates of z.
    b : ndarray, shape (6 N + 8,)
    h : float
        Interval length rF / N.
    ab, rhs, piv : ndarray
        Work arrays, shapes (4 (N + 1), 10), (4 (N + 1), 3), (4 (N + 1),).
    out : ndarray, shape (6 (N + 1) + 2,)
        Receives dz.

    Returns
    -------
    int
        0 on success, 1 for a singular band, 2 for a singular Schur complement.
    """
    n = psi.shape[0] - 1
    sin_psi = np.sin(psi)
    cos_psi = np.cos(psi)
    _fill(sin_psi, cos_psi, lam3, lam4, b, h, ab, rhs)
    if band_lu(ab, BAND, BAND, piv) != 0:
        return 1
    band_lu_solve(ab, BAND, BAND, piv, rhs)
    # Quadrature rows (x and y eliminated): C dw = d, C on the psi columns.
    end = _N_BC + _NODE_VARS * n
    dx = b[_X] - b[end + _X]
    dy = b[_Y] - b[end + _Y]
    for k in range(n):
        dx += b[_N_BC + _NODE_VARS * k + _X]
        dy += b[_N_BC + _NODE_VARS * k + _Y]
    cw0 = cw1 = 0.0
    cy00 = cy01 = cy10 = cy11 = 0.0
    for j in range(n + 1):
        w = h if 0 < j < n else 0.5 * h
        s = w * sin_psi[j]
        c = -w * cos_psi[j]
        row = 4 * j + 1
        cw0 += s * rhs[row, 0]
        cw1 += c * rhs[row, 0]
        cy00 += s * rhs[row, 1]
        cy01 += s * rhs[row, 2]
        cy10 += c * rhs[row, 1]
        cy11 += c * rhs[row, 2]
    det = cy00 * cy11 - cy01 * cy10
    scale = max(abs(cy00), abs(cy01), abs(cy10), abs(cy11))
    if not abs(det) > SCHUR_RCOND * scale * scale:
        return 2
    g0 = cw0 - dx
    g1 = cw1 - dy
    dlam3 = (cy11 * g0 - cy01 * g1) / det
    dlam4 = (cy00 * g1 - cy10 * g0) / det
    _assemble(sin_psi, cos_psi, b, h, rhs, dlam3, dlam4, out)
    return 0


@numba.njit(cache=True, nogil=True)
def _assemble(sin_psi, cos_psi, b, h, rhs, dlam3, dlam4, out) -> None:  # noqa: ANN001
    """dz from the reduced solution; dx, dy by the cumulative trapezoidal sums."""
    n = sin_psi.shape[0] - 1
    hh = 0.5 * h
    for j in range(n + 1):
        o = _NODE_VARS * j
        for v, col in ((_KAPPA, 0), (_PSI, 1), (_LAM1, 2), (_LAM2, 3)):
            row = 4 * j + col
            out[o + v] = rhs[row, 0] - rhs[row, 1] * dlam3 - rhs[row, 2] * dlam4
    out[_X] = b[_X]
    out[_Y] = b[_Y]
    for k in range(n):
        o, o1 = _NODE_VARS * k, _NODE_VARS * (k + 1)
        dp0, dp1 = out[o + _PSI], out[o1 + _PSI]
        f = _N_BC + _NODE_VARS * k
        out[o1 + _X] = out[o + _X] + b[f + _X] - hh * (sin_psi[k] * dp0 + sin_psi[k + 1] * dp1)
        out[o1 + _Y] = out[o + _Y] + b[f + _Y] + hh * (cos_psi[k] * dp0 + cos_psi[k + 1] * dp1)
    out[_NODE_VARS * (n + 1)] = dlam3
    out[_NODE_VARS * (n + 1) + 1] = dlam4


@numba.njit(cache=True, nogil=True)
def costate_least_squares(psi, kappa, h, ab, rhs, piv, out) -> int:  # noqa: ANN001
    """Least-squares costates for given states (seed Eq. 16-17), via normal equations.

    Unknowns a = (lam1_0, lam2_0, ..., lam1_N, lam2_N) and g = (lam3, lam4). Per interval
    k the rows of f that hold costates are, with hh = h / 2, S_k = sin psi_k + sin psi_k+1
    and C_k = cos psi_k + cos psi_k+1::

        kappa eq: hh a[2k] + hh a[2k+2] + (kappa_k+1 - kappa_k)
        lam1 eq:  -a[2k] + a[2k+2] + hh a[2k+1] + hh a[2k+3]
        lam2 eq:  -a[2k+1] + a[2k+3] - hh S_k g0 + hh C_k g1

    so P^T P is banded (bandwidth 3 in this order) with a border of two columns: it is
    solved like the Jacobian, by :func:`band_lu` with three right-hand sides and a 2 x 2
    Schur complement.

    Parameters
    ----------
    psi, kappa : ndarray, shape (N + 1,)
    h : float
    ab, rhs, piv : ndarray
        Work arrays, shapes (2 (N + 1), 10), (2 (N + 1), 3), (2 (N + 1),).
    out : ndarray, shape (2 (N + 1) + 2,)
        Receives (a, g).

    Returns
    -------
    int
        0 on success, 1 for a singular band, 2 for a singular Schur complement.
    """
    n = psi.shape[0] - 1
    ab[:, :] = 0.0
    rhs[:, :] = 0.0
    hh = 0.5 * h
    m = 2 * (n + 1)
    m_ag = np.zeros((m, 2))
    m_gg = np.zeros((2, 2))
    r_g = np.zeros(2)
    g = np.zeros((3, 6))
    for k in range(n):
        s_k = np.sin(psi[k]) + np.sin(psi[k + 1])
        c_k = np.cos(psi[k]) + np.cos(psi[k + 1])
        g[0, 0], g[0, 2] = hh, hh
        g[1, 0], g[1, 1], g[1, 2], g[1, 3] = -1.0, hh, 1.0, hh
        g[2, 1], g[2, 3], g[2, 4], g[2, 5] = -1.0, 1.0, -hh * s_k, hh * c_k
        q = kappa[k + 1] - kappa[k]
        base = 2 * k
        for i in range(6):
            for j in range(6):
                v = g[0, i] * g[0, j] + g[1, i] * g[1, j] + g[2, i] * g[2, j]
                if i < 4 and j < 4:
                    ab[base + j, _KV + i - j] += v
                elif i < 4:
                    m_ag[base + i, j - 4] += v
                elif j >= 4:
                    m_gg[i - 4, j - 4] += v
            if i < 4:
                rhs[base + i, 0] -= g[0, i] * q
            else:
                r_g[i - 4] -= g[0, i] * q
    rhs[:, 1:] = m_ag
    if band_lu(ab, BAND, BAND, piv) != 0:
        return 1
    band_lu_solve(ab, BAND, BAND, piv, rhs)
    s00, s01, s10, s11 = m_gg[0, 0], m_gg[0, 1], m_gg[1, 0], m_gg[1, 1]
    t0, t1 = r_g[0], r_g[1]
    for i in range(m):  # Schur complement M_gg - M_ga Y and r_g - M_ga W
        b0, b1 = m_ag[i, 0], m_ag[i, 1]
        s00 -= b0 * rhs[i, 1]
        s01 -= b0 * rhs[i, 2]
        s10 -= b1 * rhs[i, 1]
        s11 -= b1 * rhs[i, 2]
        t0 -= b0 * rhs[i, 0]
        t1 -= b1 * rhs[i, 0]
    det = s00 * s11 - s01 * s10
    scale = max(abs(s00), abs(s01), abs(s10), abs(s11))
    if not abs(det) > SCHUR_RCOND * scale * scale:
        return 2
    g0 = (s11 * t0 - s01 * t1) / det
    g1 = (s00 * t1 - s10 * t0) / det
    for i in range(m):
        out[i] = rhs[i, 0] - rhs[i, 1] * g0 - rhs[i, 2] * g1
    out[m] = g0
    out[m + 1] = g1
    return 0


@numba.njit(cache=True, nogil=True)
def rk4_continuation(z, minus_f0, h, steps, ab, rhs, piv, history) -> tuple:  # noqa: ANN001
    """The seed's Eq. 15 by fixed-step RK4 in one compiled call: dz/dalpha = J(z)^-1 (-f0).

    The same scheme as :func:`homotopy_core.homotopy.rk4_step`, specialised to the
    approach Jacobian so that no Python runs between the 4 * steps linear solves.

    Parameters
    ----------
    z : ndarray, shape (6 (N + 1) + 2,)
        Initial iterate z0; overwritten with the result.
    minus_f0 : ndarray, shape (6 N + 8,)
        -f(z0), the constant right-hand side.
    h : float
    steps : int
    ab, rhs, piv : ndarray
        Work arrays of :func:`structured_solve`.
    history : ndarray, shape (steps + 1, 2, N + 1) or (0, 2, N + 1)
        Receives the path (x, y) at every step when it has rows.

    Returns
    -------
    (code, solves) : (int, int)
        code 0 success, 1 / 2 singular (as structured_solve), 3 non-finite iterate;
        solves = linear solves done.
    """
    n_unk = z.shape[0]
    nodes = (n_unk - 2) // _NODE_VARS - 1
    k = np.empty((4, n_unk))
    zs = np.empty(n_unk)
    psi = np.empty(nodes + 1)
    record = history.shape[0] > 0
    if record:
        _store_path(z, nodes, history[0])
    dalpha = 1.0 / steps
    weights = (0.0, 0.5, 0.5, 1.0)
    for i in range(steps):
        for stage in range(4):
            c = weights[stage] * dalpha
            for j in range(n_unk):
                zs[j] = z[j] + c * k[stage - 1, j] if stage > 0 else z[j]
            for j in range(nodes + 1):
                psi[j] = zs[_NODE_VARS * j + _PSI]
            code = structured_solve(psi, zs[n_unk - 2], zs[n_unk - 1], minus_f0, h, ab, rhs, piv, k[stage])
            if code != 0:
                return code, 4 * i + stage
        finite = True
        for j in range(n_unk):
            z[j] += dalpha / 6.0 * (k[0, j] + 2.0 * (k[1, j] + k[2, j]) + k[3, j])
            finite = finite and np.isfinite(z[j])
        if not finite:
            return 3, 4 * (i + 1)
        if record:
            _store_path(z, nodes, history[i + 1])
    return 0, 4 * steps


@numba.njit(cache=True, nogil=True)
def _store_path(z, nodes, out) -> None:  # noqa: ANN001
    for j in range(nodes + 1):
        out[0, j] = z[_NODE_VARS * j + _X]
        out[1, j] = z[_NODE_VARS * j + _Y]
