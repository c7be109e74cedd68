"""Compiled (numba) kernels of the approach solve: residual, costate estimate, continuation.

The whole bounded-cost homotopy (seed Eq. 15: RK4 over alpha, then Newton until the
tolerance) runs in one compiled call, :func:`homotopy`, so no Python runs between its at most
4 * steps + newton_steps linear solves (:func:`homotopy_core.approach._linear.linear_solve`; with a
bank barrier, 4 * step_budget + newton_steps). Compilation happens once per
machine (``cache=True``); :func:`homotopy_core.warm_up` triggers it before the first real
solve. The kernels release the GIL (``nogil=True``), so a planning thread does not hold up
the other threads of a ROS node.
"""

from __future__ import annotations

import numba
import numpy as np

from ._band import band_lu, band_lu_solve, band_rows
from ._limits import barrier, fill_coefficients, saturated
from ._linear import SINGULAR_BAND, SINGULAR_SCHUR, SOLVED, linear_solve, solve_2x2, workspace
from .layout import KAPPA, LAM1, LAM2, N_BC, N_GLOBAL, NODE_VARS, PSI, X, Y

NON_FINITE = 3
"""Return code of :func:`homotopy` for a non-finite iterate (the others: _linear's codes)."""
STEP_BUDGET = 4
"""Return code of :func:`homotopy`: the step control used its budget of RK4 steps before alpha = 1."""
COSTATE_BAND = 3
"""Lower and upper bandwidth of the normal equations of the costate estimate."""
NEWTON_HALVINGS = 12
"""Halvings of a Newton step that would leave the barrier's domain before giving up (t >= 2**-12)."""
STEPS, NEWTON, BUDGET = 0, 1, 2
"""Positions in ``ctl`` (int array): RK4 steps over alpha, Newton budget, RK4 step budget."""


@numba.njit(cache=True, nogil=True)
def residual(z, bc, h, con, f) -> None:
    """f(z) of :func:`homotopy_core.reference.discretisation.residual`, compiled, into ``f``.

    ``bc`` = (kappa0, psi0, x0, y0), shape (4,); ``con`` the limits (homotopy_core.approach._limits);
    z shape (6 (N + 1) + 2,), f (6 N + 8,). NaN rows where a curvature leaves the barrier.
    """
    n = (z.shape[0] - N_GLOBAL) // NODE_VARS - 1
    lam3, lam4 = z[-2], z[-1]
    hh = 0.5 * h
    rate = np.empty((2, NODE_VARS))
    _rates(z, 0, lam3, lam4, con, rate[0])
    for v in range(N_BC):
        f[v] = z[v] - bc[v]
    for k in range(n):
        _rates(z, k + 1, lam3, lam4, con, rate[(k + 1) % 2])
        o, o1, r = NODE_VARS * k, NODE_VARS * (k + 1), N_BC + NODE_VARS * k
        for v in range(NODE_VARS):
            f[r + v] = z[o1 + v] - z[o + v] - hh * (rate[0, v] + rate[1, v])
    for v in range(N_BC):
        f[N_BC + NODE_VARS * n + v] = z[NODE_VARS * n + v]


@numba.njit(cache=True, nogil=True)
def _rates(z, j, lam3, lam4, con, out) -> None:
    """Right-hand sides of the six node ODEs at node j (discretisation's docstring, with the limits)."""
    o = NODE_VARS * j
    s, c = np.sin(z[o + PSI]), np.cos(z[o + PSI])
    out[KAPPA] = saturated(z[o + LAM1], con)[0]
    out[PSI] = z[o + KAPPA]
    out[X] = c
    out[Y] = s
    out[LAM1] = -z[o + LAM2] - barrier(z[o + KAPPA], con)[0]
    out[LAM2] = lam3 * s - lam4 * c


@numba.njit(cache=True, nogil=True)
def straight_line(kappa0, psi0, x0, y0, bump, nodes) -> np.ndarray:
    """z of the seed's straight line: states linear from their initial values to 0, costates 0.

    The heading also gets ``bump sin(pi s)``, s = 1 - r / rF (see approach.HEADING_BUMP).
    Returns shape (6 (N + 1) + 2,).
    """
    z = np.zeros(NODE_VARS * (nodes + 1) + N_GLOBAL)
    for j in range(nodes + 1):
        s = 1.0 - j / nodes
        o = NODE_VARS * j
        z[o + KAPPA] = kappa0 * s
        z[o + PSI] = psi0 * s + bump * np.sin(np.pi * s)
        z[o + X] = x0 * s
        z[o + Y] = y0 * s
    return z


@numba.njit(cache=True, nogil=True)
def estimate_costates(z, h) -> int:
    """Overwrite z's costates with the least-squares estimate for its kappa and psi (Eq. 17).

    Returns SOLVED, SINGULAR_BAND or SINGULAR_SCHUR (z is left unchanged on failure).
    """
    nodes = (z.shape[0] - N_GLOBAL) // NODE_VARS - 1
    psi = np.empty(nodes + 1)
    kappa = np.empty(nodes + 1)
    for j in range(nodes + 1):
        psi[j] = z[NODE_VARS * j + PSI]
        kappa[j] = z[NODE_VARS * j + KAPPA]
    m = 2 * (nodes + 1)
    lam = np.empty(m + N_GLOBAL)
    ab, rhs, piv = np.empty((m, band_rows(COSTATE_BAND, COSTATE_BAND))), np.empty((m, 3)), np.empty(m, dtype=np.int64)
    code = costate_least_squares(psi, kappa, h, ab, rhs, piv, lam)
    if code != SOLVED:
        return code
    for j in range(nodes + 1):
        z[NODE_VARS * j + LAM1] = lam[2 * j]
        z[NODE_VARS * j + LAM2] = lam[2 * j + 1]
    z[-2] = lam[m]
    z[-1] = lam[m + 1]
    return SOLVED


@numba.njit(cache=True, nogil=True)
def costate_least_squares(psi, kappa, h, ab, rhs, piv, out) -> int:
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
        SOLVED, SINGULAR_BAND or SINGULAR_SCHUR (see :mod:`homotopy_core.approach._linear`).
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
                    ab[base + j, 2 * COSTATE_BAND + i - j] += v
                elif i < 4:
                    m_ag[base + i, j - 4] += v
                elif j >= 4:
                    m_gg[i - 4, j - 4] += v
            if i < 4:
                rhs[base + i, 0] -= g[0, i] * q
            else:
                r_g[i - 4] -= g[0, i] * q
    rhs[:, 1:] = m_ag
    if band_lu(ab, COSTATE_BAND, COSTATE_BAND, piv) != 0:
        return SINGULAR_BAND
    band_lu_solve(ab, COSTATE_BAND, COSTATE_BAND, piv, rhs)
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
    ok, g0, g1 = solve_2x2(s00, s01, s10, s11, t0, t1)
    if not ok:
        return SINGULAR_SCHUR
    for i in range(m):
        out[i] = rhs[i, 0] - rhs[i, 1] * g0 - rhs[i, 2] * g1
    out[m] = g0
    out[m + 1] = g1
    return SOLVED


@numba.njit(cache=True, nogil=True)
def homotopy(z, bc, h, con, ctl, tol, history) -> tuple:
    """The seed's Eq. 15 by RK4, dz/dalpha = J(z)^-1 (-f(z0)), then Newton until ``tol``, in place.

    The same scheme as :func:`homotopy_core.direct.method.rk4_step`, specialised to the approach
    Jacobian. Without limits J depends on z only through psi, lam3 and lam4, so the RK4 stage
    points are formed for those alone; with limits also kappa and lam1 (the nodes'
    coefficients). Without a bank barrier the RK4 steps are the seed's fixed ones. With one a
    step that would leave ``|kappa| < K`` (or give a non-finite value) is taken again at half
    the length, and the next tries double again up to 1 / steps, within ``ctl[BUDGET]`` steps in
    all; a Newton step that would leave it is shortened by halves (no extra linear solve).

    Parameters
    ----------
    z : ndarray, shape (6 (N + 1) + 2,)
        Initial iterate z0; overwritten with the result.
    bc : ndarray, shape (4,)
        Initial boundary values (kappa0, psi0, x0, y0).
    h : float
    con : ndarray, shape (4,)
        The limits (homotopy_core.approach._limits).
    ctl : ndarray of int, shape (3,)
        RK4 steps (0: Newton only), Newton budget, RK4 step budget (used with a barrier).
    tol : float
        Newton stops once max |f| <= tol.
    history : ndarray, shape (rows, 2, N + 1)
        Receives the path (x, y) after every accepted step (row 0: z0) when it has rows.

    Returns
    -------
    (code, solves, fallbacks, f, alpha) : (int, int, int, ndarray, float)
        code SOLVED, SINGULAR_BAND, SINGULAR_SCHUR, NON_FINITE or STEP_BUDGET; linear solves
        done; of them, solves that took the pivoted LU path; f at the returned z (also after
        a failure), shape (6 N + 8,); the alpha reached.
    """
    nodes = (z.shape[0] - N_GLOBAL) // NODE_VARS - 1
    work = workspace(nodes)
    f = np.empty(N_BC * 2 + NODE_VARS * nodes)
    counts = np.zeros(2, dtype=np.int64)  # solves, fallbacks
    code, alpha = SOLVED, 1.0
    if ctl[STEPS] > 0:
        code, alpha = _continuation(z, bc, h, con, ctl, work, history, f, counts)
    scratch = _scratch(nodes)
    for _ in range(ctl[NEWTON] if code == SOLVED else 0):
        residual(z, bc, h, con, f)
        if _max_abs(f) <= tol:
            break
        code = _newton_step(z, f, h, con, work, scratch, counts)
        if code != SOLVED:
            break
    residual(z, bc, h, con, f)
    return code, counts[0], counts[1], f, alpha


@numba.njit(cache=True, nogil=True)
def homotopy_unpacked(z, bc, rf, con, ctl, tol, history) -> tuple:
    """:func:`homotopy` then :func:`unpack` in one call: (code, solves, fallbacks, alpha, unpacked)."""
    nodes = (z.shape[0] - N_GLOBAL) // NODE_VARS - 1
    code, solves, fallbacks, f, alpha = homotopy(z, bc, rf / nodes, con, ctl, tol, history)
    return code, solves, fallbacks, alpha, unpack(z, f, rf, con)


@numba.njit(cache=True, nogil=True)
def solve_from_line(bc, bump, rf, nodes, con, ctl, tol, history) -> tuple:
    """A cold start in one call: :func:`straight_line`, :func:`estimate_costates`, :func:`homotopy_unpacked`.

    One compiled call instead of three steps with Python between them: a solve that runs
    after other work (its caches cold) pays the dispatch and the interpreter once.

    Returns
    -------
    (guess_code, code, solves, fallbacks, alpha, unpacked, z)
        guess_code is SOLVED, the costate estimate's SINGULAR_BAND or SINGULAR_SCHUR, or
        NON_FINITE for a non-finite guess; unless it is SOLVED nothing was iterated
        (code = guess_code, no solves, unpacked of the guess with f = nan). The rest as
        :func:`homotopy_unpacked`; z the final iterate.
    """
    z = straight_line(bc[0], bc[1], bc[2], bc[3], bump, nodes)
    guess_code = estimate_costates(z, rf / nodes)
    if guess_code == SOLVED and not np.isfinite(z).all():
        guess_code = NON_FINITE
    if guess_code != SOLVED:
        f = np.full(N_BC * 2 + NODE_VARS * nodes, np.nan)
        return guess_code, guess_code, 0, 0, 0.0, unpack(z, f, rf, con), z
    code, solves, fallbacks, alpha, unpacked = homotopy_unpacked(z, bc, rf, con, ctl, tol, history)
    return guess_code, code, solves, fallbacks, alpha, unpacked, z


@numba.njit(cache=True, nogil=True)
def unpack(z, f, rf, con) -> tuple:
    """Result arrays of an iterate: (r, kappa, psi, x, y, u, lam, bc_error, cost, |f|_max).

    Node arrays have shape (N + 1,), lam (N + 1, 4) (lam3, lam4 repeated), bc_error (8,)
    (f's boundary rows); u is the (saturated) input, cost the trapezoid of u**2 / 2 (the
    objective, without the barrier); |f|_max is inf if f is not finite.
    """
    nodes = (z.shape[0] - N_GLOBAL) // NODE_VARS - 1
    h = rf / nodes
    r, kappa, psi = np.empty(nodes + 1), np.empty(nodes + 1), np.empty(nodes + 1)
    x, y, u = np.empty(nodes + 1), np.empty(nodes + 1), np.empty(nodes + 1)
    lam = np.empty((nodes + 1, 4))
    cost = 0.0
    for j in range(nodes + 1):
        o = NODE_VARS * j
        r[j] = rf if j == nodes else j * h
        kappa[j], psi[j], x[j], y[j] = z[o + KAPPA], z[o + PSI], z[o + X], z[o + Y]
        u[j] = saturated(z[o + LAM1], con)[0]
        lam[j, 0], lam[j, 1], lam[j, 2], lam[j, 3] = z[o + LAM1], z[o + LAM2], z[-2], z[-1]
        cost += (0.5 * h if j == 0 or j == nodes else h) * 0.5 * u[j] * u[j]
    bc_error = np.concatenate((f[:N_BC], f[-N_BC:]))
    return r, kappa, psi, x, y, u, lam, bc_error, cost, _max_abs(f)


@numba.njit(cache=True, nogil=True)
def _max_abs(f) -> float:
    """max |f|, inf if any entry is not finite."""
    m = 0.0
    for v in f:
        if not np.isfinite(v):
            return np.inf
        m = max(m, abs(v))
    return m


@numba.njit(cache=True, nogil=True)
def _scratch(nodes: int) -> tuple:
    """Work vectors of the stage points (psi, kappa, lam1 at the nodes) and a zero step."""
    n_unk = NODE_VARS * (nodes + 1) + N_GLOBAL
    return np.empty(nodes + 1), np.empty(nodes + 1), np.empty(nodes + 1), np.zeros(n_unk)


@numba.njit(cache=True, nogil=True)
def _limited(con) -> bool:
    """Whether the limits are inside the conditions (a barrier or a saturation)."""
    return con[0] < np.inf or con[2] < np.inf


@numba.njit(cache=True, nogil=True)
def _solve_at(z, step, c, con, b, h, work, scratch, out, counts) -> int:
    """Solve J(z + c step) out = b (one counted linear solve); J needs psi, lam3, lam4 and, with
    limits, the nodes' coefficients from kappa and lam1 of that point."""
    n_unk = z.shape[0]
    psi, kappa, lam1, _ = scratch
    for j in range(psi.shape[0]):
        psi[j] = z[NODE_VARS * j + PSI] + c * step[NODE_VARS * j + PSI]
    if _limited(con):
        for j in range(psi.shape[0]):
            kappa[j] = z[NODE_VARS * j + KAPPA] + c * step[NODE_VARS * j + KAPPA]
            lam1[j] = z[NODE_VARS * j + LAM1] + c * step[NODE_VARS * j + LAM1]
        fill_coefficients(kappa, lam1, con, work[5])
    lam3 = z[n_unk - 2] + c * step[n_unk - 2]
    lam4 = z[n_unk - 1] + c * step[n_unk - 1]
    code, fell_back = linear_solve(psi, lam3, lam4, b, h, work, out)
    counts[0] += 1
    counts[1] += fell_back
    return code


@numba.njit(cache=True, nogil=True)
def _in_domain(z, step, c, con) -> bool:
    """Whether z + c step is finite and (with a bank barrier) has every |kappa| < K."""
    test = 0.0  # v - v is 0 for a finite v, nan otherwise (branch-free)
    for j in range(z.shape[0]):
        v = z[j] + c * step[j]
        test += v - v
    if test != 0.0:
        return False
    k = con[0]
    if k < np.inf:
        for j in range((z.shape[0] - N_GLOBAL) // NODE_VARS):
            if not abs(z[NODE_VARS * j + KAPPA] + c * step[NODE_VARS * j + KAPPA]) < k:
                return False
    return True


@numba.njit(cache=True, nogil=True)
def _rk4_step(z, minus_f0, dalpha, con, h, work, scratch, k, out, counts) -> int:
    """One RK4 step of dz/dalpha = J(z)^-1 (-f0) into ``out``; NON_FINITE if the result (or, with a
    bank barrier, a stage point) is not finite or leaves the barrier's domain, else the linear solves' code."""
    zero = scratch[3]
    barrier_inside = con[0] < np.inf
    weights = (0.0, 0.5, 0.5, 1.0)
    for stage in range(4):
        c = weights[stage] * dalpha
        prev = k[stage - 1] if stage > 0 else zero
        if barrier_inside and stage > 0 and not _in_domain(z, prev, c, con):
            return NON_FINITE
        code = _solve_at(z, prev, c, con, minus_f0, h, work, scratch, k[stage], counts)
        if code != SOLVED:
            return code
    nan_test = 0.0  # v - v is 0 for a finite v, nan otherwise (branch-free)
    for j in range(z.shape[0]):
        out[j] = z[j] + dalpha / 6.0 * (k[0, j] + 2.0 * (k[1, j] + k[2, j]) + k[3, j])
        nan_test += out[j] - out[j]
    if nan_test != 0.0:
        return NON_FINITE
    return SOLVED if not barrier_inside or _in_domain(out, zero, 0.0, con) else NON_FINITE


@numba.njit(cache=True, nogil=True)
def _continuation(z, bc, h, con, ctl, work, history, f, counts) -> tuple:
    """The RK4 part of :func:`homotopy` (f is scratch for -f(z0)); (code, alpha reached)."""
    n_unk = z.shape[0]
    nodes = (n_unk - N_GLOBAL) // NODE_VARS - 1
    residual(z, bc, h, con, f)
    for j in range(f.shape[0]):
        f[j] = -f[j]
    k = np.empty((4, n_unk))
    trial = np.empty(n_unk)
    scratch = _scratch(nodes)
    rows = history.shape[0]
    if rows > 0:
        _store_path(z, nodes, history[0])
    adaptive = con[0] < np.inf
    nominal = 1.0 / ctl[STEPS]
    alpha, dalpha, taken, accepted = 0.0, nominal, 0, 0
    while alpha < 1.0 - 1e-12:
        if taken >= (ctl[BUDGET] if adaptive else ctl[STEPS]):
            return STEP_BUDGET, alpha
        dalpha = min(dalpha, 1.0 - alpha)
        taken += 1
        code = _rk4_step(z, f, dalpha, con, h, work, scratch, k, trial, counts)
        if code == NON_FINITE and adaptive:
            dalpha *= 0.5
            continue
        if code != SOLVED:
            return code, alpha
        z[:] = trial
        alpha += dalpha
        accepted += 1
        dalpha = min(2.0 * dalpha, nominal)
        if accepted < rows:
            _store_path(z, nodes, history[accepted])
    return SOLVED, 1.0


@numba.njit(cache=True, nogil=True)
def _newton_step(z, f, h, con, work, scratch, counts) -> int:
    """z += t J(z)^-1 (-f), f = f(z) given (overwritten); t = 1, halved while z would leave the barrier."""
    n_unk = z.shape[0]
    for j in range(f.shape[0]):
        f[j] = -f[j]
    dz = np.empty(n_unk)
    code = _solve_at(z, scratch[3], 0.0, con, f, h, work, scratch, dz, counts)
    if code != SOLVED:
        return code
    t = 1.0
    for _ in range(NEWTON_HALVINGS):
        if _in_domain(z, dz, t, con):
            break
        t *= 0.5
    if not _in_domain(z, dz, t, con):
        return NON_FINITE
    for j in range(n_unk):
        z[j] += t * dz[j]
    return SOLVED


@numba.njit(cache=True, nogil=True)
def _store_path(z, nodes, out) -> None:
    for j in range(nodes + 1):
        out[0, j] = z[NODE_VARS * j + X]
        out[1, j] = z[NODE_VARS * j + Y]
