"""Units and the bank angle of a level coordinated turn (seed Eq. 18, tan phi = kappa V**2 / g).

Sign convention: REP-103 / aeronautical roll, right wing down positive. A left turn
(counter-clockwise, kappa > 0) banks left wing down, i.e. negative roll.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from homotopy_core import STANDARD_GRAVITY, Scaling, bank_angle, bank_rate, max_curvature, solve_approach

G = STANDARD_GRAVITY
V = 60.0  # m/s, a slow approach speed
FIG1 = (-1.0, -0.5, 3.0 * math.pi / 4.0, 2.0)


def test_standard_gravity_value():
    assert G == 9.80665


@pytest.mark.parametrize("kappa_si", [1e-4, 2e-3, 0.05])
def test_left_turn_is_negative_roll(kappa_si):
    phi = bank_angle(kappa_si, V)
    assert phi < 0.0
    assert -math.pi / 2 < phi


@pytest.mark.parametrize("kappa_si", [-1e-4, -2e-3, -0.05])
def test_right_turn_is_positive_roll(kappa_si):
    phi = bank_angle(kappa_si, V)
    assert 0.0 < phi < math.pi / 2


def test_straight_flight_is_wings_level():
    assert bank_angle(0.0, V) == 0.0
    assert bank_rate(0.0, 0.0, V) == 0.0


def test_bank_angle_is_odd_in_curvature():
    kappa = np.linspace(-0.01, 0.01, 41)
    np.testing.assert_array_equal(bank_angle(-kappa, V), -bank_angle(kappa, V))


def test_tan_bank_is_kappa_v2_over_g():
    """Exact up to rounding of tan(atan(a)), whose relative error is a few ulp (1e-14 bound;
    measured <= 3e-15 up to |a| = 29, 88 degrees of bank)."""
    kappa = np.concatenate((np.linspace(-0.02, 0.02, 201), [1e-9, -3e-7]))
    for airspeed in (40.0, 70.0, 120.0):
        phi = bank_angle(kappa, airspeed)
        np.testing.assert_allclose(np.tan(-phi), kappa * airspeed**2 / G, rtol=1e-14, atol=1e-18)


def test_30_degree_bank_at_known_radius():
    """Textbook check: at V = 60 m/s a 30 degree bank turns on R = V**2 / (g tan 30) = 635.8 m."""
    radius = V**2 / (G * math.tan(math.radians(30.0)))
    assert radius == pytest.approx(635.83, abs=0.01)
    assert bank_angle(1.0 / radius, V) == pytest.approx(-math.radians(30.0), rel=1e-14)
    assert bank_angle(-1.0 / radius, V) == pytest.approx(math.radians(30.0), rel=1e-14)


def test_custom_gravity_is_used():
    assert math.tan(-bank_angle(0.01, 50.0, g=3.71)) == pytest.approx(0.01 * 2500.0 / 3.71, rel=1e-15)
    assert max_curvature(0.3, 50.0, g=3.71) == pytest.approx(3.71 * math.tan(0.3) / 2500.0, rel=1e-15)


@pytest.mark.parametrize("max_bank_deg", [5.0, 15.0, 25.0, 30.0, 45.0, 60.0])
@pytest.mark.parametrize("airspeed", [40.0, 70.0, 120.0])
def test_max_curvature_inverts_bank_angle(max_bank_deg, airspeed):
    max_bank = math.radians(max_bank_deg)
    kappa = max_curvature(max_bank, airspeed)
    assert kappa > 0.0
    assert kappa == pytest.approx(G * math.tan(max_bank) / airspeed**2, rel=1e-15)
    assert bank_angle(kappa, airspeed) == pytest.approx(-max_bank, rel=1e-14)  # left turn
    assert bank_angle(-kappa, airspeed) == pytest.approx(max_bank, rel=1e-14)  # right turn
    # monotone: a tighter turn needs more bank
    assert abs(bank_angle(1.01 * kappa, airspeed)) > max_bank > abs(bank_angle(0.99 * kappa, airspeed))


@functools.cache
def _fig1_si(nodes: int):
    """Fig. 1 solved on ``nodes`` intervals, converted to SI with a 1 km reference length."""
    res = solve_approach(*FIG1, nodes=nodes)
    assert res.converged
    sc = Scaling(length=1000.0)
    return res, sc.to_metres(res.r), sc.curvature_to_si(res.kappa), sc.curvature_rate_to_si(res.u)


def _bank_rate_fd_error(nodes: int) -> tuple[float, float]:
    """(max interior |V dphi/ds (central differences) - bank_rate|, max |bank_rate|)."""
    _res, s, kappa, u = _fig1_si(nodes)
    fd = V * np.gradient(bank_angle(kappa, V), s)
    exact = bank_rate(kappa, u, V)
    return float(np.abs(fd - exact)[1:-1].max()), float(np.abs(exact).max())


def test_bank_rate_is_v_times_bank_angle_derivative_along_a_solved_path():
    """Along Fig. 1 in SI (L = 1 km, ds = 20 m): central differences of the bank angle match
    bank_rate to O(ds**2) — from the difference quotient and from u = dkappa/dr holding only to
    O(h**2) on the trapezoidal grid. Measured 1.2e-3 of the peak rate (0.21 rad/s); bound 1e-2."""
    err, peak = _bank_rate_fd_error(100)
    assert peak > 0.1  # a real manoeuvre: 12 deg/s peak roll rate
    assert err <= 1e-2 * peak


def test_bank_rate_finite_difference_error_is_second_order():
    """The mismatch above is discretisation, not a wrong formula: it shrinks ~4x when N doubles."""
    ratio = _bank_rate_fd_error(100)[0] / _bank_rate_fd_error(200)[0]
    assert 3.0 <= ratio <= 5.0


def test_bank_rate_matches_derivative_of_an_exact_curvature_profile():
    """kappa(s) = k0 sin(s / 300 m): dphi/dt = V dphi/ds by high-resolution central differences
    (step 1e-3 m, truncation ~1e-12); bank_rate with u = dkappa/ds must agree to 1e-8 relative."""
    k0 = 4e-3
    s = np.linspace(0.0, 2000.0, 401)
    kappa = k0 * np.sin(s / 300.0)
    u = k0 / 300.0 * np.cos(s / 300.0)
    ds = 1e-3
    fd = V * (bank_angle(k0 * np.sin((s + ds) / 300.0), V) - bank_angle(k0 * np.sin((s - ds) / 300.0), V)) / (2 * ds)
    exact = bank_rate(kappa, u, V)
    np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-8 * np.abs(exact).max())
    # tightening a left turn (u > 0 while kappa > 0) rolls further left: negative rate
    assert exact[0] < 0.0


def test_scaling_round_trips():
    sc = Scaling(length=1234.5)
    x = np.array([-3.0, -0.25, 0.0, 1e-6, 2.5])
    np.testing.assert_allclose(sc.to_nondim_length(sc.to_metres(x)), x, rtol=1e-15, atol=0)
    np.testing.assert_allclose(sc.to_metres(sc.to_nondim_length(1000.0 * x)), 1000.0 * x, rtol=1e-15, atol=0)
    k = np.array([-4.0, 0.0, 0.3, 7.0])
    np.testing.assert_allclose(sc.curvature_to_nondim(sc.curvature_to_si(k)), k, rtol=1e-15, atol=0)
    assert sc.to_metres(1.0) == 1234.5
    assert sc.to_nondim_length(1234.5) == 1.0


def test_scaling_powers_of_length():
    """kappa ~ 1/L, u ~ 1/L**2, J ~ 1/L**3 (consistent with lengths ~ L)."""
    sc = Scaling(length=500.0)
    assert sc.curvature_to_si(2.0) == pytest.approx(1.0 / sc.to_metres(1.0 / 2.0), rel=1e-15)
    assert sc.curvature_rate_to_si(3.0) == pytest.approx(3.0 / 500.0**2, rel=1e-15)
    assert sc.cost_to_si(5.0) == pytest.approx(5.0 / 500.0**3, rel=1e-15)


def test_cost_in_si_is_the_si_integral_of_the_curvature_rate():
    """J_SI = int u_SI**2 / 2 ds over the path in metres equals cost_to_si(J)."""
    res, s, _kappa, u = _fig1_si(100)
    w = np.full(s.size, s[1] - s[0])
    w[[0, -1]] *= 0.5
    assert float(w @ (0.5 * u * u)) == pytest.approx(Scaling(length=1000.0).cost_to_si(res.cost), rel=1e-12)


@pytest.mark.parametrize("length", [0.0, -0.0, -1.0, -1e-300, math.nan, math.inf, -math.inf])
def test_scaling_rejects_non_positive_or_non_finite_length(length):
    with pytest.raises(ValueError, match="reference length"):
        Scaling(length=length)


def test_scaling_accepts_small_and_large_positive_lengths():
    assert Scaling(length=1e-3).to_metres(2.0) == pytest.approx(2e-3)
    assert Scaling(length=1e7).to_nondim_length(1e7) == 1.0
