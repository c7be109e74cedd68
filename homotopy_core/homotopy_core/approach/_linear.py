"""Compiled solve of the approach Jacobian system ``J(z) dz = b`` (see discretisation).

x and y are eliminated first (discretisation's docstring): they leave two quadrature rows
on psi and are recovered afterwards by cumulative sums. What remains are the node values
w_k = (kappa_k, psi_k, lam1_k, lam2_k), k = 0..N, and g = (lam3, lam4). The four
trapezoidal rows of interval k tie neighbouring nodes::

    B_k w_{k+1} = A_k w_k + e_k g + b_k,     A_k = I + h/2 M_k,   B_k = I - h/2 M_{k+1}

with M the linearised right-hand side (kappa' = a lam1, psi' = kappa, lam1' = b kappa - lam2,
lam2' = c psi + (sin psi, -cos psi) g, c = lam3 cos psi + lam4 sin psi). Without limits
a = -1 and b = 0 (u = -lam1); the limits (:mod:`homotopy_core.approach.limits`) make a = du/dlam1 of the
saturated input and b = -B''(kappa) of the bank barrier, per node: the node's
coefficients ``coef[:, k] = (a_k, b_k)``. M is still sparse enough that B_k is inverted in
closed form: about 20 flops and one division by
``1 - (h/2)**2 a b + (h/2)**4 a c`` at node k + 1 (``1 - (h/2)**4 c`` without limits).

**Two-sided shooting** (the fast path). Both ends know (kappa, psi); the unknowns left are
u = (lam1_0, lam2_0, lam1_N, lam2_N, lam3, lam4). A forward sweep carries NC = 5 columns
from node 0 to the middle node m = N // 2 - the particular solution (b, u = 0) and the
responses to a unit lam1_0, lam2_0, lam3, lam4 - and a backward sweep the same from node
N, so that every node value is affine in u::

    k = 0..m:   w_k = W_k [1, lam1_0, lam2_0, lam3, lam4]^T      (W_k: 4 x 5)
    k = m..N:   w_k = V_k [1, lam1_N, lam2_N, lam3, lam4]^T      (V_k: 4 x 5)

The sweeps accumulate the quadrature rows q (2 x 5 per side) as they go, and u solves a
6 x 6 system: the sweeps agree at node m (4 rows), x and y close (2 rows)::

         lam1_0   lam2_0   lam1_N   lam2_N   lam3, lam4
       [ W_m[:, 1:3]       -V_m[:, 1:3]      W_m[:, 3:] - V_m[:, 3:] ]  u = V_m[:, 0] - W_m[:, 0]
       [ qW[:, 1:3]         qV[:, 1:3]       qW[:, 3:] + qV[:, 3:]   ]      d - qW[:, 0] - qV[:, 0]

That is ~5 x 22 flops per node, no pivoting across nodes and no fill-in.

**Riccati sweep** (when shooting is not to be trusted). Shooting amplifies rounding by the
growth of the unit responses over half the path (about exp(|c|**0.25 rF / 2)); measured
against a sparse LU, the relative error stays below 1e-15 x growth + 1e-12
(tests/core/test_discretisation.py). When the growth exceeds SHOOTING_GROWTH_LIMIT, or the
6 x 6 system is singular, the same reduced system is solved by a sweep that carries the
relation between states x = (kappa, psi) and costates p = (lam1, lam2) instead of the
responses themselves. With the interval's transfer w_{k+1} = Phi_k w_k + F_k (Phi = B^-1 A
and F = B^-1 (b, G) for three right-hand sides: b and the lam3, lam4 columns G; 2 x 2 blocks
Phi_xx, Phi_xp, Phi_px, Phi_pp)::

    x_k = S_k p_k + v_k,    S_0 = 0, v_0 = (kappa_0, psi_0)
    M_k = Phi_px S_k + Phi_pp,    t_k = Phi_px v_k + F_p
    S_{k+1} = (Phi_xx S_k + Phi_xp) M_k^-1,    v_{k+1} = Phi_xx v_k + F_x - S_{k+1} t_k

then p_N from x_N = S_N p_N + v_N, and back: p_k = M_k^-1 (p_{k+1} - t_k), x_k = S_k p_k +
v_k. S follows the subspace the forward dynamics draw everything into, so nothing grows
with the path's length (the sweep is a block LU of the nodes in order, without pivoting):
relative error <= 2e-10 against a sparse LU with costates up to 1e6, where shooting is
rejected (tests). The 2 x 2 pivots M_k and S_N must stay above RICCATI_RCOND of their
size. The lam3, lam4 part and the quadrature rows are then those of the LU below. About
2x a shooting solve: the transfer carries 7 columns instead of 5, over the whole path.

**Fallback.** When the Riccati sweep also refuses (a pivot too small, or a value not
finite), the system is solved by the pivoted banded LU of the reduced unknowns (bandwidth
5 + 3, three right-hand sides, a 2 x 2 Schur complement for lam3, lam4), which also decides
whether J is singular. The bank barrier near its bound is what sends solves past shooting;
the Riccati sweep takes them (the planner over bench/constrained.py's 2,000 states: 0 of its
181,376 solves reached the LU, 2,109 before the sweep, with the same solves and outcomes).
The cost stays bounded before solving: a solve tries shooting, the sweep (~2x shooting) and
the LU (~7x) in turn, stopping at the first that accepts (once shooting refused a system of a
run, the sweep goes first), so the worst case is the bound x (shooting + sweep + LU).
"""

from __future__ import annotations

import numba
import numpy as np

from ._band import band_lu, band_lu_solve, band_rows, put
from .layout import KAPPA, LAM1, LAM2, N_BC, NODE_VARS, PSI, X, Y

NC = 5
"""Columns carried by a sweep: particular solution, unit lam1, lam2 at its end, unit lam3, lam4."""
SHOOTING_GROWTH_LIMIT = 1e10
"""Largest growth of a unit response for which the shooting answer is kept (relative error
<= ~1e-5: the answer is a Newton or RK4 direction, and every residual is evaluated exactly, so
it costs convergence speed at most; measured with the limits inside, before the Riccati sweep,
1e6 sent 43 % of the barrier's solves to the LU, 1e10 24 %, at the same coverage)."""
PIVOT_RCOND = 1e-13
"""Pivot size (of the equilibrated 6 x 6 system) below which shooting gives way to the LU."""
LOWER, UPPER = 5, 3
"""Lower and upper bandwidth of the reduced (kappa, psi, lam1, lam2) system of the LU path
(the bank barrier's d lam1 / d kappa_k entry is the one 5 below the diagonal)."""
RICCATI_RCOND = 1e-10
"""Relative size of a 2 x 2 pivot of the Riccati sweep below which it gives way to the LU."""
SCHUR_RCOND = 1e-13
"""Relative size below which the LU path's 2 x 2 Schur complement is singular."""
SOLVED, SINGULAR_BAND, SINGULAR_SCHUR = 0, 1, 2
"""Return codes of :func:`linear_solve`."""
_REDUCED = (KAPPA, PSI, LAM1, LAM2)
"""Position in z's node block of the reduced unknowns, in w's order."""


@numba.njit(cache=True, nogil=True)
def workspace(nodes: int) -> tuple:
    """Work arrays of :func:`linear_solve` for N = ``nodes`` (allocated once per solve run).

    Returns ``(sweep, trig, ab, rhs, piv, coef, ric, order)``: the two sweeps' columns, shape
    (2, N - N // 2 + 1, 4, NC); sin and cos of psi, shape (2, N + 1); the LU path's band,
    right-hand sides and pivots, shapes (4 (N + 1), 14), (4 (N + 1), 3), (4 (N + 1),); and
    the nodes' coefficients (a, b) of the module docstring, shape (2, N + 1), set to the
    problem without limits (a = -1, b = 0): a solve with limits overwrites them; the Riccati
    sweep's matrices, shape (N + 1, 2, 10); and ``order[0]``, 1 once a solve of this workspace
    was refused by shooting (:func:`linear_solve` then tries the Riccati sweep first).
    """
    m = 4 * (nodes + 1)
    coef = np.empty((2, nodes + 1))
    coef[0, :] = -1.0
    coef[1, :] = 0.0
    return (
        np.empty((2, nodes - nodes // 2 + 1, 4, NC)),
        np.empty((2, nodes + 1)),
        np.empty((m, band_rows(LOWER, UPPER))),
        np.empty((m, 3)),
        np.empty(m, dtype=np.int64),
        coef,
        np.empty((nodes + 1, 2, 10)),
        np.zeros(1, dtype=np.int64),
    )


@numba.njit(cache=True, nogil=True)
def linear_solve(psi, lam3, lam4, b, h, work, out) -> tuple:
    """Solve J(z) dz = b: shooting; the Riccati sweep when shooting would be inaccurate; the pivoted LU
    when the sweep refuses too. Once shooting refused a system of this ``work``, the sweep is tried
    first (it costs ~2x shooting, a refused shooting ~1x on top), until it refuses one itself.

    Parameters
    ----------
    psi : ndarray, shape (N + 1,)
        Headings of z (with lam3, lam4 and the nodes' coefficients in ``work``, the only
        values J depends on).
    lam3, lam4 : float
        Constant costates of z.
    b : ndarray, shape (6 N + 8,)
    h : float
        Interval length rF / N.
    work : tuple
        From :func:`workspace`; its ``coef`` holds the nodes' (a, b) (module docstring).
    out : ndarray, shape (6 (N + 1) + 2,)
        Receives dz.

    Returns
    -------
    (code, fell_back) : (int, bool)
        SOLVED, SINGULAR_BAND or SINGULAR_SCHUR; whether the LU path was taken (neither sweep).
    """
    sweep, trig, ab, rhs, piv, coef, ric, order = work
    for j in range(psi.shape[0]):
        trig[0, j] = np.sin(psi[j])
        trig[1, j] = np.cos(psi[j])
    if order[0] == 0:
        if shooting_solve(trig[0], trig[1], lam3, lam4, coef, b, h, sweep, out):
            return SOLVED, False
        order[0] = 1  # neighbouring iterates have much the same growth: the sweep first from now on
        if riccati_solve(trig[0], trig[1], lam3, lam4, coef, b, h, ric, rhs, out):
            return SOLVED, False
    else:
        if riccati_solve(trig[0], trig[1], lam3, lam4, coef, b, h, ric, rhs, out):
            return SOLVED, False
        order[0] = 0
        if shooting_solve(trig[0], trig[1], lam3, lam4, coef, b, h, sweep, out):
            return SOLVED, False
    return band_solve(trig[0], trig[1], lam3, lam4, coef, b, h, ab, rhs, piv, out), True


@numba.njit(cache=True, nogil=True)
def quadrature_rhs(b: np.ndarray, n: int) -> tuple:
    """Right-hand sides (dx, dy) of the two quadrature rows left by eliminating x and y."""
    end = N_BC + NODE_VARS * n
    dx = b[X] - b[end + X]
    dy = b[Y] - b[end + Y]
    for k in range(n):
        dx += b[N_BC + NODE_VARS * k + X]
        dy += b[N_BC + NODE_VARS * k + Y]
    return dx, dy


@numba.njit(cache=True, nogil=True)
def recover_xy(sin_psi, cos_psi, b, h, dlam3, dlam4, out) -> None:
    """dx, dy of out by the cumulative trapezoidal sums on its dpsi; store dlam3, dlam4."""
    n = sin_psi.shape[0] - 1
    hh = 0.5 * h
    out[X] = b[X]
    out[Y] = b[Y]
    for k in range(n):
        o, o1 = NODE_VARS * k, NODE_VARS * (k + 1)
        dp0, dp1 = out[o + PSI], out[o1 + PSI]
        f = N_BC + NODE_VARS * k
        out[o1 + X] = out[o + X] + b[f + X] - hh * (sin_psi[k] * dp0 + sin_psi[k + 1] * dp1)
        out[o1 + Y] = out[o + Y] + b[f + Y] + hh * (cos_psi[k] * dp0 + cos_psi[k + 1] * dp1)
    out[NODE_VARS * (n + 1)] = dlam3
    out[NODE_VARS * (n + 1) + 1] = dlam4


# --- shooting -------------------------------------------------------------------------------


@numba.njit(cache=True, nogil=True)
def shooting_solve(sin_psi, cos_psi, lam3, lam4, coef, b, h, sweep, out) -> bool:
    """The two-sided shooting of the module docstring; False if its answer is not to be trusted.

    ``coef`` has shape (2, N + 1), ``sweep`` (2, N - N // 2 + 1, 4, NC); out, shape
    (6 (N + 1) + 2,), is written only on success.
    """
    n = sin_psi.shape[0] - 1
    m = n // 2
    q = np.zeros((2, 2, NC))
    growth = _sweep(sin_psi, cos_psi, lam3, lam4, coef, b, h, True, sweep[0], q[0])
    growth = max(growth, _sweep(sin_psi, cos_psi, lam3, lam4, coef, b, h, False, sweep[1], q[1]))
    if not growth <= SHOOTING_GROWTH_LIMIT:
        return False
    a = np.empty((6, 6))
    u = np.empty(6)
    _matching_system(sweep[0, m], sweep[1, n - m], q, quadrature_rhs(b, n), a, u)
    if not _dense_solve(a, u):
        return False
    _combine(sweep[0], m + 1, u[0], u[1], u[4], u[5], 0, 1, out)
    _combine(sweep[1], n - m, u[2], u[3], u[4], u[5], n, -1, out)
    recover_xy(sin_psi, cos_psi, b, h, u[4], u[5], out)
    return True


@numba.njit(cache=True, nogil=True)
def _sweep(sin_psi, cos_psi, lam3, lam4, coef, b, h, forward, w, q) -> float:
    """Carry the NC columns from an end node to node N // 2, accumulating the quadrature rows.

    ``w[i]`` (4 x NC) receives the columns at the i-th node from the start (node i forward,
    N - i backward); ``q`` (2 x NC) the rows ``sum_j w_j (sin, -cos) psi_j dpsi_j`` over the
    nodes of this side (the backward sweep leaves out node N // 2, counted forward).
    The backward recursion is the forward one with h -> -h and b -> -b.

    Returns the largest |value| of the unit lam1, lam2 responses (inf or nan if a block
    ``B_k`` is singular).
    """
    n = sin_psi.shape[0] - 1
    d = 1.0 if forward else -1.0
    node = 0 if forward else n
    steps = n // 2 if forward else n - n // 2
    hd = 0.5 * h * d
    hd2 = hd * hd
    w[0, :, :] = 0.0
    start = 0 if forward else N_BC + NODE_VARS * n
    w[0, 0, 0] = b[start + KAPPA]
    w[0, 1, 0] = b[start + PSI]
    w[0, 2, 1] = 1.0
    w[0, 3, 2] = 1.0
    e = np.zeros((4, NC))  # the b and g terms of each row, per column
    weight = 0.5 * h
    growth = 1.0
    for c in range(NC):
        q[0, c] = weight * sin_psi[node] * w[0, 1, c]
        q[1, c] = -weight * cos_psi[node] * w[0, 1, c]
    for i in range(steps):
        nxt = node + (1 if forward else -1)
        k = node if forward else nxt  # interval between node and nxt
        f = N_BC + NODE_VARS * k
        e[0, 0] = d * b[f + PSI]
        e[1, 0] = d * b[f + KAPPA]
        e[2, 0] = d * b[f + LAM2]
        e[2, 3] = hd * (sin_psi[k] + sin_psi[k + 1])
        e[2, 4] = -hd * (cos_psi[k] + cos_psi[k + 1])
        e[3, 0] = d * b[f + LAM1]
        c_from = hd * (lam3 * cos_psi[node] + lam4 * sin_psi[node])
        c_to = hd * (lam3 * cos_psi[nxt] + lam4 * sin_psi[nxt])
        a_to, b_to = coef[0, nxt], coef[1, nxt]
        inv = 1.0 / (1.0 - hd2 * a_to * b_to + hd2 * hd * c_to * a_to)
        weight = h if 0 < nxt < n else 0.5 * h
        qs = weight * sin_psi[nxt] if (forward or nxt != n // 2) else 0.0
        qc = -weight * cos_psi[nxt] if (forward or nxt != n // 2) else 0.0
        ends = (coef[0, node], coef[1, node], a_to, b_to, c_from, c_to, inv)
        _step(w[i], w[i + 1], e, hd, hd2, ends, qs, qc, q)
        for v in range(4):
            growth = max(growth, abs(w[i + 1, v, 1]), abs(w[i + 1, v, 2]))
        if not np.isfinite(inv):
            return np.inf
        node = nxt
    return growth


@numba.njit(cache=True, nogil=True, inline="always")
def _step(src, dst, e, hd, hd2, ends, qs, qc, q) -> None:
    """dst = B^-1 (A src + e) for every column (B, A of one interval, closed form); q += (qs, qc) psi.

    src, dst, e have shape (4, C), q (2, C), for any number C of columns.

    ``ends`` = (a, b at the source node, a, b at the destination, c_from, c_to (times h/2),
    1 / det B) of the interval (module docstring).
    """
    a_from, b_from, a_to, b_to, c_from, c_to, inv = ends
    ha_from, hb_from, ha_to, hb_to = hd * a_from, hd * b_from, hd * a_to, hd * b_to
    for c in range(src.shape[1]):
        kappa, psi, lam1, lam2 = src[0, c], src[1, c], src[2, c], src[3, c]
        r1 = psi + hd * kappa + e[0, c]  # psi row
        r2 = kappa + ha_from * lam1 + e[1, c]  # kappa row
        r3 = lam2 + c_from * psi + e[2, c]  # lam2 row
        r4 = lam1 + hb_from * kappa - hd * lam2 + e[3, c]  # lam1 row
        new_lam1 = (r4 + hb_to * r2 - hd * (r3 + c_to * (r1 + hd * r2))) * inv
        new_kappa = r2 + ha_to * new_lam1
        new_psi = r1 + hd * new_kappa
        new_lam2 = r3 + c_to * new_psi
        dst[0, c] = new_kappa
        dst[1, c] = new_psi
        dst[2, c] = new_lam1
        dst[3, c] = new_lam2
        q[0, c] += qs * new_psi
        q[1, c] += qc * new_psi


@numba.njit(cache=True, nogil=True)
def _matching_system(wm, vm, q, dxy, a, u) -> None:
    """The 6 x 6 system of the module docstring into (a, u), u the right-hand side."""
    for v in range(4):
        a[v, 0] = wm[v, 1]
        a[v, 1] = wm[v, 2]
        a[v, 2] = -vm[v, 1]
        a[v, 3] = -vm[v, 2]
        a[v, 4] = wm[v, 3] - vm[v, 3]
        a[v, 5] = wm[v, 4] - vm[v, 4]
        u[v] = vm[v, 0] - wm[v, 0]
    for r in range(2):
        a[4 + r, 0] = q[0, r, 1]
        a[4 + r, 1] = q[0, r, 2]
        a[4 + r, 2] = q[1, r, 1]
        a[4 + r, 3] = q[1, r, 2]
        a[4 + r, 4] = q[0, r, 3] + q[1, r, 3]
        a[4 + r, 5] = q[0, r, 4] + q[1, r, 4]
        u[4 + r] = dxy[r] - q[0, r, 0] - q[1, r, 0]


@numba.njit(cache=True, nogil=True)
def _dense_solve(a, u) -> bool:
    """Solve a x = u in place (u <- x) by Gaussian elimination with partial pivoting.

    Rows, then columns, are scaled to unit max-norm first, so that the pivot test is
    independent of the units of the unknowns. False if a pivot is below PIVOT_RCOND or the
    answer is not finite.
    """
    n = u.shape[0]
    row_scale, col_scale = np.empty(n), np.empty(n)
    if not (_scale_rows(a, row_scale) and _scale_rows(a.T, col_scale)):
        return False
    for i in range(n):
        u[i] /= row_scale[i]
    for j in range(n):
        p = j
        for i in range(j + 1, n):
            if abs(a[i, j]) > abs(a[p, j]):
                p = i
        if not abs(a[p, j]) > PIVOT_RCOND:
            return False
        if p != j:
            for c in range(n):
                a[j, c], a[p, c] = a[p, c], a[j, c]
            u[j], u[p] = u[p], u[j]
        for i in range(j + 1, n):
            f = a[i, j] / a[j, j]
            for c in range(j + 1, n):
                a[i, c] -= f * a[j, c]
            u[i] -= f * u[j]
    for j in range(n - 1, -1, -1):
        s = u[j]
        for c in range(j + 1, n):
            s -= a[j, c] * u[c]
        u[j] = s / a[j, j]
    for j in range(n):
        u[j] /= col_scale[j]
    return bool(np.all(np.isfinite(u)))


@numba.njit(cache=True, nogil=True)
def _scale_rows(a, scale) -> bool:
    """Divide each row of a by its max-norm, kept in ``scale``; False if a row is zero (or nan)."""
    for i in range(a.shape[0]):
        s = 0.0
        for c in range(a.shape[1]):
            s = max(s, abs(a[i, c]))
        if not s > 0.0:
            return False
        scale[i] = s
        for c in range(a.shape[1]):
            a[i, c] /= s
    return True


@numba.njit(cache=True, nogil=True)
def _combine(w, count, u1, u2, g3, g4, first, step, out) -> None:
    """Node values of out from a sweep's columns: w_k = W_k [1, u1, u2, g3, g4] for ``count`` nodes."""
    for i in range(count):
        o = NODE_VARS * (first + step * i)
        for v in range(4):
            row = w[i, v]
            out[o + _REDUCED[v]] = row[0] + u1 * row[1] + u2 * row[2] + g3 * row[3] + g4 * row[4]


# --- Riccati sweep (the stable second path) ---------------------------------------------------


@numba.njit(cache=True, nogil=True)
def riccati_solve(sin_psi, cos_psi, lam3, lam4, coef, b, h, ric, rhs, out) -> bool:
    """The Riccati sweep of the module docstring; False if a 2 x 2 pivot is too small or not finite.

    ``ric`` (shape (N + 1, 2, 10)) holds, per node, S_k (columns 0-1), v_k (2-4), M_k^-1 (5-6) and
    t_k (7-9); ``rhs`` (4 (N + 1), 3) receives the reduced system's three solutions, as from
    :func:`band_solve`'s LU; out as there, written only on success.
    """
    n = sin_psi.shape[0] - 1
    if not _riccati_forward(sin_psi, cos_psi, lam3, lam4, coef, b, h, ric):
        return False
    end = N_BC + NODE_VARS * n
    s = ric[n]
    ok, p0, p1 = solve_2x2(s[0, 0], s[0, 1], s[1, 0], s[1, 1], b[end + KAPPA] - s[0, 2], b[end + PSI] - s[1, 2],
                          RICCATI_RCOND)
    if not ok:
        return False
    p = np.empty((2, 3))
    p[0, 0], p[1, 0] = p0, p1
    for col in range(1, 3):
        _, p0, p1 = solve_2x2(s[0, 0], s[0, 1], s[1, 0], s[1, 1], -s[0, 2 + col], -s[1, 2 + col], RICCATI_RCOND)
        p[0, col], p[1, col] = p0, p1
    for k in range(n, -1, -1):
        r = ric[k]
        if k < n:  # p_k = M_k^-1 (p_k+1 - t_k)
            for col in range(3):
                d0, d1 = p[0, col] - r[0, 7 + col], p[1, col] - r[1, 7 + col]
                p[0, col] = r[0, 5] * d0 + r[0, 6] * d1
                p[1, col] = r[1, 5] * d0 + r[1, 6] * d1
        for col in range(3):  # x_k = S_k p_k + v_k
            rhs[4 * k, col] = r[0, 0] * p[0, col] + r[0, 1] * p[1, col] + r[0, 2 + col]
            rhs[4 * k + 1, col] = r[1, 0] * p[0, col] + r[1, 1] * p[1, col] + r[1, 2 + col]
            rhs[4 * k + 2, col] = p[0, col]
            rhs[4 * k + 3, col] = p[1, col]
    if not np.all(np.isfinite(rhs)):
        return False
    return _with_quadrature(sin_psi, cos_psi, b, h, rhs, out) == SOLVED


@numba.njit(cache=True, nogil=True)
def _riccati_forward(sin_psi, cos_psi, lam3, lam4, coef, b, h, ric) -> bool:
    """S_k, v_k, M_k^-1, t_k of every interval from node 0 (S_0 = 0, v_0 the initial kappa, psi)."""
    n = sin_psi.shape[0] - 1
    hd = 0.5 * h
    hd2 = hd * hd
    ric[0, :, :] = 0.0
    ric[0, 0, 2] = b[KAPPA]
    ric[0, 1, 2] = b[PSI]
    src = np.zeros((4, 7))
    for v in range(4):
        src[v, v] = 1.0
    e = np.zeros((4, 7))
    phi = np.empty((4, 7))  # [Phi | F]: w_k+1 = Phi w_k + F (b, G3, G4)
    q = np.zeros((2, 7))
    for k in range(n):
        f = N_BC + NODE_VARS * k
        e[0, 4], e[1, 4], e[2, 4], e[3, 4] = b[f + PSI], b[f + KAPPA], b[f + LAM2], b[f + LAM1]
        e[2, 5] = -hd * (sin_psi[k] + sin_psi[k + 1])
        e[2, 6] = hd * (cos_psi[k] + cos_psi[k + 1])
        c_from = hd * (lam3 * cos_psi[k] + lam4 * sin_psi[k])
        c_to = hd * (lam3 * cos_psi[k + 1] + lam4 * sin_psi[k + 1])
        a_to, b_to = coef[0, k + 1], coef[1, k + 1]
        inv = 1.0 / (1.0 - hd2 * a_to * b_to + hd2 * hd * c_to * a_to)
        _step(src, phi, e, hd, hd2, (coef[0, k], coef[1, k], a_to, b_to, c_from, c_to, inv), 0.0, 0.0, q)
        if not _riccati_step(phi, ric[k], ric[k + 1]):
            return False
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _riccati_step(phi, here, there) -> bool:
    """S, v at node k + 1 and M^-1, t of interval k (into ``here``) from ``phi`` = [Phi | F] (4 x 7)."""
    s00, s01, s10, s11 = here[0, 0], here[0, 1], here[1, 0], here[1, 1]
    # M = Phi_px S + Phi_pp, G = Phi_xx S + Phi_xp
    m00 = phi[2, 0] * s00 + phi[2, 1] * s10 + phi[2, 2]
    m01 = phi[2, 0] * s01 + phi[2, 1] * s11 + phi[2, 3]
    m10 = phi[3, 0] * s00 + phi[3, 1] * s10 + phi[3, 2]
    m11 = phi[3, 0] * s01 + phi[3, 1] * s11 + phi[3, 3]
    det = m00 * m11 - m01 * m10
    scale = max(abs(m00), abs(m01), abs(m10), abs(m11))
    if not abs(det) > RICCATI_RCOND * scale * scale:
        return False
    i00, i01, i10, i11 = m11 / det, -m01 / det, -m10 / det, m00 / det
    here[0, 5], here[0, 6], here[1, 5], here[1, 6] = i00, i01, i10, i11
    g00 = phi[0, 0] * s00 + phi[0, 1] * s10 + phi[0, 2]
    g01 = phi[0, 0] * s01 + phi[0, 1] * s11 + phi[0, 3]
    g10 = phi[1, 0] * s00 + phi[1, 1] * s10 + phi[1, 2]
    g11 = phi[1, 0] * s01 + phi[1, 1] * s11 + phi[1, 3]
    n00, n01 = g00 * i00 + g01 * i10, g00 * i01 + g01 * i11  # S_k+1 = G M^-1
    n10, n11 = g10 * i00 + g11 * i10, g10 * i01 + g11 * i11
    there[0, 0], there[0, 1], there[1, 0], there[1, 1] = n00, n01, n10, n11
    for col in range(3):  # t = Phi_px v + F_p;  v_k+1 = Phi_xx v + F_x - S_k+1 t
        v0, v1 = here[0, 2 + col], here[1, 2 + col]
        t0 = phi[2, 0] * v0 + phi[2, 1] * v1 + phi[2, 4 + col]
        t1 = phi[3, 0] * v0 + phi[3, 1] * v1 + phi[3, 4 + col]
        here[0, 7 + col], here[1, 7 + col] = t0, t1
        there[0, 2 + col] = phi[0, 0] * v0 + phi[0, 1] * v1 + phi[0, 4 + col] - (n00 * t0 + n01 * t1)
        there[1, 2 + col] = phi[1, 0] * v0 + phi[1, 1] * v1 + phi[1, 4 + col] - (n10 * t0 + n11 * t1)
    return np.isfinite(det)


# --- pivoted banded LU (fallback) ----------------------------------------------------------


@numba.njit(cache=True, nogil=True)
def band_solve(sin_psi, cos_psi, lam3, lam4, coef, b, h, ab, rhs, piv, out) -> int:
    """Solve by the pivoted banded LU of the reduced system and the 2 x 2 Schur complement.

    Work arrays ab, rhs, piv as in :func:`workspace`, coef shape (2, N + 1). Returns SOLVED,
    SINGULAR_BAND or SINGULAR_SCHUR.
    """
    _fill(sin_psi, cos_psi, lam3, lam4, coef, b, h, ab, rhs)
    if band_lu(ab, LOWER, UPPER, piv) != 0:
        return SINGULAR_BAND
    band_lu_solve(ab, LOWER, UPPER, piv, rhs)
    return _with_quadrature(sin_psi, cos_psi, b, h, rhs, out)


@numba.njit(cache=True, nogil=True)
def _with_quadrature(sin_psi, cos_psi, b, h, rhs, out) -> int:
    """out from the reduced system's three solutions ``rhs`` (shape (4 (N + 1), 3): for b, and for
    the lam3, lam4 columns G, row 4 j + v the v-th of (kappa, psi, lam1, lam2) at node j) and the
    2 x 2 Schur complement of the quadrature rows: SOLVED or SINGULAR_SCHUR."""
    n = sin_psi.shape[0] - 1
    dx, dy = quadrature_rhs(b, n)
    cw0 = cw1 = 0.0
    cy00 = cy01 = cy10 = cy11 = 0.0
    for j in range(n + 1):  # quadrature rows C on the psi columns: C dw = d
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
    ok, dlam3, dlam4 = solve_2x2(cy00, cy01, cy10, cy11, cw0 - dx, cw1 - dy)
    if not ok:
        return SINGULAR_SCHUR
    for j in range(n + 1):
        for v in range(4):
            row = 4 * j + v
            out[NODE_VARS * j + _REDUCED[v]] = rhs[row, 0] - rhs[row, 1] * dlam3 - rhs[row, 2] * dlam4
    recover_xy(sin_psi, cos_psi, b, h, dlam3, dlam4, out)
    return SOLVED


@numba.njit(cache=True, nogil=True)
def solve_2x2(s00, s01, s10, s11, t0, t1, rcond=SCHUR_RCOND) -> tuple:
    """(ok, x0, x1) with [[s00, s01], [s10, s11]] x = (t0, t1), by Cramer's rule.

    ok is False, and x zero, when the matrix is singular relative to its largest entry:
    |det| <= rcond max|s_ij|**2 (SCHUR_RCOND: a 2 x 2 Schur complement of the LU path;
    RICCATI_RCOND: the Riccati sweep's last pivot).
    """
    det = s00 * s11 - s01 * s10
    scale = max(abs(s00), abs(s01), abs(s10), abs(s11))
    if not abs(det) > rcond * scale * scale:
        return False, 0.0, 0.0
    return True, (s11 * t0 - s01 * t1) / det, (s00 * t1 - s10 * t0) / det


@numba.njit(cache=True, nogil=True)
def _fill(sin_psi, cos_psi, lam3, lam4, coef, b, h, ab, rhs) -> None:
    """Band of the reduced system (rows: 2 initial conditions, 4 per interval, 2 final) and 3 rhs.

    Row order per interval: psi, kappa, lam2, lam1 (each row's diagonal entry is the
    variable it is named after at node k + 1), which keeps the band at 3 + 3, but for the
    bank barrier's lam1-row entry on kappa_k (5 below the diagonal: LOWER).
    """
    n = sin_psi.shape[0] - 1
    m = 4 * (n + 1)
    ab[:, :] = 0.0
    rhs[:, :] = 0.0
    hh = 0.5 * h
    put(ab, LOWER, UPPER, 0, 0, 1.0)
    put(ab, LOWER, UPPER, 1, 1, 1.0)
    put(ab, LOWER, UPPER, m - 2, m - 4, 1.0)
    put(ab, LOWER, UPPER, m - 1, m - 3, 1.0)
    rhs[0, 0] = b[KAPPA]
    rhs[1, 0] = b[PSI]
    end = N_BC + NODE_VARS * n
    rhs[m - 2, 0] = b[end + KAPPA]
    rhs[m - 1, 0] = b[end + PSI]
    for k in range(n):
        r = 2 + 4 * k
        c = 4 * k
        ck = lam3 * cos_psi[k] + lam4 * sin_psi[k]
        ck1 = lam3 * cos_psi[k + 1] + lam4 * sin_psi[k + 1]
        for col, v in ((c + 1, -1.0), (c, -hh), (c + 5, 1.0), (c + 4, -hh)):  # psi row
            put(ab, LOWER, UPPER, r, col, v)
        for col, v in ((c, -1.0), (c + 2, -hh * coef[0, k]), (c + 4, 1.0), (c + 6, -hh * coef[0, k + 1])):  # kappa
            put(ab, LOWER, UPPER, r + 1, col, v)
        for col, v in ((c + 3, -1.0), (c + 1, -hh * ck), (c + 7, 1.0), (c + 5, -hh * ck1)):  # lam2 row
            put(ab, LOWER, UPPER, r + 2, col, v)
        lam1_row = ((c, -hh * coef[1, k]), (c + 2, -1.0), (c + 3, hh), (c + 4, -hh * coef[1, k + 1]), (c + 6, 1.0),
                    (c + 7, hh))
        for col, v in lam1_row:
            put(ab, LOWER, UPPER, r + 3, col, v)
        f = N_BC + NODE_VARS * k
        rhs[r, 0] = b[f + PSI]
        rhs[r + 1, 0] = b[f + KAPPA]
        rhs[r + 2, 0] = b[f + LAM2]
        rhs[r + 3, 0] = b[f + LAM1]
        rhs[r + 2, 1] = -hh * (sin_psi[k] + sin_psi[k + 1])
        rhs[r + 2, 2] = hh * (cos_psi[k] + cos_psi[k + 1])
