"""Planning in the air mass: the runway as the air mass sees it, for an air path of a given length. No ROS import.

In a constant wind ``W`` (the air mass's velocity in ENU, m/s, "blowing toward", :class:`~.wind.Wind`) an
aircraft at horizontal true airspeed ``V_h = V cos(gamma)`` that has flown ``s`` m of air path has flown
for ``t = s / V_h``, whatever the path's shape. So the approach is planned in the air mass, where the
aircraft flies the paths of still air, and drifted onto the ground afterwards, exactly:

- flight time ``T = L / V_h`` for the air-path length L (the stabilised final included);
- the final air heading ``psi_aF = chi - asin(W_cross / V_h)`` (chi the runway course, ``W_cross``
  the wind to the left of it): the ground track is then the course;
- **the final** is a straight of ground length ``l_F`` on the centreline: it takes ``T_F = l_F / V_gF``
  (``V_gF`` the ground speed along the course) and ``L_F = V_h T_F`` of air path;
- **the air runway** (:func:`air_runway`): in the air mass the threshold is reached at time T, where it
  is at ``threshold - W T``; with the course ``psi_aF`` and the final ``L_F`` it is a runway as the
  planner knows it. The planner solves the still-air problem toward it unchanged (state: the ground
  position, which is the air-mass position at t = 0; the air heading), and only the part before the
  final point shifts with the wind: the final point is ``threshold - W T - L_F u(psi_aF)``;
- the ground path ``p_g(s) = p_a(s) + W s / V_h`` (:func:`to_ground`); the final drifts onto the
  centreline and ends at the threshold at time T;
- bank from the air path's curvature (the core's), REP-103: ``tan(phi) = -kappa_a V**2 / g``;
- the bound D is the one to the moving target: for each L exactly the Dubins length from the state
  to the air runway's final point; :func:`shortest_air_length` is the least L it allows.

In still air the air runway is the runway, and every plan is the still-air planner's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import homotopy_core as hc

from .frames import RunwayFrame
from .wind import Wind, ground_speed

MAX_WIND = 100.0
"""m/s: a wind beyond this is bad input, not weather."""
SHORTEST_ITERATIONS = 60
"""Most fixed-point steps of :func:`shortest_air_length` (each contracts by |W| / V_h)."""
SHORTEST_TOL = 1e-9
"""Relative tolerance of :func:`shortest_air_length`."""


def wind_reason(wind: Wind, airspeed: float) -> str:
    """Why no approach can be planned in this wind at horizontal airspeed ``airspeed`` (m/s), or ''."""
    if not (math.isfinite(wind.east) and math.isfinite(wind.north)):
        return f"non-finite wind ({wind.east}, {wind.north}) m/s"
    if wind.speed > MAX_WIND:
        return f"wind {wind.speed:.1f} m/s is beyond {MAX_WIND:g} m/s"
    if not airspeed > wind.speed:
        return f"wind {wind.speed:.1f} m/s is at or above the airspeed {airspeed:.1f} m/s: no ground track holds"
    return ""


@dataclass(frozen=True)
class AirRunway:
    """The runway as the air mass sees it for one air-path length (module docstring)."""

    frame: RunwayFrame
    """Threshold where the air mass has it at the arrival (``threshold - W T``, m ENU), course ``psi_aF``."""
    final: float
    """Air-path length L_F of the stabilised final (m)."""
    time: float
    """Flight time T to the threshold (s)."""


def air_runway(runway: RunwayFrame, wind: Wind, airspeed: float, length: float, final: float) -> AirRunway:
    """The air runway for an air path of ``length`` m (the final of ``final`` m of ground included) at
    horizontal airspeed ``airspeed`` m/s in ``wind`` (which :func:`wind_reason` allows). Still air: the
    runway itself."""
    if wind.east == 0.0 and wind.north == 0.0:
        return AirRunway(runway, final, length / airspeed)
    course, t = runway.course, length / airspeed
    drift = -math.asin(float(wind.cross(course)) / airspeed)
    final_air = final * airspeed / float(ground_speed(course, airspeed, wind))
    return AirRunway(RunwayFrame(runway.x - wind.east * t, runway.y - wind.north * t, course + drift), final_air, t)


def to_ground(x: np.ndarray, y: np.ndarray, arc: np.ndarray, wind: Wind, airspeed: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Air-mass ENU positions (m) after ``arc`` m of air path -> ground ENU: ``p_a + W arc / V_h``."""
    t = arc / airspeed
    return x + wind.east * t, y + wind.north * t


def to_air(x: np.ndarray, y: np.ndarray, arc: np.ndarray, wind: Wind, airspeed: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Ground ENU positions (m) after ``arc`` m of air path -> air-mass ENU (inverse of :func:`to_ground`)."""
    t = arc / airspeed
    return x - wind.east * t, y - wind.north * t


def shortest_air_length(runway: RunwayFrame, wind: Wind, airspeed: float, final: float, x: float, y: float,
                        heading: float, radius: float) -> float:
    """The least air-path length L (m) with L >= L_F + D(L): D the Dubins length (turn radius ``radius`` m)
    from the state (ENU ``x``, ``y`` m, air ``heading`` rad) to the final point of the air runway of L.

    A fixed point: L -> L_F + D(L) moves by at most |W| / V_h per m of L (the target moves at the wind),
    so it contracts from D in still air. NaN if it does not settle within :data:`SHORTEST_ITERATIONS`.
    """
    length = 0.0
    for _ in range(SHORTEST_ITERATIONS):
        air = air_runway(runway, wind, airspeed, length, final)
        xr, yr = air.frame.to_runway(x, y)
        nxt = air.final + hc.shortest_length(float(xr) + air.final, float(yr),
                                             float(air.frame.heading_to_runway(heading)), radius)
        if abs(nxt - length) <= SHORTEST_TOL * nxt:
            return nxt
        length = nxt
    return math.nan
