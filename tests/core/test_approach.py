"""The approach problem solved by the fixed-cost homotopy, checked against an independent solver.

The seed's Fig. 1-3 cases are solved by ``solve_approach`` (trapezoidal discretisation, N = 100,
RK4 homotopy, 2 Newton steps) and then re-solved by ``scipy.integrate.solve_bvp`` (adaptive
4th-order collocation) on the *continuous* 8-variable BVP derived here from the Hamiltonian
(seed Eq. 26)::

    H = u**2/2 + lam1 u + lam2 kappa + lam3 cos psi + lam4 sin psi
    dH/du = 0                 =>  u = -lam1                                  (Eq. 27)
    kappa' = u = -lam1,  psi' = kappa,  x' = cos psi,  y' = sin psi         (Eq. 19-22)
    lam1' = -dH/dkappa = -lam2
    lam2' = -dH/dpsi   = lam3 sin psi - lam4 cos psi
    lam3' = -dH/dx = 0,  lam4' = -dH/dy = 0

with kappa(0) = 0, psi(0) = psi0, (x, y)(0) = (x0, y0) and kappa = psi = x = y = 0 at rF.
solve_bvp is started from the homotopy's answer, so both find the same local optimum; they
share no code.

Path tolerance: the trapezoidal rule is second order, so the homotopy's nodes differ from the
continuous solution by C h**2 (h = rF / N). Richardson runs (N = 50, 100, 200; ratio 4.00)
measured C = 0.27-0.45 on these cases, so the bound used is ``h**2`` (>= 2x margin) — small
enough that a first-order or wrong scheme (error ~ h = 0.02-0.03) fails it.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest
from scipy.integrate import simpson, solve_bvp

import homotopy_core as hc
from homotopy_core.approach.layout import PSI, split
from homotopy_core.reference.discretisation import residual

X0, Y0 = -1.0, -0.5
PSI_RIGHT = 3.0 * math.pi / 4.0
PSI_LEFT = -5.0 * math.pi / 4.0
FIG1 = (X0, Y0, PSI_RIGHT, 2.0)
FIG2 = [(X0, Y0, PSI_RIGHT, rf) for rf in (1.5, 2.5, 3.0)]
FIG3 = [(X0, Y0, PSI_RIGHT, 3.0), (X0, Y0, PSI_LEFT, 3.0)]
SEED_CASES = [FIG1, *FIG2, FIG3[1]]  # Fig. 3's right turn is Fig. 2's rF = 3
CASE_IDS = ["fig1", "fig2-rf1.5", "fig2-rf2.5", "fig2/fig3-right-rf3", "fig3-left-rf3"]
BC_TOL = 1e-8


@functools.cache
def _homotopy(x0: float, y0: float, psi0: float, rf: float, nodes: int = 100):
    return hc.solve_approach(x0, y0, psi0, rf, nodes=nodes)


def _rhs(_r: np.ndarray, s: np.ndarray) -> np.ndarray:
    kappa, psi, _x, _y, lam1, lam2, lam3, lam4 = s
    zero = np.zeros_like(kappa)
    return np.vstack(
        (-lam1, kappa, np.cos(psi), np.sin(psi), -lam2, lam3 * np.sin(psi) - lam4 * np.cos(psi), zero, zero)
    )


@functools.cache
def _continuous(x0: float, y0: float, psi0: float, rf: float, nodes: int = 100):
    """solve_bvp on the continuous BVP, from the homotopy's answer on ``nodes`` intervals."""
    res = _homotopy(x0, y0, psi0, rf, nodes)

    def bc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.array([a[0], a[1] - psi0, a[2] - x0, a[3] - y0, b[0], b[1], b[2], b[3]])

    start = np.vstack((res.kappa, res.psi, res.x, res.y, res.lam.T))
    sol = solve_bvp(_rhs, bc, res.r, start, tol=1e-8, bc_tol=1e-10, max_nodes=200_000)
    assert sol.status == 0, sol.message
    assert np.abs(bc(sol.y[:, 0], sol.y[:, -1])).max() <= 1e-10
    return sol


def _continuous_cost(sol, rf: float) -> float:
    """J = integral of u**2/2, u = -lam1, by Simpson on 200 000 intervals of solve_bvp's interpolant."""
    r = np.linspace(0.0, rf, 200_001)
    u = -sol.sol(r)[4]
    return float(simpson(0.5 * u * u, x=r))


def _path_error(res, sol) -> float:
    s = sol.sol(res.r)
    return float(max(np.abs(s[2] - res.x).max(), np.abs(s[3] - res.y).max()))


@pytest.mark.parametrize("case", SEED_CASES, ids=CASE_IDS)
def test_seed_case_converges_at_fixed_cost(case):
    res = _homotopy(*case)
    assert res.converged
    assert res.status is hc.SolveStatus.SUCCESS
    assert res.residual_norm <= 1e-8
    assert res.bc_error.shape == (8,)
    assert np.abs(res.bc_error).max() <= BC_TOL
    # bounded work: the 80 RK4 solves, then Newton until the tolerance (the budget is 6)
    assert 80 <= res.linear_solves <= res.linear_solve_bound == hc.linear_solve_count() == 86
    assert res.costate_solves == 1
    for arr in (res.r, res.kappa, res.psi, res.x, res.y, res.u):
        assert arr.shape == (101,)
        assert np.isfinite(arr).all()
    assert res.lam.shape == (101, 4)
    np.testing.assert_allclose(res.u, -res.lam[:, 0], rtol=0, atol=0)  # Eq. 27
    # the boundary values themselves (Eq. 23-24), not only the reported errors
    assert abs(res.kappa[0]) <= BC_TOL and abs(res.psi[0] - case[2]) <= BC_TOL
    assert abs(res.x[0] - case[0]) <= BC_TOL and abs(res.y[0] - case[1]) <= BC_TOL
    assert max(abs(res.kappa[-1]), abs(res.psi[-1]), abs(res.x[-1]), abs(res.y[-1])) <= BC_TOL


@pytest.mark.parametrize("case", SEED_CASES, ids=CASE_IDS)
def test_seed_case_path_matches_solve_bvp(case):
    res = _homotopy(*case)
    sol = _continuous(*case)
    h = case[3] / 100
    assert _path_error(res, sol) <= h * h


@pytest.mark.parametrize("case", SEED_CASES, ids=CASE_IDS)
def test_seed_case_cost_within_one_percent_of_continuous_optimum(case):
    """Measured: 0.15 % - 0.37 % above the continuous optimum at N = 100."""
    res = _homotopy(*case)
    exact = _continuous_cost(_continuous(*case), case[3])
    assert exact > 0.0
    assert abs(res.cost - exact) <= 0.01 * exact


def test_fig1_error_is_second_order_in_the_grid():
    """Doubling N divides the path error and the cost error by ~4 (measured 4.00, 4.00)."""
    ref = _continuous(*FIG1, nodes=200)
    exact = _continuous_cost(ref, FIG1[3])
    path_err, cost_err = [], []
    for nodes in (25, 50, 100, 200):
        res = _homotopy(*FIG1, nodes)
        assert res.converged
        path_err.append(_path_error(res, ref))
        cost_err.append(abs(res.cost - exact))
    for coarse, fine in itertools.pairwise(path_err):
        assert 3.6 <= coarse / fine <= 4.4
    for coarse, fine in itertools.pairwise(cost_err):
        assert 3.6 <= coarse / fine <= 4.4


def test_fig3_turns_have_opposite_directions():
    right = _homotopy(*FIG3[0])
    left = _homotopy(*FIG3[1])
    assert right.converged and left.converged
    assert right.turn_direction == -1
    assert left.turn_direction == +1
    assert left.psi[-1] - left.psi[0] == pytest.approx(5.0 * math.pi / 4.0, abs=1e-8)
    assert right.psi[-1] - right.psi[0] == pytest.approx(-3.0 * math.pi / 4.0, abs=1e-8)
    # same start point, different paths
    assert right.x[0] == pytest.approx(left.x[0], abs=1e-12)
    assert max(np.abs(right.x - left.x).max(), np.abs(right.y - left.y).max()) > 0.5


@pytest.mark.parametrize("psi0", [PSI_RIGHT, PSI_LEFT, 0.3, -0.3, 2.0 * math.pi + 1.0, -7.0])
def test_solve_both_turns_uses_turn_branches(psi0):
    right_psi, left_psi = hc.turn_branches(psi0)
    assert 0.0 <= right_psi < 2.0 * math.pi
    assert -2.0 * math.pi <= left_psi < 0.0
    assert right_psi - left_psi == pytest.approx(2.0 * math.pi, abs=1e-12)
    assert math.remainder(right_psi - psi0, 2.0 * math.pi) == pytest.approx(0.0, abs=1e-12)
    pair = hc.solve_both_turns(X0, Y0, psi0, 3.0)
    assert pair.right.psi0 == right_psi
    assert pair.left.psi0 == left_psi
    for res, branch in ((pair.right, right_psi), (pair.left, left_psi)):
        direct = hc.solve_approach(X0, Y0, branch, 3.0)
        np.testing.assert_array_equal(res.x, direct.x)
        assert res.status is direct.status


@pytest.mark.parametrize("psi0", [math.inf, -math.inf, math.nan])
def test_solve_both_turns_reports_a_non_finite_heading(psi0):
    """Before, math.fmod(inf, 2 pi) raised out of solve_both_turns (and the CLI)."""
    pair = hc.solve_both_turns(X0, Y0, psi0, 3.0)
    assert pair.right.status is pair.left.status is hc.SolveStatus.INVALID_INPUT


def test_recorded_history_of_a_failed_solve_is_nan_from_where_it_stopped():
    """Before, the steps a failed solve never reached held whatever memory np.empty gave."""
    res = hc.solve_approach(X0, Y0, PSI_RIGHT, 2.0, nodes=20, kappa0=1e300, record=True)
    assert not res.converged
    reached = np.isfinite(res.history).all(axis=(1, 2))
    assert not reached.all() and np.isnan(res.history[~reached]).all()
    assert not reached[np.argmin(reached) :].any()  # the steps done are a prefix


def test_solve_both_turns_passes_options_through():
    pair = hc.solve_both_turns(X0, Y0, PSI_RIGHT, 3.0, nodes=40, steps=10, newton_steps=3)
    for res in pair:
        assert res.r.shape == (41,)
        assert 40 < res.linear_solves <= res.linear_solve_bound == hc.linear_solve_count(10, 3) == 43


def test_record_history_runs_from_straight_line_to_solution():
    res = hc.solve_approach(*FIG1, record=True)
    assert res.converged
    assert res.history.shape == (20 + 1, 2, 100 + 1)
    s = np.linspace(1.0, 0.0, 101)
    np.testing.assert_allclose(res.history[0, 0], X0 * s, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.history[0, 1], Y0 * s, rtol=0, atol=1e-15)
    # the last entry is alpha = 1 before the Newton correction: RK4 error only (measured 5e-8)
    assert np.abs(res.history[-1, 0] - res.x).max() <= 1e-5
    assert np.abs(res.history[-1, 1] - res.y).max() <= 1e-5
    assert np.abs(res.history[0, 1] - res.y).max() > 0.1  # the homotopy really moved the path
    assert _homotopy(*FIG1).history is None


def test_record_history_length_follows_steps():
    res = hc.solve_approach(*FIG1, steps=8, nodes=30, record=True)
    assert res.history.shape == (9, 2, 31)


def test_warm_start_from_a_point_on_the_previous_path():
    """Restart from node 30 of the Fig. 1 solution (about 30 % of the path): (x, y, psi) there,
    downrange reduced by r[30] (curvature restarts at 0, as the problem demands)."""
    first = _homotopy(*FIG1)
    k = 30
    case = (float(first.x[k]), float(first.y[k]), float(first.psi[k]), first.rf - float(first.r[k]))
    assert case[3] == pytest.approx(1.4)
    warm = hc.solve_approach(*case, guess=first)
    cold = hc.solve_approach(*case)
    assert warm.converged and cold.converged
    assert warm.costate_solves == 0 and cold.costate_solves == 1
    assert 80 <= warm.linear_solves <= 86 and 80 <= cold.linear_solves <= 86
    assert np.abs(warm.bc_error).max() <= BC_TOL
    for name in ("kappa", "psi", "x", "y", "u"):
        np.testing.assert_allclose(getattr(warm, name), getattr(cold, name), rtol=0, atol=1e-6)
    np.testing.assert_allclose(warm.lam, cold.lam, rtol=1e-6, atol=1e-6)
    assert warm.cost == pytest.approx(cold.cost, rel=1e-6)


def test_regrid_guess_of_the_same_problem_is_the_solution():
    res = _homotopy(*FIG1)
    problem = hc.ApproachProblem(*FIG1)
    z = hc.regrid_guess(res, problem)
    assert np.abs(residual(z, problem)).max() <= 1e-8
    assert np.abs(residual(hc.straight_line_guess(problem), problem)).max() > 1e-2  # control: 0.024


def test_scale_invariance_in_units_twice_as_large():
    """In a unit twice as large, lengths halve and r halves; kappa = dpsi/dr doubles,
    u = dkappa/dr quadruples, so J = int u**2/2 dr scales by 16 / 2 = 8 (J ~ 1/L**3).
    The trapezoidal equations scale row by row, so the discrete solution is exactly scaled
    too: the regridded guess (length_scale = L_old / L_new = 1/2) already solves the new
    problem, and solving from it or from a cold start gives the scaled Fig. 1 solution."""
    old = _homotopy(*FIG1)
    problem = hc.ApproachProblem(X0 / 2, Y0 / 2, PSI_RIGHT, FIG1[3] / 2)
    z = hc.regrid_guess(old, problem, length_scale=0.5)
    assert np.abs(residual(z, problem)).max() <= 1e-10
    warm = hc.solve(problem, guess=old, guess_length_scale=0.5)
    cold = hc.solve(problem)
    for new in (warm, cold):
        assert new.converged
        np.testing.assert_allclose(new.r, old.r / 2, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(new.x, old.x / 2, rtol=0, atol=1e-9)
        np.testing.assert_allclose(new.y, old.y / 2, rtol=0, atol=1e-9)
        np.testing.assert_allclose(new.psi, old.psi, rtol=0, atol=1e-9)
        np.testing.assert_allclose(new.kappa, 2 * old.kappa, rtol=0, atol=1e-8)
        np.testing.assert_allclose(new.u, 4 * old.u, rtol=0, atol=1e-7)
        np.testing.assert_allclose(new.lam[:, 2:], 16 * old.lam[:, 2:], rtol=1e-8, atol=1e-7)
        assert new.cost == pytest.approx(8 * old.cost, rel=1e-9)
    assert warm.costate_solves == 0


@pytest.mark.parametrize(("rf", "scale"), [(2.0, 1.0), (1.2, 1.0), (0.6, 0.5), (3.5, 1.0)],
                         ids=["whole", "tail", "tail-other-units", "longer-than-the-path"])
def test_guess_heading_is_the_initial_heading_of_the_regridded_guess(rf, scale):
    old = _homotopy(*FIG1)
    problem = hc.ApproachProblem(X0 * scale, Y0 * scale, PSI_RIGHT, rf)
    psi0_of_guess = split(hc.regrid_guess(old, problem, length_scale=scale), problem.nodes)[0][0, PSI]
    assert hc.guess_heading(old, rf, scale) == pytest.approx(psi0_of_guess, abs=1e-14)


def test_regrid_guess_in_other_units_without_scaling_is_wrong():
    """Control for the test above: ignoring the unit change (length_scale = 1) is not a solution."""
    old = _homotopy(*FIG1)
    problem = hc.ApproachProblem(X0 / 2, Y0 / 2, PSI_RIGHT, FIG1[3] / 2)
    assert np.abs(residual(hc.regrid_guess(old, problem), problem)).max() > 0.1


def _assert_failed(res, status: hc.SolveStatus) -> None:
    assert res.converged is False
    assert res.status is status
    assert res.message


@pytest.mark.parametrize(
    "case",
    [
        (math.nan, Y0, PSI_RIGHT, 2.0),
        (X0, math.inf, PSI_RIGHT, 2.0),
        (X0, Y0, -math.inf, 2.0),
        (X0, Y0, PSI_RIGHT, math.nan),
        (X0, Y0, PSI_RIGHT, math.inf),
        (X0, Y0, PSI_RIGHT, -2.0),
        (X0, Y0, PSI_RIGHT, 0.0),
    ],
    ids=["x0-nan", "y0-inf", "psi0-minus-inf", "rf-nan", "rf-inf", "rf-negative", "rf-zero"],
)
def test_bad_data_is_invalid_input(case):
    res = hc.solve_approach(*case)
    _assert_failed(res, hc.SolveStatus.INVALID_INPUT)
    assert res.linear_solves == 0
    assert math.isnan(res.cost)


@pytest.mark.parametrize("rf", [0.5, math.hypot(X0, Y0)], ids=["shorter", "equal"])
def test_downrange_not_longer_than_distance_is_infeasible(rf):
    res = hc.solve_approach(X0, Y0, PSI_RIGHT, rf)
    _assert_failed(res, hc.SolveStatus.INFEASIBLE)
    assert res.linear_solves == 0


@pytest.mark.parametrize(
    "kwargs",
    [{"nodes": 2}, {"nodes": 3}, {"steps": 0}, {"steps": -1}, {"newton_steps": -1}, {"tol": 0.0}, {"tol": math.nan}],
    ids=["nodes2", "nodes3", "steps0", "steps-neg", "newton-neg", "tol0", "tol-nan"],
)
def test_bad_options_are_invalid_input(kwargs):
    _assert_failed(hc.solve_approach(*FIG1, **kwargs), hc.SolveStatus.INVALID_INPUT)


@pytest.mark.parametrize("scale", [1e155, 1e300], ids=["h2-overflows", "h-huge"])
def test_overflowing_costate_estimate_is_reported(scale):
    """Finite data at a scale where the normal equations overflow (h**2 = inf): the costate
    estimate fails inside the compiled cold start, and the result says so, unsolved."""
    res = hc.solve_approach(-scale, 0.5, 2.0, 10.0 * scale)
    _assert_failed(res, hc.SolveStatus.SINGULAR_JACOBIAN)
    assert "costate estimate" in res.message
    assert res.linear_solves == res.costate_solves == 0


def test_non_finite_guess_is_reported():
    failed = hc.solve_approach(math.nan, Y0, PSI_RIGHT, 2.0)
    res = hc.solve(hc.ApproachProblem(*FIG1), guess=failed)
    _assert_failed(res, hc.SolveStatus.NON_FINITE)


@pytest.mark.parametrize("scale", [0.0, -1.0, math.inf, math.nan, "1"])
def test_a_guess_length_scale_that_is_not_positive_is_invalid_input(scale):
    """Before, -1 came back SINGULAR_JACOBIAN and 0 NON_FINITE: the caller's error, not the solver's."""
    res = hc.solve(hc.ApproachProblem(*FIG1), guess=hc.solve_approach(*FIG1), guess_length_scale=scale)
    _assert_failed(res, hc.SolveStatus.INVALID_INPUT)


@pytest.mark.parametrize(
    "case",
    [FIG1, (X0, Y0, -3.0, 1.2), (X0, Y0, 5.5, 1.5)],
    ids=["fig1", "hard-left-turn-short", "hard-loop"],
)
def test_truncated_homotopy_is_not_converged(case):
    """One RK4 step and no Newton step cannot reach 1e-8 (measured |f| = 0.24 to 9e4): the
    result must say so, with all the work of that option set."""
    res = hc.solve(hc.ApproachProblem(*case), hc.HomotopyOptions(steps=1, newton_steps=0))
    _assert_failed(res, hc.SolveStatus.NOT_CONVERGED)
    assert res.residual_norm > 1e-8
    assert "tol" in res.message
    assert res.linear_solves == hc.linear_solve_count(1, 0) == 4


def test_linear_solve_count_is_known_before_solving():
    assert hc.linear_solve_count() == 86 == hc.HomotopyOptions().linear_solves
    assert hc.linear_solve_count(10, 0) == 40
    assert hc.linear_solve_count(20, 2) == 82


def test_newton_stops_at_the_tolerance_or_uses_its_budget():
    """The same data give the same iterates; a converged solve stops Newton once |f| <= tol,
    one that does not converge used every Newton step of its budget."""
    converged = hc.solve_approach(*FIG1)
    again = hc.solve_approach(*FIG1)
    assert converged.converged and converged.linear_solves < converged.linear_solve_bound
    assert again.linear_solves == converged.linear_solves and np.array_equal(again.x, converged.x)
    short = hc.solve(hc.ApproachProblem(*FIG1), hc.HomotopyOptions(steps=1, newton_steps=2))
    assert short.status is hc.SolveStatus.NOT_CONVERGED and short.linear_solves == short.linear_solve_bound == 6


def test_numpy_scalars_and_whole_floats_are_accepted() -> None:
    ref = hc.solve_approach(-1.0, -0.5, 3 * math.pi / 4, 2.0)
    res = hc.solve_approach(
        np.float32(-1.0), np.int64(-1) / 2, np.float64(3 * math.pi / 4), np.int64(2), nodes=100.0, steps=np.int32(20)
    )
    assert res.converged
    assert res.cost == pytest.approx(ref.cost, rel=1e-6)


@pytest.mark.parametrize("bad", [{"nodes": None}, {"nodes": 100.5}, {"steps": None}, {"newton_steps": "2"}])
def test_non_numeric_options_are_reported(bad: dict) -> None:
    res = hc.solve_approach(-1.0, -0.5, 3 * math.pi / 4, 2.0, **bad)
    assert res.status is hc.SolveStatus.INVALID_INPUT and not res.converged


def test_straight_in_heading_zero_is_solved_not_raised() -> None:
    res = hc.solve_approach(-1.0, 0.0, 0.0, 1.05)
    assert res.converged, res.message
    assert np.abs(res.bc_error).max() <= 1e-8


def test_turn_branches_stay_in_their_ranges_for_tiny_negative_headings() -> None:
    right, left = hc.turn_branches(-1e-17)
    assert 0.0 <= right < 2 * math.pi and -2 * math.pi <= left < 0.0


def test_initial_curvature_is_met_and_continues_a_turn() -> None:
    """kappa(0) = kappa0 generalises the seed's wings-level start (a replan mid-turn)."""
    base = hc.solve_approach(-1.0, -0.5, 3 * math.pi / 4, 2.0)
    k = 12
    mid = hc.solve_approach(base.x[k], base.y[k], base.psi[k], base.rf - base.r[k], kappa0=base.kappa[k], nodes=100 - k)
    assert mid.converged, mid.message
    assert mid.kappa[0] == pytest.approx(base.kappa[k], abs=1e-10)
    # Bellman: the tail of an optimum is the optimum of the tail problem (same grid nodes).
    np.testing.assert_allclose(mid.x, base.x[k:], atol=1e-8)
    np.testing.assert_allclose(mid.kappa, base.kappa[k:], atol=1e-7)
