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
    enu_to_ned,
    feet_to_metres,
    geodetic_to_ecef,
    geodetic_to_enu,
    heading_enu_to_ned,
    heading_ned_to_enu,
    metres_to_feet,
    ned_to_enu,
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
