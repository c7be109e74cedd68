"""Frame maths in one place: the runway frame, angles, geodetic and NED frames, units.

Every conversion between frames that the guidance, the tools and the simulators need lives
here (as nav2's ``nav2_loopback_sim/utils.py`` holds the loopback simulator's), each next
to its inverse. No ROS import.

Frames (REP-103):

- **ENU** (the node's ``frame_id``): x east, y north, z up, in metres; headings are yaws
  counter-clockwise from east, in radians.
- **Runway frame**: origin at the threshold, +x along the landing course, +y to the left of
  it. It is the solver's terminal condition (the origin, heading 0).
- **NED** (JSBSim, most autopilots): x north, y east, z down; headings clockwise from north,
  so ``psi_ENU = pi/2 - psi_NED`` (the same formula both ways).
- **Geodetic**: WGS-84 latitude and longitude in degrees, height above the ellipsoid in
  metres. The local ENU frame is the tangent plane at a geodetic origin; its *level* variant
  (the simulators' ground is flat in it) measures z along the geodetic normal instead
  (:func:`enu_to_geodetic_level`). A direction in the local NED frame at a point (JSBSim's
  velocities, the wind) is rotated onto the ENU axes at the origin by :func:`ned_to_enu_at`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi
FOOT = 0.3048
"""Metres per international foot."""
WGS84_A = 6_378_137.0
"""WGS-84 semi-major axis (m)."""
WGS84_F = 1.0 / 298.257223563
"""WGS-84 flattening."""
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
"""WGS-84 first eccentricity squared."""


# ------------------------------------------------------------------------------ angles
def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) in [-pi, pi)."""
    return np.mod(np.add(a, math.pi), TWO_PI) - math.pi


def heading_ned_to_enu(psi: np.ndarray | float) -> np.ndarray | float:
    """ENU yaw (counter-clockwise from east) of a NED heading (clockwise from north); rad, not wrapped."""
    return 0.5 * math.pi - psi


def heading_enu_to_ned(psi: np.ndarray | float) -> np.ndarray | float:
    """NED heading (clockwise from north) of an ENU yaw; rad, not wrapped (inverse of heading_ned_to_enu)."""
    return 0.5 * math.pi - psi


def ned_to_enu(north: float, east: float, down: float) -> tuple[float, float, float]:
    """(east, north, up) of a NED vector."""
    return east, north, -down


def enu_to_ned(east: float, north: float, up: float) -> tuple[float, float, float]:
    """(north, east, down) of an ENU vector (inverse of ned_to_enu)."""
    return north, east, -up


def feet_to_metres(feet: np.ndarray | float) -> np.ndarray | float:
    return feet * FOOT


def metres_to_feet(metres: np.ndarray | float) -> np.ndarray | float:
    return metres / FOOT


# ------------------------------------------------------------------------------ runway frame
@dataclass(frozen=True)
class RunwayFrame:
    """The runway frame in an ENU frame: threshold (x, y) [m] and landing course [rad, ENU yaw]."""

    x: float = 0.0
    y: float = 0.0
    course: float = 0.0

    def to_runway(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """ENU point(s) -> runway frame (along the course, to its left), m."""
        c, n = math.cos(self.course), math.sin(self.course)
        dx, dy = np.subtract(x, self.x), np.subtract(y, self.y)
        return c * dx + n * dy, -n * dx + c * dy

    def to_enu(self, xr: np.ndarray | float, yr: np.ndarray | float) -> tuple:
        """Runway-frame point(s) -> ENU, m (inverse of to_runway)."""
        c, n = math.cos(self.course), math.sin(self.course)
        return self.x + np.multiply(c, xr) - np.multiply(n, yr), self.y + np.multiply(n, xr) + np.multiply(c, yr)

    def heading_to_runway(self, heading: np.ndarray | float) -> np.ndarray | float:
        """ENU yaw -> runway-frame heading, rad (not wrapped: the solver's 2 pi branch is chosen later)."""
        return np.subtract(heading, self.course)

    def heading_to_enu(self, heading: np.ndarray | float) -> np.ndarray | float:
        """Runway-frame heading -> ENU yaw, wrapped to [-pi, pi) (inverse of heading_to_runway)."""
        return wrap_angle(np.add(heading, self.course))


# ------------------------------------------------------------------------------ polylines
def polyline_progress(px: np.ndarray, py: np.ndarray, arc: np.ndarray, x: float, y: float) -> tuple[float, float]:
    """Projection of (x, y) on the polyline (px, py): (arc length there, distance to it).

    Parameters
    ----------
    px, py : ndarray, shape (n,)
        Vertices, n >= 2.
    arc : ndarray, shape (n,)
        Arc length at each vertex.
    x, y : float
    """
    ex, ey = np.diff(px), np.diff(py)
    seg2 = ex * ex + ey * ey
    t = np.clip(((x - px[:-1]) * ex + (y - py[:-1]) * ey) / np.where(seg2 > 0, seg2, 1.0), 0.0, 1.0)
    qx, qy = px[:-1] + t * ex, py[:-1] + t * ey
    d2 = (qx - x) ** 2 + (qy - y) ** 2
    i = int(np.argmin(d2))
    return float(arc[i] + t[i] * (arc[i + 1] - arc[i])), float(math.sqrt(d2[i]))


# ------------------------------------------------------------------------------ geodetic
@dataclass(frozen=True)
class GeodeticPoint:
    """WGS-84 latitude and longitude (deg) and height above the ellipsoid (m)."""

    latitude: float
    longitude: float
    height: float = 0.0


def geodetic_to_ecef(p: GeodeticPoint) -> np.ndarray:
    """Earth-centred, Earth-fixed position (m), shape (3,)."""
    lat, lon = math.radians(p.latitude), math.radians(p.longitude)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
    r = (n + p.height) * math.cos(lat)
    return np.array([r * math.cos(lon), r * math.sin(lon), (n * (1.0 - WGS84_E2) + p.height) * math.sin(lat)])


def ecef_to_geodetic(xyz: np.ndarray) -> GeodeticPoint:
    """Inverse of geodetic_to_ecef (Bowring's iteration, converged to well below a millimetre)."""
    x, y, z = (float(v) for v in xyz)
    lon = math.atan2(y, x)
    r = math.hypot(x, y)
    lat = math.atan2(z, r * (1.0 - WGS84_E2))
    for _ in range(6):
        n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
        lat = math.atan2(z + WGS84_E2 * n * math.sin(lat), r)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
    polar = abs(lat) >= math.radians(80.0)  # cos(lat) -> 0: take the height from z instead
    height = z / math.sin(lat) - n * (1.0 - WGS84_E2) if polar else r / math.cos(lat) - n
    return GeodeticPoint(math.degrees(lat), math.degrees(lon), height)


def _enu_rotation(origin: GeodeticPoint) -> np.ndarray:
    """Rows: the east, north and up unit vectors of the tangent plane at ``origin`` in ECEF."""
    lat, lon = math.radians(origin.latitude), math.radians(origin.longitude)
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    return np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])


def geodetic_to_enu(p: GeodeticPoint, origin: GeodeticPoint) -> tuple[float, float, float]:
    """(east, north, up) in metres of ``p`` in the local tangent plane at ``origin``."""
    d = geodetic_to_ecef(p) - geodetic_to_ecef(origin)
    east, north, up = _enu_rotation(origin) @ d
    return float(east), float(north), float(up)


def enu_to_geodetic(east: float, north: float, up: float, origin: GeodeticPoint) -> GeodeticPoint:
    """The geodetic point at (east, north, up) of the tangent plane at ``origin`` (inverse of geodetic_to_enu)."""
    d = _enu_rotation(origin).T @ np.array([east, north, up])
    return ecef_to_geodetic(geodetic_to_ecef(origin) + d)


def ned_to_enu_at(north: float, east: float, down: float, p: GeodeticPoint,
                  origin: GeodeticPoint) -> tuple[float, float, float]:
    """A vector in the local NED frame at ``p`` -> (east, north, up) on the ENU axes of the tangent
    plane at ``origin`` (the two frames differ by the meridian convergence and the Earth's curvature)."""
    e, n, u = _enu_rotation(origin) @ (_enu_rotation(p).T @ np.array([east, north, -down]))
    return float(e), float(n), float(u)


def enu_to_ned_at(east: float, north: float, up: float, p: GeodeticPoint,
                  origin: GeodeticPoint) -> tuple[float, float, float]:
    """A vector on the ENU axes at ``origin`` -> (north, east, down) in the local NED frame at ``p``
    (inverse of ned_to_enu_at)."""
    e, n, u = _enu_rotation(p) @ (_enu_rotation(origin).T @ np.array([east, north, up]))
    return float(n), float(e), float(-u)


def enu_to_geodetic_level(x: float, y: float, z: float, origin: GeodeticPoint) -> GeodeticPoint:
    """The geodetic point of the *level* ENU point (x, y, z): on the geodetic normal through the
    tangent-plane point (x, y, 0) at ``origin``, at height ``origin.height + z`` above the ellipsoid.

    So the ground at height z is flat in (x, y, z), as the planner assumes, instead of falling
    away from the tangent plane (7.8 m at 10 km).
    """
    foot = enu_to_geodetic(x, y, 0.0, origin)
    return GeodeticPoint(foot.latitude, foot.longitude, origin.height + z)


def geodetic_to_enu_level(p: GeodeticPoint, origin: GeodeticPoint) -> tuple[float, float, float]:
    """(x, y, z) of ``p`` in the level ENU frame at ``origin`` (inverse of enu_to_geodetic_level):
    where p's geodetic normal meets the tangent plane, and p's height above the origin's datum."""
    a = geodetic_to_enu(GeodeticPoint(p.latitude, p.longitude, origin.height), origin)
    b = geodetic_to_enu(GeodeticPoint(p.latitude, p.longitude, origin.height + 1.0), origin)
    s = -a[2] / (b[2] - a[2])  # the normal is linear in height: a + s (b - a) has up = 0
    return a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), p.height - origin.height


def true_heading_to_course(heading_deg: float) -> float:
    """ENU yaw (rad, counter-clockwise from east, wrapped) of a true heading in degrees (clockwise from north)."""
    return float(wrap_angle(heading_ned_to_enu(math.radians(heading_deg))))


def course_to_true_heading(course: float) -> float:
    """True heading in degrees [0, 360) of an ENU yaw in rad (inverse of true_heading_to_course)."""
    return math.degrees(heading_enu_to_ned(course)) % 360.0


COURSE_BASELINE = 1000.0
"""Length (m) of the runway-direction segment that runway_course_in_frame carries into the frame."""


def runway_course_in_frame(threshold: GeodeticPoint, heading_deg: float, origin: GeodeticPoint) -> float:
    """ENU yaw (rad, wrapped) in the tangent plane at ``origin`` of a true heading at ``threshold``.

    North at the threshold is not north at the origin (meridians converge: about 0.1 deg per
    10 km at 45 deg latitude), so the direction is carried as a segment: a point
    COURSE_BASELINE metres along the heading in the threshold's own tangent plane, converted to
    the origin's frame with the threshold.
    """
    psi = true_heading_to_course(heading_deg)
    ahead = enu_to_geodetic(COURSE_BASELINE * math.cos(psi), COURSE_BASELINE * math.sin(psi), 0.0, threshold)
    e0, n0, _ = geodetic_to_enu(threshold, origin)
    e1, n1, _ = geodetic_to_enu(ahead, origin)
    return math.atan2(n1 - n0, e1 - e0)
