"""homotopy_guidance.wind: the wind triangle both ways, and the point mass turning in a wind. No ROS needed."""

import math

import numpy as np
import pytest

import homotopy_core as hc
from homotopy_guidance.aircraft import Environment, InitialState, PointMass, PointMassParameters
from homotopy_guidance.wind import (
    Wind,
    air_curvature,
    air_heading,
    air_velocity,
    ground_curvature,
    ground_speed,
    ground_track,
    ground_velocity,
)

V = 55.0


# ------------------------------------------------------------------------------ conversions both ways
WINDS = [Wind(0.0, 0.0), Wind(12.0, -5.0), Wind(-20.0, 30.0), Wind(0.0, -44.0)]


@pytest.mark.parametrize("wind", WINDS)
def test_every_conversion_has_its_inverse(wind):
    rng = np.random.default_rng(5)
    psi = rng.uniform(-4.0, 4.0, 200)
    va = rng.uniform(46.0, 70.0, 200)
    track = ground_track(psi, va, wind)
    assert np.allclose(air_heading(track, va, wind), psi, rtol=0.0, atol=1e-12)
    assert np.all(np.abs(track - psi) < math.pi / 2)
    gs, chi = ground_velocity(va, psi, wind)
    assert np.allclose(chi, track, atol=1e-14) and np.allclose(gs, ground_speed(track, va, wind), rtol=1e-12)
    back = air_velocity(gs, chi, wind)
    assert np.allclose(back[0], va, rtol=1e-13) and np.allclose(back[1], psi, rtol=0.0, atol=1e-12)
    kappa = rng.uniform(-0.003, 0.003, 200)
    assert np.allclose(air_curvature(ground_curvature(kappa, psi, va, wind), track, va, wind), kappa, rtol=1e-11)


def test_the_odometry_airspeed_is_the_air_velocity_norm_not_the_ground_speed():
    wind = Wind(8.0, -6.0)  # 10 m/s
    gs, chi = 60.0, 0.4
    va, psi = air_velocity(gs, chi, wind)
    ve, vn = gs * math.cos(chi) - wind.east, gs * math.sin(chi) - wind.north
    assert va == pytest.approx(math.hypot(ve, vn), rel=1e-15) and psi == pytest.approx(math.atan2(vn, ve), abs=1e-15)
    assert air_heading(chi, va, wind) == pytest.approx(psi, abs=1e-14)  # the AircraftState way, from the TAS


def test_ground_curvature_is_the_point_mass_turning_in_the_wind():
    """A constant bank in a 15 m/s wind: the ground track's curvature (finite differences of the flown
    positions) is ground_curvature of the air curvature of that bank, and air_curvature gives it back."""
    wind, bank, dt = Wind(-15.0, 4.0), math.radians(-20.0), 0.01
    aircraft = PointMass(PointMassParameters(airspeed=V, bank_lag=0.3, max_roll_rate=1.0))
    s = aircraft.reset(InitialState(0.0, 0.0, 500.0, 1.0, V, bank), Environment(wind_east=wind.east,
                                                                                 wind_north=wind.north))
    xy = [(s.x, s.y, s.heading)]
    for _ in range(6000):
        s = aircraft.step(bank, 0.0, dt)
        xy.append((s.x, s.y, s.heading))
    x, y, track = np.array(xy).T
    vx, vy, ax, ay = np.gradient(x, dt), np.gradient(y, dt), np.gradient(np.gradient(x, dt), dt), \
        np.gradient(np.gradient(y, dt), dt)
    measured = ((vx * ay - vy * ax) / np.hypot(vx, vy) ** 3)[5:-5]
    kappa_a = hc.curvature_from_bank(bank, V)
    assert kappa_a > 0.0  # left wing down: a left turn
    predicted = ground_curvature(kappa_a, air_heading(track, V, wind), V, wind)[5:-5]
    assert np.allclose(measured, predicted, rtol=1e-5) and np.ptp(predicted) > 0.5 * np.mean(predicted)
    assert np.allclose(air_curvature(measured, track[5:-5], V, wind), kappa_a, rtol=1e-5)


def test_no_heading_makes_good_a_track_the_wind_does_not_allow():
    with pytest.raises(ValueError, match="no heading makes good"):
        air_heading(0.0, 20.0, Wind(0.0, 25.0))
    with pytest.raises(ValueError, match="no heading makes good"):
        air_heading(0.0, 20.0, Wind(-21.0, 0.0))  # blown backwards
