"""Direct homotopy method (seed section 5) on the launch problem and on a toy problem.

Measured (trapezoidal rule, STEP-1 J1 = 0.8, STEP-2 J1 = 1.0, dalpha = 0.02, 10 approach
steps, 2 corrector steps, 445 Cholesky factorizations): singular alpha 0.682089 (N=50)
and 0.682182 (N=100), against the continuous (J* - 0.8) / 0.2 = 0.682216 with
J* = 0.9364431; cost vx(1) - J* = -2.48e-5 (N=50) and -6.25e-6 (N=100), the trapezoidal
rule's O(h**2); |J(eta*) - J on the path| = 4.4e-7. The seed reports alpha = 0.686 and
J = 0.937.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.integrate
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from homotopy_core.direct.launch import (
    ALTITUDE,
    LaunchTranscription,
    linear_tangent_optimum,
    solve_launch,
)
from homotopy_core.direct.method import FOLD_GAP_TOL, DirectOptions, solve_direct
from homotopy_core.result import SolveStatus

FD_STEP = 1e-7
C_STAR, J_STAR = linear_tangent_optimum()
ALPHA_STAR = (J_STAR - 0.8) / (1.0 - 0.8)
COST_TOL = {50: 3e-5, 100: 8e-6}
"""|vx(1) - J*| achieved with N intervals (measured 2.48e-5 and 6.25e-6)."""


@pytest.fixture(scope="module")
def seed_run():
    return solve_launch(nodes=50, record=True)


def _finite_difference(fun, eta: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian of fun at eta, shape (len(fun(eta)), len(eta))."""
    columns = []
    for i in range(eta.size):
        step = np.zeros_like(eta)
        step[i] = FD_STEP
        columns.append((np.atleast_1d(fun(eta + step)) - np.atleast_1d(fun(eta - step))) / (2 * FD_STEP))
    return np.column_stack(columns)


@pytest.mark.parametrize("nodes", [1, 4, 50])
def test_constraint_jacobian_matches_finite_differences(nodes: int) -> None:
    transcription = LaunchTranscription(nodes=nodes)
    eta = np.random.default_rng(nodes).normal(size=transcription.size)
    analytic = transcription.constraints_jacobian(eta).toarray()
    assert analytic.shape == (4 * nodes + 5, 5 * (nodes + 1))
    np.testing.assert_allclose(analytic, _finite_difference(transcription.constraints, eta), atol=1e-7)


def test_cost_gradient_matches_finite_differences() -> None:
    transcription = LaunchTranscription(nodes=6)
    eta = np.random.default_rng(0).normal(size=transcription.size)
    numeric = _finite_difference(transcription.cost, eta)[0]
    np.testing.assert_allclose(transcription.cost_gradient(eta), numeric, atol=1e-7)


def test_constraints_vanish_on_an_exact_trajectory() -> None:
    """Constant theta: x, y quadratic and v linear in t, which the trapezoidal rule integrates exactly."""
    transcription = LaunchTranscription(nodes=10)
    t, theta = transcription.t, math.asin(2 * 0.2)
    nodes = np.column_stack(
        [0.5 * t**2 * math.cos(theta), 0.5 * t**2 * math.sin(theta), t * math.cos(theta), t * math.sin(theta)]
    )
    eta = np.column_stack([nodes, np.full(t.size, theta)]).ravel()
    assert np.max(np.abs(transcription.constraints(eta))) < 1e-15


def test_linear_tangent_optimum_against_quadrature() -> None:
    """The closed forms against simulating tan(theta) = c (1 - t) with solve_ivp."""

    def dynamics(t: float, s: np.ndarray) -> np.ndarray:
        theta = math.atan(C_STAR * (1.0 - t))
        return np.array([s[2], s[3], math.cos(theta), math.sin(theta)])

    final = scipy.integrate.solve_ivp(dynamics, (0.0, 1.0), np.zeros(4), rtol=1e-12, atol=1e-12).y[:, -1]
    assert final[1] == pytest.approx(0.2, abs=1e-10)
    assert final[2] == pytest.approx(J_STAR, abs=1e-10)
    assert pytest.approx(0.93644, abs=1e-5) == J_STAR


def test_linear_tangent_optimum_rejects_unreachable_altitude() -> None:
    with pytest.raises(ValueError):
        linear_tangent_optimum(0.5)


def test_step1_lands_on_the_constraints() -> None:
    transcription = LaunchTranscription(nodes=50)
    eta0 = transcription.initial_guess()
    assert np.max(np.abs(transcription.constraints(eta0))) > 1e-3
    assert transcription.cost(eta0) != pytest.approx(0.8)
    result = solve_direct(transcription, eta0, 0.8, 1.0, DirectOptions())
    assert np.max(np.abs(transcription.constraints(result.eta_step1))) <= 1e-8
    assert transcription.cost(result.eta_step1) == pytest.approx(0.8, abs=1e-12)


def test_step1_without_corrector_is_the_seed_method() -> None:
    """No Gauss-Newton step: RK4 alone lands within 1e-9 (measured 6.5e-11)."""
    transcription = LaunchTranscription(nodes=50)
    result = solve_direct(transcription, transcription.initial_guess(), 0.8, 1.0, DirectOptions(corrector_steps=0))
    assert 0.0 < np.max(np.abs(transcription.constraints(result.eta_step1))) <= 1e-9
    assert abs(result.alpha - ALPHA_STAR) < 2e-4


@pytest.mark.parametrize("nodes", [50, 100])
def test_step2_finds_the_linear_tangent_optimum(nodes: int) -> None:
    result = solve_launch(nodes=nodes)
    assert result.converged and result.status is SolveStatus.SUCCESS
    assert abs(result.alpha - ALPHA_STAR) < 2e-4
    assert abs(result.cost - J_STAR) < COST_TOL[nodes]
    assert result.cost == pytest.approx(result.cost_on_path, abs=2e-6)
    assert result.cost == pytest.approx(result.vx[-1])
    assert result.constraint_norm <= 1e-8
    assert result.y[-1] == pytest.approx(0.2, abs=1e-12)
    interior = slice(1, -1)  # the trapezoidal rule's end-node controls are only O(h)
    theta_error = result.theta[interior] - np.arctan(C_STAR * (1.0 - result.t[interior]))
    assert np.max(np.abs(theta_error)) < 5e-4


def test_single_full_step_still_reaches_the_fold() -> None:
    """dalpha = 1: the first step is rejected, the approach budget (10 steps) finds the fold.

    Measured vx(1) - J* = -3.8e-5, against -2.5e-5 with dalpha = 0.02.
    """
    result = solve_launch(nodes=50, dalpha=1.0)
    assert result.converged and "rejected" in result.message
    assert abs(result.cost - J_STAR) < 5e-5


def test_discretisation_error_is_second_order() -> None:
    errors = [J_STAR - solve_launch(nodes=nodes).cost for nodes in (25, 50, 100)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.0) & (ratios < 5.0))


def test_determinant_decreases_towards_zero(seed_run) -> None:
    alpha, log_det, sigma_min = seed_run.determinant_history.T
    assert alpha[0] == 0.0 and np.all(np.diff(alpha) > 0) and alpha[-1] < seed_run.alpha
    assert np.all(np.diff(log_det) < 0)
    assert np.all(np.diff(sigma_min) < 0)
    assert log_det[-1] < log_det[0] - 10.0
    assert sigma_min[-1] < 1e-3 * sigma_min[0]
    assert seed_run.alpha - alpha[-1] < 1e-5


def test_recorded_histories(seed_run) -> None:
    assert seed_run.step1_history.shape == (51, 5, 51)
    assert seed_run.step2_history.shape == (seed_run.step2_alpha.size, 5, 51)
    np.testing.assert_allclose(seed_run.step1_history[-1, 2, -1], 0.8, atol=1e-6)
    np.testing.assert_allclose(seed_run.step2_history[0], seed_run.step1_history[-1], atol=1e-6)
    assert solve_launch(nodes=10).step1_history is None


@pytest.mark.parametrize(
    ("j1_step1", "j1_step2"), [(0.8, 1.0), (0.6, 1.0), (0.9, 1.0), (0.8, 1.2), (0.8, 2.0), (0.8, 20.0), (0.936, 1.0)]
)
def test_linear_solves_fixed_by_the_options(j1_step1: float, j1_step2: float) -> None:
    """The same count whatever the targets, also when a STEP-2 step is rejected (20.0, 0.936)."""
    result = solve_launch(nodes=30, j1_step1=j1_step1, j1_step2=j1_step2)
    assert result.converged
    assert abs(result.cost - J_STAR) < 1e-4
    assert result.linear_solves == DirectOptions().linear_solves == 4 * 50 + 2 + 4 * (50 + 10) + 1 + 2


@settings(max_examples=25, deadline=None)
@given(
    j1_step1=st.floats(0.3, 0.935),
    j1_step2=st.floats(0.94, 5.0),
    altitude=st.floats(0.05, 0.3),
)
def test_targets_either_side_of_the_optimum_converge(j1_step1: float, j1_step2: float, altitude: float) -> None:
    """Any targets bracketing the optimum reach it at the same cost (146 of 146 seeded draws did;
    targets on one side are flagged)."""
    _, j_star = linear_tangent_optimum(altitude)
    # the N = 20 optimum lies up to 4e-4 below J*: targets that close are on neither side
    assume(min(abs(j1_step1 - j_star), abs(j1_step2 - j_star)) > 1e-3)
    result = solve_launch(nodes=20, j1_step1=j1_step1, j1_step2=j1_step2, altitude=altitude)
    if j1_step1 >= j_star or j1_step2 <= j_star:
        assert not result.converged
        return
    assert result.converged, result.message
    assert result.constraint_norm <= 1e-8 and np.all(np.isfinite(result.theta))
    assert abs(result.cost - j_star) < 5e-4  # N = 20 discretisation error: 1.6e-4 at altitude 0.2
    assert result.linear_solves == DirectOptions().linear_solves


@pytest.mark.parametrize(
    ("kwargs", "status"),
    [
        ({"j1_step2": 0.7}, SolveStatus.INVALID_INPUT),
        ({"j1_step2": 0.8}, SolveStatus.INVALID_INPUT),
        ({"j1_step1": math.nan}, SolveStatus.INVALID_INPUT),
        ({"j1_step1": None}, SolveStatus.INVALID_INPUT),
        ({"j1_step2": math.inf}, SolveStatus.INVALID_INPUT),
        ({"nodes": 0}, SolveStatus.INVALID_INPUT),
        ({"nodes": math.nan}, SolveStatus.INVALID_INPUT),
        ({"dalpha": 0.0}, SolveStatus.INVALID_INPUT),
        ({"dalpha": math.nan}, SolveStatus.INVALID_INPUT),
        ({"step1_steps": 0}, SolveStatus.INVALID_INPUT),
        ({"step1_steps": math.inf}, SolveStatus.INVALID_INPUT),
        ({"nodes": math.inf}, SolveStatus.INVALID_INPUT),
        ({"nodes": 2.5}, SolveStatus.INVALID_INPUT),
        ({"dalpha": "0.02"}, SolveStatus.INVALID_INPUT),
        ({"altitude": 0.6}, SolveStatus.INVALID_INPUT),
        ({"j1_step2": 0.9}, SolveStatus.NOT_CONVERGED),
        ({"j1_step1": -3.0}, SolveStatus.NOT_CONVERGED),
        ({"altitude": 0.45}, SolveStatus.NOT_CONVERGED),
        ({"nodes": 1}, SolveStatus.SINGULAR_JACOBIAN),
    ],
)
def test_bad_inputs_report_a_status(kwargs: dict, status: SolveStatus) -> None:
    result = solve_launch(**{"nodes": 20, **kwargs})
    assert result.status is status
    assert not result.converged
    assert result.message


@dataclass(frozen=True)
class Circle:
    """Extremise J = eta_0 + eta_1 on the unit circle: sqrt(2) at (1, 1) / sqrt(2)."""

    maximize: bool
    size: int = 2

    def constraints(self, eta: np.ndarray) -> np.ndarray:
        return np.array([eta @ eta - 1.0])

    def constraints_jacobian(self, eta: np.ndarray) -> np.ndarray:
        return 2.0 * eta[np.newaxis, :]

    def cost(self, eta: np.ndarray) -> float:
        return float(eta.sum())

    def cost_gradient(self, eta: np.ndarray) -> np.ndarray:
        return np.ones(2)


@pytest.mark.parametrize(("maximize", "targets"), [(True, (0.5, 2.0)), (False, (-0.5, -2.0))])
def test_generic_direct_method_on_a_circle(maximize: bool, targets: tuple[float, float]) -> None:
    sign = 1.0 if maximize else -1.0
    result = solve_direct(Circle(maximize), np.array([0.9, -0.6]), *targets)
    assert result.converged
    np.testing.assert_allclose(result.eta, sign * np.full(2, math.sqrt(0.5)), atol=1e-3)
    assert result.cost == pytest.approx(sign * math.sqrt(2.0), abs=1e-6)
    assert result.cost_on_path == pytest.approx(result.cost, abs=1e-3)


def test_generic_direct_method_rejects_wrong_target_order() -> None:
    result = solve_direct(Circle(True), np.array([0.9, -0.6]), 2.0, 0.5)
    assert result.status is SolveStatus.INVALID_INPUT and result.linear_solves == 0


def test_generic_direct_method_rejects_a_guess_of_the_wrong_size() -> None:
    """Before, a ValueError (cannot reshape) escaped solve_direct."""
    result = solve_direct(LaunchTranscription(nodes=10), np.zeros(5), 0.8, 1.0)
    assert result.status is SolveStatus.INVALID_INPUT and "55 unknowns" in result.message


def test_a_path_ending_far_before_the_fold_is_not_converged() -> None:
    """One full step and one approach step end STEP-2 at alpha = 0.5, 0.2 before the fold: the
    extrapolated optimum is 1.6e-3 off (N = 30), so it is reported, not claimed converged."""
    transcription = LaunchTranscription(nodes=30, altitude=ALTITUDE)
    coarse = DirectOptions(dalpha=1.0, approach_steps=1)
    result = solve_direct(transcription, transcription.initial_guess(), 0.8, 1.0, coarse)
    assert result.status is SolveStatus.NOT_CONVERGED and not result.converged
    assert "before it" in result.message
    assert result.alpha - result.monitor[-1][0] > FOLD_GAP_TOL
