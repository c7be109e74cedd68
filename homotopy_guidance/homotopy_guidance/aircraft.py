"""Aircraft models the closed-loop simulator flies: bank command in, flight state out.

The simulator (:mod:`homotopy_guidance.sim`) owns the clock and the DDS link; a model only
advances its own dynamics. Every model implements :class:`Aircraft`:

- ``reset(start, env)`` puts the aircraft in the initial state (ENU frame of the runway
  parameters) and returns the :class:`FlightState` at t = 0;
- ``step(bank_command, bank_rate, dt)`` holds the command (REP-103 bank in rad and its rate
  feed-forward in rad/s, as in ``BankCommand``) for ``dt`` seconds and returns the new state.

:class:`PointMass` is the fast default (seed Eq. 1-6); a JSBSim model stands behind the same
interface for real flight dynamics.

Point mass (in the ENU frame): constant airspeed ``V`` (dV/dt = 0, thrust balancing drag, or
the engine-out glide), constant flight-path angle ``gamma`` (0 in level flight;
``-atan(1 / glide_ratio)`` when gliding), lift balancing weight (dgamma/dt = 0 in Eq. 2,
L cos(phi) = m g cos(gamma)), which turns Eq. 3 into dpsi/dt = -g tan(phi) / V with the
REP-103 sign (phi > 0 right wing down, a clockwise turn, so psi decreases). Eq. 4-6 move the
aircraft: dx/dt = V cos(gamma) cos(psi), dy/dt = V cos(gamma) sin(psi), dz/dt = V sin(gamma).
The bank follows the command through a first-order lag with a roll-rate limit, the
autopilot's roll loop using the command's rate feed-forward: dphi/dt = clip(p_ff + (phi_cmd -
phi) / tau, -p_max, p_max). It has no bank limiter of its own. Integration is RK4 with the
command held over a step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from homotopy_core import STANDARD_GRAVITY as G

from .frames import GeodeticPoint


@dataclass(frozen=True)
class InitialState:
    """Where a flight starts: ENU position (m; ``altitude`` on the datum of the runway elevation),
    ground track (rad, ENU yaw), true airspeed (m/s) and bank (rad, REP-103)."""

    x: float
    y: float
    altitude: float
    heading: float
    airspeed: float
    bank: float = 0.0


@dataclass(frozen=True)
class Environment:
    """What the aircraft flies in: the ground, the local frame's geodetic origin, the wind."""

    ground_elevation: float = 0.0
    """Terrain height (m, ENU z), the runway's elevation."""
    origin: GeodeticPoint = field(default_factory=lambda: GeodeticPoint(0.0, 0.0, 0.0))
    """Geodetic position of the ENU frame's origin (for models that fly in geodetic coordinates)."""
    wind_east: float = 0.0
    """Air-mass velocity east (m/s, 'blowing toward')."""
    wind_north: float = 0.0
    """Air-mass velocity north (m/s, 'blowing toward')."""


@dataclass(frozen=True)
class FlightState:
    """An aircraft state at time ``t`` (s since the start), ENU frame, SI units."""

    t: float
    x: float
    y: float
    z: float
    """Height of the reference point (centre of gravity) on the datum of the runway elevation (m)."""
    heading: float
    """Ground track (rad, ENU yaw, not wrapped)."""
    airspeed: float
    """True airspeed (m/s)."""
    bank: float
    """Roll angle (rad, REP-103: right wing down positive)."""
    roll_rate: float = 0.0
    """d bank / dt (rad/s)."""
    lowest_height: float = math.nan
    """Height of the lowest contact point (gear, skid, structure) above the ground (m)."""
    on_ground: bool = False
    """Whether any contact point touches the ground."""
    stalled: bool = False
    """Airspeed below the stall speed or angle of attack beyond the stall angle."""
    engine_running: bool = False
    thrust: float = 0.0
    """Propulsive force along the body x axis (N; negative: a windmilling propeller's drag)."""
    sideslip: float = 0.0
    """Sideslip angle (rad)."""


class Aircraft(Protocol):
    """A model the simulator flies (see the module docstring)."""

    name: str

    def reset(self, start: InitialState, env: Environment) -> FlightState:
        """Put the aircraft in ``start``; the state at t = 0."""
        ...

    def step(self, bank_command: float, bank_rate: float, dt: float) -> FlightState:
        """Advance ``dt`` seconds with the command held; the new state."""
        ...


# ------------------------------------------------------------------------------ the point mass
@dataclass(frozen=True)
class PointMassParameters:
    """Point-mass parameters (see the module docstring)."""

    airspeed: float
    bank_lag: float = 0.5
    """Time constant tau of the bank response (s)."""
    max_roll_rate: float = math.radians(15.0)
    """Roll-rate limit of the bank response (rad/s)."""
    glide_ratio: float = 0.0
    """0: level flight; > 0: constant glide with this lift-to-drag ratio."""

    @property
    def gamma(self) -> float:
        """Flight-path angle (rad, negative descending)."""
        return -math.atan(1.0 / self.glide_ratio) if self.glide_ratio > 0.0 else 0.0


def point_mass_derivatives(v: np.ndarray, bank_cmd: float, rate_ff: float, m: PointMassParameters) -> np.ndarray:
    """d/dt of (x, y, z, psi, phi): seed Eq. 3-6 in a coordinated turn, bank lag with rate limit."""
    _, _, _, psi, phi = v
    horizontal = m.airspeed * math.cos(m.gamma)
    roll_rate = min(max(rate_ff + (bank_cmd - phi) / m.bank_lag, -m.max_roll_rate), m.max_roll_rate)
    return np.array([horizontal * math.cos(psi), horizontal * math.sin(psi), m.airspeed * math.sin(m.gamma),
                     -G * math.tan(phi) / m.airspeed, roll_rate])


class PointMass:
    """The point-mass aircraft (module docstring) behind the :class:`Aircraft` interface."""

    name = "point_mass"

    def __init__(self, params: PointMassParameters) -> None:
        self.params = params
        self._state: FlightState | None = None
        self._ground = 0.0

    def reset(self, start: InitialState, env: Environment) -> FlightState:
        self._ground = env.ground_elevation
        self._state = self._with_ground(FlightState(0.0, start.x, start.y, start.altitude, start.heading,
                                                    self.params.airspeed, start.bank))
        return self._state

    def step(self, bank_command: float, bank_rate: float, dt: float) -> FlightState:
        """One RK4 step with the bank command (and its rate feed-forward) held."""
        s, m = self._state, self.params
        v = np.array([s.x, s.y, s.z, s.heading, s.bank])
        k1 = point_mass_derivatives(v, bank_command, bank_rate, m)
        k2 = point_mass_derivatives(v + 0.5 * dt * k1, bank_command, bank_rate, m)
        k3 = point_mass_derivatives(v + 0.5 * dt * k2, bank_command, bank_rate, m)
        k4 = point_mass_derivatives(v + dt * k3, bank_command, bank_rate, m)
        x, y, z, psi, phi = v + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self._state = self._with_ground(FlightState(s.t + dt, x, y, z, psi, m.airspeed, phi,
                                                    roll_rate=(phi - s.bank) / dt))
        return self._state

    def _with_ground(self, s: FlightState) -> FlightState:
        height = s.z - self._ground
        return replace(s, lowest_height=height, on_ground=height <= 0.0)
