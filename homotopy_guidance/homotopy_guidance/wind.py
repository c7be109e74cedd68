"""Wind: the air mass's velocity and the wind triangle, both ways. No ROS import.

A constant wind ``W`` is the air mass's velocity in ENU (m/s, "blowing toward", as MAVROS's
``/mavros/wind_estimation``). An aircraft flies in the air mass at its true airspeed and air
heading psi (ENU yaw, REP-103); over the ground it moves at ``v_g = v_a + W`` along its ground
track chi. With ``W_cross = -W_E sin(chi) + W_N cos(chi)`` (the wind to the left of chi) and
``W_along = W_E cos(chi) + W_N sin(chi)``:

- the air heading that makes good the track chi is ``chi - asin(W_cross / V)`` and the ground speed
  along it ``sqrt(V**2 - W_cross**2) + W_along`` (:func:`air_heading`, :func:`ground_speed`;
  inverse: :func:`ground_track`);
- an ``Odometry`` ground velocity gives the air velocity ``v_a = v_g - W``
  (:func:`air_velocity`; inverse: :func:`ground_velocity`);
- an air path of curvature kappa (the bank's, ``tan(phi) = -kappa V**2 / g``) has over the ground the
  curvature ``V**2 kappa (V + W_along(psi)) / |v_g|**3`` (:func:`ground_curvature`; inverse:
  :func:`air_curvature`).

The simulator's aircraft fly in the wind with these (:mod:`homotopy_guidance.aircraft`,
:mod:`homotopy_guidance.jsbsim_aircraft`); the planner plans in the air mass with them
(:mod:`homotopy_guidance.air_path`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Values = np.ndarray | float
"""A float or an array of floats (the functions broadcast)."""


@dataclass(frozen=True)
class Wind:
    """The air mass's velocity (m/s, ENU, blowing toward)."""

    east: float = 0.0
    north: float = 0.0

    @property
    def speed(self) -> float:
        """|W| (m/s)."""
        return math.hypot(self.east, self.north)

    def along(self, course: Values) -> Values:
        """The wind's component along ``course`` (ENU yaw, rad), m/s: positive a tailwind."""
        return self.east * np.cos(course) + self.north * np.sin(course)

    def cross(self, course: Values) -> Values:
        """The wind's component to the left of ``course`` (ENU yaw, rad), m/s."""
        return -self.east * np.sin(course) + self.north * np.cos(course)


# ------------------------------------------------------------------------------ the wind triangle
def air_heading(track: Values, airspeed: Values, wind: Wind) -> Values:
    """The air heading (rad, on the branch of ``track``) that makes good the ground ``track`` at the
    horizontal airspeed ``airspeed`` (m/s): ``chi - asin(W_cross / V_h)``.

    ValueError if no heading does (a crosswind at or above the airspeed, or a headwind that blows the
    aircraft backwards). Inverse of :func:`ground_track`.
    """
    cross = wind.cross(track)
    ratio = np.divide(cross, airspeed)
    ok = np.abs(ratio) < 1.0
    if np.all(ok):
        ok = np.sqrt(np.square(airspeed) - np.square(cross)) + wind.along(track) > 0.0
    if not np.all(ok):
        raise ValueError(f"wind ({wind.east}, {wind.north}) m/s (east, north): no heading makes good the track "
                         f"{track} rad at {airspeed} m/s")
    return track - np.arcsin(ratio)


def ground_track(heading: Values, airspeed: Values, wind: Wind) -> Values:
    """The ground track (rad, within pi of ``heading``) of the air velocity at ``heading`` plus the wind
    (inverse of :func:`air_heading`)."""
    return ground_velocity(airspeed, heading, wind)[1]


def ground_speed(track: Values, airspeed: Values, wind: Wind) -> Values:
    """Ground speed (m/s) along ``track`` when the air heading makes it good (:func:`air_heading`):
    ``sqrt(V_h**2 - W_cross**2) + W_along``."""
    return np.sqrt(np.square(airspeed) - np.square(wind.cross(track))) + wind.along(track)


def air_velocity(speed: Values, track: Values, wind: Wind) -> tuple[Values, Values]:
    """(airspeed m/s, air heading rad within pi of the track) of the ground velocity ``speed`` along
    ``track`` (an ``Odometry`` twist): ``v_a = v_g - W``. Inverse of :func:`ground_velocity`."""
    along, left = np.subtract(speed, wind.along(track)), -wind.cross(track)
    return np.hypot(along, left), track + np.arctan2(left, along)


def ground_velocity(airspeed: Values, heading: Values, wind: Wind) -> tuple[Values, Values]:
    """(ground speed m/s, ground track rad within pi of the heading) of the air velocity ``airspeed`` at
    ``heading``: ``v_g = v_a + W``. Inverse of :func:`air_velocity`."""
    along, left = np.add(airspeed, wind.along(heading)), wind.cross(heading)
    return np.hypot(along, left), heading + np.arctan2(left, along)


def ground_curvature(kappa: Values, heading: Values, airspeed: Values, wind: Wind) -> Values:
    """Curvature (1/m, > 0 left) of the ground track of an air path of curvature ``kappa`` flown at
    ``heading`` and horizontal airspeed ``airspeed``: ``V**2 kappa (V + W_along(psi)) / |v_g|**3``.
    Inverse of :func:`air_curvature`."""
    gs, _ = ground_velocity(airspeed, heading, wind)
    return np.square(airspeed) * np.multiply(kappa, np.add(airspeed, wind.along(heading))) / gs**3


def air_curvature(kappa: Values, track: Values, airspeed: Values, wind: Wind) -> Values:
    """Curvature (1/m) of the air path whose ground track, at ``track``, has curvature ``kappa``: the
    air-relative curvature that sets the bank, ``tan(phi) = -kappa_a V**2 / g`` (REP-103,
    :func:`homotopy_core.bank_angle`). ValueError as :func:`air_heading`. Inverse of :func:`ground_curvature`."""
    heading = air_heading(track, airspeed, wind)
    gs = ground_speed(track, airspeed, wind)
    return np.multiply(kappa, gs**3) / (np.square(airspeed) * np.add(airspeed, wind.along(heading)))


@dataclass(frozen=True)
class WindSample:
    """The wind the node is given (topic ``wind``): stamp (s), the air mass's velocity (m/s, ENU, blowing
    toward) and the 1-sigma of its noise (m/s)."""

    stamp: float
    east: float
    north: float
    up: float
    sigma: float = 0.0


class WindFilter:
    """The mean wind and the gusts' rms from a stream of wind samples: a first-order filter of time constant
    ``time_constant`` (s) on the wind, and the same weights on its scatter about that mean (the
    exponentially weighted variance, ``var <- (1 - a) (var + a |W - mean|**2)``, a = 1 - exp(-dt / tau)).

    The planner assumes a constant wind: it plans in the mean, and the scatter, less the estimate's own
    noise (each sample's reported 1-sigma, weighted alike), is the gusts' rms, each horizontal
    component's (``sqrt(var / 2 - sigma**2)``, at least 0). The first sample sets the mean (no lag at
    the start); ``time_constant`` 0 keeps the latest sample (rms 0). A sample not after the last is left out.
    """

    def __init__(self, time_constant: float) -> None:
        self.time_constant = time_constant
        self.mean: Wind | None = None
        """The mean wind (None before a sample)."""
        self.variance = 0.0
        """m**2/s**2: E|W - mean|**2 (both horizontal components)."""
        self.noise = 0.0
        """m**2/s**2: the samples' reported noise variance, per component, weighted as the variance."""
        self._stamp = -math.inf

    @property
    def rms(self) -> float:
        """The gusts' rms, per horizontal component (m/s)."""
        return math.sqrt(max(0.5 * self.variance - self.noise, 0.0))

    def update(self, stamp: float, east: float, north: float, sigma: float = 0.0) -> None:
        """Add the wind sample of time ``stamp`` (s): east, north (m/s) and its reported 1-sigma noise (m/s)."""
        if stamp <= self._stamp:
            return
        dt, self._stamp = stamp - self._stamp, stamp
        if self.mean is None or self.time_constant <= 0.0:
            self.mean, self.variance, self.noise = Wind(east, north), 0.0, sigma * sigma
            return
        a = 1.0 - math.exp(-dt / self.time_constant)
        self.noise += a * (sigma * sigma - self.noise)
        d_east, d_north = east - self.mean.east, north - self.mean.north
        self.mean = Wind(self.mean.east + a * d_east, self.mean.north + a * d_north)
        self.variance = (1.0 - a) * (self.variance + a * (d_east * d_east + d_north * d_north))
