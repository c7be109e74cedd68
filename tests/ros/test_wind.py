"""homotopy_guidance.wind: the wind triangle both ways, and the point mass turning in a wind. No ROS needed."""

import itertools
import math

import numpy as np
import pytest

import homotopy_core as hc
from homotopy_guidance.aircraft import Environment, InitialState, PointMass, PointMassParameters
from homotopy_guidance.wind import (
    Wind,
    WindFilter,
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


def test_the_wind_filter_gives_the_mean_wind_and_the_gusts_rms():
    rng = np.random.default_rng(1)
    f = WindFilter(20.0)
    f.update(0.0, 5.0, -2.0)
    assert f.mean == Wind(5.0, -2.0) and f.rms == 0.0  # the first sample: no lag at the start
    for k in range(1, 4000):  # 400 s at 10 Hz of 3 m/s rms white gusts on (5, -2)
        f.update(0.1 * k, 5.0 + 3.0 * rng.standard_normal(), -2.0 + 3.0 * rng.standard_normal())
    assert abs(f.mean.east - 5.0) < 0.5 and abs(f.mean.north + 2.0) < 0.5
    assert f.rms == pytest.approx(3.0, rel=0.1)
    f.update(0.1, 50.0, 50.0)  # not after the last: left out
    assert abs(f.mean.east - 5.0) < 0.5
    noisy = WindFilter(20.0)  # the estimate's own noise, as its covariance reports it, is not gusts
    for k in range(4000):
        noisy.update(0.1 * k, 5.0 + 0.8 * rng.standard_normal(), -2.0 + 0.8 * rng.standard_normal(), 0.8)
    assert noisy.rms < 0.3
    latest = WindFilter(0.0)
    for k, (e, n) in enumerate(((1.0, 2.0), (3.0, -4.0))):
        latest.update(float(k), e, n)
    assert latest.mean == Wind(3.0, -4.0) and latest.rms == 0.0


def test_the_point_mass_trades_a_gusts_speed_change_for_height():
    """Wings level in gusts: its energy height, less the air mass's work the wind it reports gives (the glide
    estimate's correction), falls at exactly the glide's rate."""
    from homotopy_guidance.aircraft import Gusts
    from homotopy_guidance.glide_estimate import GlideSample, air_mass_lift

    aircraft = PointMass(PointMassParameters(airspeed=40.0, glide_ratio=10.0, induced_share=0.5))
    s = aircraft.reset(InitialState(0.0, 0.0, 800.0, 0.0, 40.0), Environment(gusts=Gusts(3.0, 7)))
    samples = []
    for _ in range(600):
        samples.append(GlideSample(s.t, s.x, s.y, s.z, s.airspeed, s.bank, s.heading,
                                   (s.wind_east, s.wind_north, s.wind_up)))
        s = aircraft.step(0.0, 0.0, 0.05)
    lift = np.cumsum([0.0] + [air_mass_lift(a, b) for a, b in itertools.pairwise(samples)])
    drop = samples[0].height - (np.array([p.height for p in samples]) - lift)
    expected = 40.0 * np.array([p.t for p in samples]) * math.sin(math.atan(0.1))
    assert np.ptp(np.array([p.height for p in samples]) - (800.0 - expected)) > 5.0  # the gusts move it
    assert np.max(np.abs(drop - expected)) < 2.0
