"""The discretised necessary conditions: residual, Jacobian, structured solve, costate estimate.

Every fast kernel is checked against a slow, obviously-correct reference, without and with
the limits inside the conditions (the bank barrier and the saturated input, ``CON``):

* ``jacobian`` (sparse) against central finite differences of ``residual``;
* the compiled residual (``_kernels.residual``) against the numpy ``residual``;
* ``StructuredSolver.solve`` (numba: shooting, the Riccati sweep or the pivoted banded LU) and
  each of its three paths on its own against ``scipy.sparse.linalg.spsolve`` of the sparse
  Jacobian;
* ``estimate_costates`` (numba normal equations) against a dense ``numpy.linalg.lstsq`` on the
  costate columns P of the dense Jacobian, with q = f(X, Lambda = 0) (seed Eq. 16-17).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from homotopy_core.approach import _kernels, _limits, _linear
from homotopy_core.approach.costate import costate_columns, estimate_costates
from homotopy_core.approach.layout import (
    KAPPA,
    LAM1,
    LAM2,
    N_GLOBAL,
    NODE_VARS,
    PSI,
    X,
    Y,
    n_equations,
    n_unknowns,
    split,
)
from homotopy_core.approach.problem import ApproachProblem
from homotopy_core.reference.discretisation import StructuredSolver, jacobian, residual, trapezoid_weights
from homotopy_core.result import SingularSystemError

NODES = (4, 7, 25, 100)
CON = np.array([6.0, 0.5, 3.0, 8.0])
"""Limits inside the conditions (homotopy_core.approach._limits): |kappa| < 6 by a barrier of weight 0.5,
the input saturated at 3 (the random points' kappa ~ N(0, 2) are clipped inside)."""
CONS = {"no limits": None, "limits": CON}


def _scaled(con: np.ndarray | None, lam_scale: float) -> np.ndarray | None:
    """CON with the saturation at 3 lam_scale: a saturation far below |lam1| everywhere leaves the
    input no effect (du/dlam1 ~ (S / lam1)**9) and the system as good as singular."""
    if con is None:
        return None
    scaled = con.copy()
    scaled[2] *= lam_scale
    return scaled


def _problem(nodes: int, rf: float = 2.0) -> ApproachProblem:
    return ApproachProblem(-1.0, -0.5, 3.0 * math.pi / 4.0, rf, nodes)


def _random_z(rng: np.random.Generator, nodes: int, lam_scale: float = 1.0) -> np.ndarray:
    """Random point: O(1) states, headings over several turns, costates of size lam_scale;
    |kappa| < 0.95 CON's bank limit."""
    z = np.empty(n_unknowns(nodes))
    zn, glob = split(z, nodes)
    zn[:, KAPPA] = np.clip(rng.normal(0.0, 2.0, nodes + 1), -0.95 * CON[0], 0.95 * CON[0])
    zn[:, PSI] = rng.uniform(-2.0 * math.pi, 2.0 * math.pi, nodes + 1)
    zn[:, X] = rng.normal(0.0, 1.0, nodes + 1)
    zn[:, Y] = rng.normal(0.0, 1.0, nodes + 1)
    zn[:, LAM1] = rng.normal(0.0, lam_scale, nodes + 1)
    zn[:, LAM2] = rng.normal(0.0, lam_scale, nodes + 1)
    glob[:] = rng.normal(0.0, lam_scale, N_GLOBAL)
    return z


def _fd_jacobian(z: np.ndarray, problem: ApproachProblem, step: float, con=None) -> np.ndarray:
    """Dense central-difference Jacobian of residual, column by column."""
    cols = []
    for j in range(z.size):
        e = np.zeros_like(z)
        e[j] = step
        cols.append((residual(z + e, problem, con) - residual(z - e, problem, con)) / (2.0 * step))
    return np.column_stack(cols)


@pytest.mark.parametrize("nodes", NODES)
def test_shapes_follow_layout(nodes):
    problem = _problem(nodes)
    z = _random_z(np.random.default_rng(nodes), nodes)
    assert z.shape == (6 * (nodes + 1) + 2,)
    assert n_equations(nodes) == n_unknowns(nodes) == 6 * nodes + 8
    assert residual(z, problem).shape == (n_equations(nodes),)
    assert jacobian(z, problem).shape == (n_equations(nodes), n_unknowns(nodes))
    assert StructuredSolver(nodes, problem.rf).solve(z, np.ones(n_equations(nodes))).shape == (n_unknowns(nodes),)
    cols = costate_columns(nodes)
    assert cols.shape == (2 * (nodes + 1) + N_GLOBAL,)
    assert np.unique(cols).size == cols.size
    assert estimate_costates(z, problem).shape == z.shape


@pytest.mark.parametrize("nodes", NODES)
@pytest.mark.parametrize("con", CONS.values(), ids=CONS.keys())
def test_jacobian_matches_central_differences(nodes, con):
    """Central differences with step e have truncation error e**2/6 |f'''| and rounding error
    ~ eps |f| / e. f is linear except for h/2 * (cos, sin, lam3 sin, lam4 cos)(psi), whose third
    derivatives are <= h/2 * (1 + |lam3| + |lam4|) <~ 5, and |f| <~ 30 here, so with e = 1e-5
    the error is <~ 1e-10 + 1e-9; tolerance 1e-7 absolute leaves a wide margin yet is far below
    any real entry (h/2 >= 0.01, unit entries)."""
    rng = np.random.default_rng(1000 + nodes)
    problem = _problem(nodes)
    for _ in range(3):
        z = _random_z(rng, nodes)
        exact = jacobian(z, problem, con).toarray()
        fd = _fd_jacobian(z, problem, 1e-5, con)
        np.testing.assert_allclose(exact, fd, rtol=0.0, atol=1e-7)


@pytest.mark.parametrize("nodes", NODES)
def test_residual_boundary_rows(nodes):
    """The first and last four rows of f are the boundary conditions (seed Eq. 23-24)."""
    problem = _problem(nodes)
    z = _random_z(np.random.default_rng(nodes), nodes)
    zn, _ = split(z, nodes)
    f = residual(z, problem)
    np.testing.assert_array_equal(f[:4], zn[0, :4] - (0.0, problem.psi0, problem.x0, problem.y0))
    np.testing.assert_array_equal(f[-4:], zn[-1, :4])


def test_limits_terms():
    """The saturated input stays below S, is monotone and -lam1 for small lam1; the barrier is odd,
    positive-definite, and NaN at and beyond the limit."""
    lam1 = np.linspace(-30.0, 30.0, 121)
    u = np.array([_limits.saturated(v, CON)[0] for v in lam1])
    assert np.all(np.abs(u) < CON[2]) and np.all(np.diff(u) < 0.0)
    assert abs(_limits.saturated(0.3, CON)[0] + 0.3) < 1e-6
    first, second = _limits.barrier(5.9, CON)
    assert first > 0.0 and second > 0.0 and _limits.barrier(-5.9, CON)[0] == -first
    assert math.isnan(_limits.barrier(6.0, CON)[0]) and _limits.barrier(0.0, CON)[0] == 0.0


def _relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.mark.parametrize("nodes", NODES)
@pytest.mark.parametrize("lam_scale", [1.0, 1e3])
@pytest.mark.parametrize("con", CONS.values(), ids=CONS.keys())
def test_structured_solve_matches_sparse_lu(nodes, lam_scale, con):
    """The solve (here shooting: the growth stays below the limit) and spsolve agree to
    ~cond(J) eps x growth; cond(J) is 1e5-1e7 here (measured), so the agreement should be
    1e-9 or better (measured 1e-15 to 2e-13)."""
    rng = np.random.default_rng(2000 + nodes)
    problem = _problem(nodes)
    con = _scaled(con, lam_scale)
    solver = StructuredSolver(nodes, problem.rf, con)
    for _ in range(3):
        z = _random_z(rng, nodes, lam_scale)
        jac = jacobian(z, problem, con)
        b = rng.normal(size=n_equations(nodes))
        ref = spla.spsolve(jac.tocsc(), b)
        got = solver.solve(z, b)
        assert _relative_error(got, ref) <= 1e-9
        assert np.linalg.norm(jac @ got - b) <= 1e-9 * np.linalg.norm(b) * max(1.0, lam_scale)


@pytest.mark.parametrize("nodes", NODES)
def test_structured_solve_with_zero_constant_costates(nodes):
    """lam3 = lam4 = 0 (the straight line's costates before the estimate): the lam2 rows lose
    their psi entries, the system stays nonsingular through the lam3, lam4 columns."""
    rng = np.random.default_rng(3000 + nodes)
    problem = _problem(nodes)
    z = _random_z(rng, nodes)
    z[-N_GLOBAL:] = 0.0
    jac = jacobian(z, problem)
    b = rng.normal(size=n_equations(nodes))
    ref = spla.spsolve(jac.tocsc(), b)
    got = StructuredSolver(nodes, problem.rf).solve(z, b)
    assert _relative_error(got, ref) <= 1e-9


@pytest.mark.parametrize("nodes", NODES)
def test_structured_solve_with_large_values(nodes):
    """Large constant costates (1e6) and a large right-hand side (1e8): still the LU answer.
    cond(J) grows to 1e11-1e13 (measured); the measured agreement is <= 4e-12, bound 1e-8."""
    rng = np.random.default_rng(4000 + nodes)
    problem = _problem(nodes)
    z = _random_z(rng, nodes)
    z[-N_GLOBAL:] = (1e6, -7e5)
    jac = jacobian(z, problem)
    b = 1e8 * rng.normal(size=n_equations(nodes))
    ref = spla.spsolve(jac.tocsc(), b)
    got = StructuredSolver(nodes, problem.rf).solve(z, b)
    assert _relative_error(got, ref) <= 1e-8


@pytest.mark.parametrize("nodes", NODES)
@pytest.mark.parametrize("con", CONS.values(), ids=CONS.keys())
def test_compiled_residual_matches_numpy_reference(nodes, con):
    rng = np.random.default_rng(500 + nodes)
    problem = ApproachProblem(-0.7, 0.4, -2.0, 1.8, nodes, kappa0=0.6)
    kernel_con = _limits.unconstrained() if con is None else con
    for lam_scale in (1.0, 1e3):
        z = _random_z(rng, nodes, lam_scale)
        f = np.empty(n_equations(nodes))
        bc = np.array([problem.kappa0, problem.psi0, problem.x0, problem.y0])
        _kernels.residual(z, bc, problem.rf / nodes, kernel_con, f)
        ref = residual(z, problem, con)
        np.testing.assert_allclose(f, ref, rtol=0.0, atol=1e-13 * max(1.0, np.abs(ref).max()))


def _paths(z: np.ndarray, b: np.ndarray, nodes: int, h: float,
           con=None) -> tuple[np.ndarray | None, np.ndarray, float, np.ndarray | None]:
    """(shooting answer or None if rejected, pivoted LU answer, growth of the shooting sweeps,
    Riccati sweep answer or None if rejected)."""
    zn, lam = split(z, nodes)
    psi = np.ascontiguousarray(zn[:, PSI])
    sin, cos = np.sin(psi), np.cos(psi)
    sweep, _, ab, rhs, piv, coef, ric, _ = _linear.workspace(nodes)
    if con is not None:
        _limits.fill_coefficients(np.ascontiguousarray(zn[:, KAPPA]), np.ascontiguousarray(zn[:, LAM1]), con, coef)
    q = np.zeros((2, 2, _linear.NC))
    growth = max(
        _linear._sweep(sin, cos, lam[0], lam[1], coef, b, h, fwd, sweep[i], q[i])
        for i, fwd in enumerate((True, False))
    )
    shot = np.empty_like(z)
    ok = _linear.shooting_solve(sin, cos, lam[0], lam[1], coef, b, h, sweep, shot)
    lu = np.empty_like(z)
    assert _linear.band_solve(sin, cos, lam[0], lam[1], coef, b, h, ab, rhs, piv, lu) == _linear.SOLVED
    swept = np.empty_like(z)
    swept_ok = _linear.riccati_solve(sin, cos, lam[0], lam[1], coef, b, h, ric, rhs, swept)
    return (shot if ok else None), lu, growth, (swept if swept_ok else None)


@pytest.mark.parametrize("nodes", NODES)
@pytest.mark.parametrize("con", CONS.values(), ids=CONS.keys())
def test_shooting_and_pivoted_lu_each_match_sparse_lu(nodes, con):
    """Both paths of the solve on their own, at costates where shooting is accepted. Measured:
    shooting <= 4e-12 relative to spsolve with growth up to 6e5 (lam up to 1e5); the LU as
    in test_structured_solve_matches_sparse_lu."""
    rng = np.random.default_rng(8000 + nodes)
    problem = _problem(nodes)
    for lam_scale in (1.0, 1e2, 1e3):
        z = _random_z(rng, nodes, lam_scale)
        b = rng.normal(size=n_equations(nodes))
        con_s = _scaled(con, lam_scale)
        ref = spla.spsolve(jacobian(z, problem, con_s).tocsc(), b)
        shot, lu, growth, swept = _paths(z, b, nodes, problem.rf / nodes, con_s)
        assert growth < _linear.SHOOTING_GROWTH_LIMIT
        assert shot is not None
        assert swept is not None
        assert _relative_error(shot, ref) <= 1e-10
        assert _relative_error(lu, ref) <= 1e-9
        assert _relative_error(swept, ref) <= 1e-9


@pytest.mark.parametrize("nodes", (*NODES, 200))
@pytest.mark.parametrize("con", CONS.values(), ids=CONS.keys())
def test_riccati_sweep_matches_sparse_lu_where_shooting_is_rejected(nodes, con):
    """The Riccati sweep does not lose accuracy with the path's growth: costates from 1 to 1e6,
    and lam3, lam4 of 3e6 (where shooting is rejected at N >= 100: growth ~1e13), every answer
    within 1e-9 of spsolve (measured <= 2e-10), none refused."""
    rng = np.random.default_rng(8100 + nodes)
    problem = _problem(nodes)
    for lam_scale in (1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, None):
        z = _random_z(rng, nodes, lam_scale or 1.0)
        if lam_scale is None:
            z[-N_GLOBAL:] = (3e6, -2.1e6)
        b = rng.normal(size=n_equations(nodes))
        con_s = _scaled(con, lam_scale or 1.0)
        ref = spla.spsolve(jacobian(z, problem, con_s).tocsc(), b)
        shot, _, _, swept = _paths(z, b, nodes, problem.rf / nodes, con_s)
        if lam_scale is None and nodes >= 100:
            assert shot is None
        assert swept is not None
        assert _relative_error(swept, ref) <= 1e-9


def test_shooting_error_stays_below_its_growth_bound():
    """The fallback rule's premise: shooting's relative error is <= ~1e-15 x growth (plus
    rounding), so growth <= SHOOTING_GROWTH_LIMIT keeps it <= 1e-5 (a Newton or RK4 direction;
    the residual is always evaluated exactly). Costates from 1 to 1e6 sweep the growth from 1
    to ~1e10; every accepted answer is checked, and large costates at N = 100 must be rejected
    (measured growth 8e12 at lam ~ 3e6)."""
    rng = np.random.default_rng(9)
    nodes = 100
    problem = _problem(nodes)
    for lam_scale in (1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6):
        z = _random_z(rng, nodes, lam_scale)
        b = rng.normal(size=n_equations(nodes))
        ref = spla.spsolve(jacobian(z, problem).tocsc(), b)
        shot, _, growth, _ = _paths(z, b, nodes, problem.rf / nodes)
        assert (shot is None) == (growth > _linear.SHOOTING_GROWTH_LIMIT)
        if shot is not None:
            assert _relative_error(shot, ref) <= 1e-15 * growth + 1e-12
    z = _random_z(rng, nodes)
    z[-N_GLOBAL:] = (3e6, -2.1e6)
    _, _, growth, _ = _paths(z, rng.normal(size=n_equations(nodes)), nodes, problem.rf / nodes)
    assert growth > _linear.SHOOTING_GROWTH_LIMIT


def test_large_costates_take_the_riccati_sweep_and_a_singular_system_the_lu():
    """The solve reports whether it took the LU. Beyond shooting's growth limit the Riccati sweep
    answers (as accurately as spsolve); a singular J (an input that does not move kappa: du/dlam1 = 0
    at every node) is refused by both sweeps, and the LU says singular."""
    rng = np.random.default_rng(11)
    nodes = 100
    problem = _problem(nodes)
    h = problem.rf / nodes
    b = rng.normal(size=n_equations(nodes))
    out = np.empty(n_unknowns(nodes))
    for lam in ((3.0, -2.0), (3e6, -2.1e6)):
        z = _random_z(rng, nodes)
        z[-N_GLOBAL:] = lam
        zn, glob = split(z, nodes)
        if lam[0] > 1e6:
            assert _paths(z, b, nodes, h)[0] is None  # shooting refuses
        code, fell_back = _linear.linear_solve(
            np.ascontiguousarray(zn[:, PSI]), glob[0], glob[1], b, h, _linear.workspace(nodes), out
        )
        assert code == _linear.SOLVED
        assert not fell_back
        assert _relative_error(out, spla.spsolve(jacobian(z, problem).tocsc(), b)) <= 1e-9
    work = _linear.workspace(nodes)
    work[5][0, :] = 0.0  # the nodes' du/dlam1
    zn, glob = split(_random_z(rng, nodes), nodes)
    code, fell_back = _linear.linear_solve(np.ascontiguousarray(zn[:, PSI]), glob[0], glob[1], b, h, work, out)
    assert fell_back
    assert code == _linear.SINGULAR_BAND


def test_dense_solve_of_the_matching_system():
    """The 6 x 6 solve against numpy, with columns of very different scales (as lam and g
    are), and a singular system (a zero column, a rank-deficient pair) rejected."""
    rng = np.random.default_rng(13)
    d = np.logspace(-4, 4, 6)
    for _ in range(20):
        base = rng.normal(size=(6, 6))  # cond 1e1-1e3; a = base diag(d) has cond ~1e8 and more
        x = rng.normal(size=6) / d
        b = base @ (d * x)
        got = b.copy()
        assert _linear._dense_solve(base * d, got)
        # the column scaling undoes d: the error is that of solving with base
        bound = 1e-14 * np.linalg.cond(base) * np.abs(d * x).max()
        assert np.abs(d * (got - x)).max() <= bound
    a = rng.normal(size=(6, 6))
    zero_col, rank5 = a.copy(), a.copy()
    zero_col[:, 4] = 0.0
    rank5[:, 5] = 2.0 * rank5[:, 1]
    for singular in (zero_col, rank5):
        assert not _linear._dense_solve(singular, np.ones(6))


def test_two_by_two_solve_and_its_singularity_test():
    """The Schur complements' 2 x 2 solve against numpy; singular relative to its entries' size."""
    rng = np.random.default_rng(7)
    for scale in (1e-6, 1.0, 1e6):
        s, t = scale * rng.normal(size=(2, 2)), rng.normal(size=2)
        ok, *x = _linear.solve_2x2(s[0, 0], s[0, 1], s[1, 0], s[1, 1], t[0], t[1])
        assert ok
        np.testing.assert_allclose(x, np.linalg.solve(s, t), rtol=1e-12)
    for singular in ((1e6, 2e6, 0.5, 1.0), (0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0 + 1e-15)):
        assert _linear.solve_2x2(*singular, 1.0, 1.0) == (False, 0.0, 0.0)


def test_singular_jacobian_is_reported_not_solved():
    """psi = 0 at every node (a straight line on the centreline): the x-quadrature row and
    the lam3 column vanish. Shooting gives way to the LU, which reports the singularity."""
    nodes = 25
    problem = _problem(nodes)
    z = _random_z(np.random.default_rng(12), nodes)
    zn, _ = split(z, nodes)
    zn[:, PSI] = 0.0
    with pytest.raises(SingularSystemError):
        StructuredSolver(nodes, problem.rf).solve(z, np.ones(n_equations(nodes)))


def test_structured_solver_reuse_gives_the_same_answer():
    """The solver owns its work arrays: a second solve at another z must not see the first."""
    rng = np.random.default_rng(5)
    problem = _problem(25)
    solver = StructuredSolver(25, problem.rf)
    z1, z2 = _random_z(rng, 25), _random_z(rng, 25)
    b = rng.normal(size=n_equations(25))
    first = solver.solve(z2, b).copy()
    solver.solve(z1, rng.normal(size=n_equations(25)))
    np.testing.assert_array_equal(solver.solve(z2, b), first)
    np.testing.assert_array_equal(StructuredSolver(25, problem.rf).solve(z2, b), first)


@pytest.mark.parametrize("nodes", NODES)
def test_costate_estimate_matches_dense_least_squares(nodes):
    """f = P Lambda + q (Eq. 16) with P the costate columns of J and q = f(X, 0); the kernel's
    Lambda must be the least-squares solution of P Lambda = -q. The normal equations square the
    condition number, so the tolerance is cond(P)**2 * 5 eps ~ cond(P)**2 * 1e-15 (relative;
    cond(P) is 3e2-3e3, measured errors 4e-13 to 2e-11)."""
    rng = np.random.default_rng(6000 + nodes)
    problem = _problem(nodes)
    cols = costate_columns(nodes)
    for _ in range(3):
        z = _random_z(rng, nodes)
        got = estimate_costates(z, problem)
        z0 = z.copy()
        z0[cols] = 0.0
        q = residual(z0, problem)
        p = jacobian(z, problem).toarray()[:, cols]
        # f really is affine in Lambda with these P, q (Eq. 16):
        np.testing.assert_allclose(residual(z, problem), p @ z[cols] + q, rtol=0.0, atol=1e-12)
        ref, *_ = np.linalg.lstsq(p, -q, rcond=None)
        cond = np.linalg.cond(p)
        assert _relative_error(got[cols], ref) <= max(cond**2 * 1e-15, 1e-12)
        # the states are untouched
        keep = np.setdiff1d(np.arange(z.size), cols)
        np.testing.assert_array_equal(got[keep], z[keep])
        # optimality of the least squares: the residual is orthogonal to range(P)
        r = p @ got[cols] + q
        assert np.linalg.norm(p.T @ r) <= 1e-9 * np.linalg.norm(p) * np.linalg.norm(q)


def test_costate_estimate_recovers_consistent_costates():
    """If some Lambda makes every costate row vanish (states of an exact discrete solution),
    the least-squares estimate is that Lambda. Built by choosing Lambda and integrating the
    trapezoidal recursions for lam2, lam1 and then kappa."""
    nodes = 25
    problem = _problem(nodes)
    h = problem.rf / nodes
    rng = np.random.default_rng(7)
    z = _random_z(rng, nodes)
    zn, glob = split(z, nodes)
    lam3, lam4 = glob
    s = lam3 * np.sin(zn[:, PSI]) - lam4 * np.cos(zn[:, PSI])
    for k in range(nodes):
        zn[k + 1, LAM2] = zn[k, LAM2] + 0.5 * h * (s[k] + s[k + 1])
        zn[k + 1, LAM1] = zn[k, LAM1] - 0.5 * h * (zn[k, LAM2] + zn[k + 1, LAM2])
        zn[k + 1, KAPPA] = zn[k, KAPPA] - 0.5 * h * (zn[k, LAM1] + zn[k + 1, LAM1])
    cols = costate_columns(nodes)
    assert np.abs(residual(z, problem)[_costate_rows(nodes)]).max() < 1e-12
    wrong = z.copy()
    wrong[cols] = rng.normal(size=cols.size)
    got = estimate_costates(wrong, problem)
    np.testing.assert_allclose(got[cols], z[cols], rtol=1e-9, atol=1e-9)


def _costate_rows(nodes: int) -> np.ndarray:
    """Rows of f in which some costate appears (kappa, lam1, lam2 interval equations)."""
    k = np.arange(nodes)
    base = 4 + NODE_VARS * k
    return np.sort(np.concatenate((base + KAPPA, base + LAM1, base + LAM2)))


@pytest.mark.parametrize("nodes", NODES)
def test_trapezoid_weights_integrate_linear_exactly(nodes):
    h = 2.0 / nodes
    w = trapezoid_weights(nodes, h)
    r = np.linspace(0.0, 2.0, nodes + 1)
    assert w.sum() == pytest.approx(2.0, rel=1e-14)
    assert w @ (3.0 * r + 1.0) == pytest.approx(8.0, rel=1e-14)
