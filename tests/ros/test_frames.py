"""The frames module (homotopy_guidance.frames, no ROS): each conversion against its inverse and known values."""

import math

import numpy as np
import pytest

from homotopy_guidance.frames import (
    FOOT,
    GeodeticPoint,
    RunwayFrame,
    course_to_true_heading,
    ecef_to_geodetic,
    enu_to_geodetic,
    enu_to_geodetic_level,
    enu_to_ned,
    enu_to_ned_at,
    feet_to_metres,
    geodetic_to_ecef,
    geodetic_to_enu,
    geodetic_to_enu_level,
    heading_enu_to_ned,
    heading_ned_to_enu,
    metres_to_feet,
    ned_to_enu,
    ned_to_enu_at,
    polyline_progress,
    runway_course_in_frame,
    true_heading_to_course,
    wrap_angle,
)


def test_wrap_angle():
    a = np.array([-3 * math.pi, -math.pi, 0.0, math.pi, 2.5 * math.pi])
    assert np.allclose(wrap_angle(a), [-math.pi, -math.pi, 0.0, -math.pi, 0.5 * math.pi])
    assert all(-math.pi <= wrap_angle(x) < math.pi for x in np.linspace(-20, 20, 101))


def test_runway_frame_both_ways():
    runway = RunwayFrame(1000.0, -500.0, 0.5)
    along, left = runway.to_runway(1000.0 + 100 * math.cos(0.5), -500.0 + 100 * math.sin(0.5))
    assert math.isclose(along, 100.0) and abs(left) < 1e-12
    xs, ys = np.array([3.0, -7.0, 1e4]), np.array([2.0, 5.0, -3e3])
    assert np.allclose(runway.to_enu(*runway.to_runway(xs, ys)), (xs, ys))
    assert math.isclose(runway.heading_to_runway(0.7), 0.2)
    assert math.isclose(runway.heading_to_enu(runway.heading_to_runway(3.0)), 3.0)


def test_ned_enu_headings_and_vectors():
    for ned_deg, enu_deg in ((0.0, 90.0), (90.0, 0.0), (180.0, -90.0), (270.0, 180.0)):  # N, E, S, W
        difference = wrap_angle(heading_ned_to_enu(math.radians(ned_deg)) - math.radians(enu_deg))
        assert abs(difference) < 1e-12, (ned_deg, enu_deg)
    assert math.isclose(heading_enu_to_ned(heading_ned_to_enu(1.234)), 1.234)
    assert ned_to_enu(1.0, 2.0, 3.0) == (2.0, 1.0, -3.0) and enu_to_ned(*ned_to_enu(1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)
    assert math.isclose(true_heading_to_course(90.0), 0.0, abs_tol=1e-15)  # east
    assert math.isclose(true_heading_to_course(0.0), math.pi / 2)  # north
    assert math.isclose(course_to_true_heading(true_heading_to_course(283.5)), 283.5)
    assert math.isclose(feet_to_metres(1000.0), 304.8) and math.isclose(metres_to_feet(FOOT), 1.0)


@pytest.mark.parametrize("point", [GeodeticPoint(0.0, 0.0, 0.0), GeodeticPoint(47.46, 8.55, 432.0),
                                   GeodeticPoint(-33.9, 151.2, -20.0), GeodeticPoint(89.5, -120.0, 1000.0)])
def test_geodetic_ecef_round_trip(point):
    back = ecef_to_geodetic(geodetic_to_ecef(point))
    assert math.isclose(back.latitude, point.latitude, abs_tol=1e-10)
    assert math.isclose(back.longitude, point.longitude, abs_tol=1e-10)
    assert math.isclose(back.height, point.height, abs_tol=1e-5)


def test_geodetic_enu_known_values_and_inverse():
    origin = GeodeticPoint(45.0, 7.0, 200.0)
    north_1km = GeodeticPoint(45.0 + 1000.0 / 111_131.745, 7.0, 200.0)  # a degree of latitude is 111.13 km at 45 deg
    e, n, u = geodetic_to_enu(north_1km, origin)
    assert abs(e) < 1e-6 and math.isclose(n, 1000.0, abs_tol=0.5) and -0.2 < u < 0.0  # the Earth curves away
    for east, north, up in ((1500.0, -800.0, 30.0), (-12000.0, 9000.0, 500.0)):
        back = geodetic_to_enu(enu_to_geodetic(east, north, up, origin), origin)
        assert np.allclose(back, (east, north, up), atol=1e-6)


def test_runway_course_carries_the_convergence_of_meridians():
    origin = GeodeticPoint(47.0, 8.0)
    assert math.isclose(runway_course_in_frame(origin, 90.0, origin), 0.0, abs_tol=1e-9)
    east = GeodeticPoint(47.0, 8.2)  # 15 km east: north there is turned by ~dlon sin(lat) = 0.146 deg
    course = runway_course_in_frame(east, 90.0, origin)
    assert math.isclose(math.degrees(course), 0.2 * math.sin(math.radians(47.0)), rel_tol=0.02)


def test_polyline_progress():
    px, py = np.array([0.0, 100.0, 100.0]), np.array([0.0, 0.0, 50.0])
    arc = np.array([0.0, 100.0, 150.0])
    assert polyline_progress(px, py, arc, 40.0, 3.0) == (40.0, 3.0)
    s, d = polyline_progress(px, py, arc, 104.0, 20.0)
    assert math.isclose(s, 120.0) and math.isclose(d, 4.0)
    assert polyline_progress(px, py, arc, -10.0, 0.0) == (0.0, 10.0)


# ------------------------------------------------------------------------------ level ENU, NED at a point
MID_LATITUDE = GeodeticPoint(47.0, 8.0, 50.0)
"""An ENU origin where the meridian convergence and the ellipsoid both matter."""


@pytest.mark.parametrize(("x", "y", "z"), [(0.0, 0.0, 0.0), (-2000.0, 1500.0, 900.0), (30000.0, -20000.0, 3000.0)])
def test_level_enu_round_trip_and_flat_ground(x, y, z):
    p = enu_to_geodetic_level(x, y, z, MID_LATITUDE)
    assert p.height == pytest.approx(MID_LATITUDE.height + z, abs=1e-9)
    assert np.allclose(geodetic_to_enu_level(p, MID_LATITUDE), (x, y, z), atol=1e-6)
    # (x, y) is where the point's normal meets the tangent plane: the same for any height
    assert np.allclose(geodetic_to_enu_level(GeodeticPoint(p.latitude, p.longitude, 0.0), MID_LATITUDE)[:2],
                       (x, y), atol=1e-6)


def test_level_enu_differs_from_the_tangent_plane_by_the_curvature():
    """10 km east at height 0 (level): the tangent plane's up is ~d^2 / 2R = 7.8 m below it."""
    p = enu_to_geodetic_level(10000.0, 0.0, 0.0, MID_LATITUDE)
    _, _, up = geodetic_to_enu(p, MID_LATITUDE)
    assert -8.2 < up < -7.5


def test_ned_at_a_point_and_the_enu_axes_at_the_origin():
    n, e, d = enu_to_ned_at(3.0, 4.0, 5.0, MID_LATITUDE, MID_LATITUDE)  # at the origin: the axis swap
    assert np.allclose((n, e, d), (4.0, 3.0, -5.0)) and np.allclose((n, e, d), enu_to_ned(3.0, 4.0, 5.0))
    far = enu_to_geodetic_level(10000.0, 0.0, 0.0, MID_LATITUDE)
    for v in ((1.0, 2.0, 0.5), (0.0, 0.0, 1.0), (-3.0, 7.0, -2.0)):
        assert np.allclose(ned_to_enu_at(*enu_to_ned_at(*v, far, MID_LATITUDE), far, MID_LATITUDE), v, atol=1e-12)
    # north at 10 km east is turned by the meridian convergence, dlon sin(lat) (0.096 deg)
    e, n, _ = ned_to_enu_at(1.0, 0.0, 0.0, far, MID_LATITUDE)
    convergence = math.degrees(math.atan2(-e, n))
    dlon = far.longitude - MID_LATITUDE.longitude
    assert convergence == pytest.approx(dlon * math.sin(math.radians(47.0)), rel=0.01)
    assert math.isclose(math.hypot(e, n), 1.0, rel_tol=1e-4)


def test_a_ned_track_is_an_enu_heading():
    """psi_ENU = pi/2 - psi_NED for a velocity read in NED at the origin (JSBSim's track)."""
    for chi_ned in (0.0, 0.7, 2.5, -1.2):
        e, n, _ = ned_to_enu_at(math.cos(chi_ned), math.sin(chi_ned), 0.0, MID_LATITUDE, MID_LATITUDE)
        assert abs(wrap_angle(math.atan2(n, e) - heading_ned_to_enu(chi_ned))) < 1e-12
