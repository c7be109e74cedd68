"""Aircraft models the closed-loop simulator flies: bank command in, flight state out.

The simulator (:mod:`homotopy_guidance.sim`) owns the clock and the DDS link; a model only
advances its own dynamics. Every model implements :class:`Aircraft`:

- ``reset(start, env)`` puts the aircraft in the initial state (ENU frame of the runway
  parameters) and returns the :class:`FlightState` at t = 0;
- ``step(bank_command, bank_rate, dt)`` holds the command (REP-103 bank in rad and its rate
  feed-forward in rad/s, as in ``BankCommand``) for ``dt`` seconds and returns the new state.

:class:`PointMass` is the fast default (seed Eq. 1-6); a JSBSim model stands behind the same
interface for real flight dynamics.

Point mass (in the ENU frame, flying in the air mass): constant airspeed ``V`` (dV/dt = 0,
thrust balancing drag, or the engine-out glide), flight-path angle ``gamma`` (0 in level flight;
``-atan(1 / E(phi))`` when gliding, E(phi) = E0 / (1 + f tan(phi)**2) with E0 = ``glide_ratio``
and f = ``induced_share``: a bank costs height, the drag polar's induced part growing with the
load factor squared, the model the guidance plans with, :mod:`homotopy_guidance.energy`), lift
balancing weight (dgamma/dt = 0 in Eq. 2,
L cos(phi) = m g cos(gamma)), which turns Eq. 3 into dpsi/dt = -g tan(phi) / V with the
REP-103 sign (phi > 0 right wing down, a clockwise turn, so psi decreases); psi is the heading
of the air velocity. Eq. 4-6 move the aircraft, the wind ``w`` added (ground velocity = air
velocity + wind): dx/dt = V cos(gamma) cos(psi) + w_east, dy/dt = V cos(gamma) sin(psi) +
w_north, dz/dt = V sin(gamma) + w_up. The reported ``heading`` is the ground track (the wind
triangle, :func:`homotopy_guidance.wind.air_heading` at the start); without wind it is psi. The
bank follows the command through a first-order lag with a roll-rate limit, the autopilot's roll
loop using the command's rate feed-forward: dphi/dt = clip(p_ff + (phi_cmd - phi) / tau, -p_max,
p_max). It has no bank limiter of its own. Integration is RK4 with the command and the wind held
over a step. Its lowest point is its position: it touches the ground (``on_ground``) when z
reaches the ground elevation.

Wind: the environment's constant wind plus, if ``Environment.gusts.rms`` > 0, seeded Dryden
turbulence (:class:`DrydenGusts`, MIL-F-8785C), the same model in every aircraft: each model
advances it every step of its own at its airspeed, height above the ground and heading, and
reports the wind it flies in (constant + gust) in its :class:`FlightState`. A change of the wind
dW changes the airspeed of a real aircraft by -u_a . dW at first (its inertia keeps the ground
velocity), which its speed hold trades for height; the point mass, which holds its airspeed exactly,
makes that trade at once: after each step its height moves by -V_h du / g, du the change of the
gust's component along the air heading (the turbulence's own change, not its turning with the
aircraft), so that its energy height relative to the air mass changes only by the drag's work and
the vertical wind, as a real glider's does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from homotopy_core import STANDARD_GRAVITY as G

from .frames import FOOT, GeodeticPoint
from .wind import Wind, air_heading, ground_track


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

# ------------------------------------------------------------------------------ turbulence
@dataclass(frozen=True)
class Gusts:
    """Seeded Dryden turbulence on top of the constant wind (:class:`DrydenGusts`)."""

    rms: float = 0.0
    """sigma of each horizontal gust component (m/s); 0: no gusts."""
    seed: int = 0
    """Seed of the turbulence (numpy's default generator)."""


LOW_ALTITUDE_FT = (10.0, 1000.0)
"""Heights (ft) between which MIL-F-8785C's low-altitude model holds; :class:`DrydenGusts` clamps to them."""


def dryden_scales(height: float) -> tuple[float, float, float]:
    """MIL-F-8785C low-altitude Dryden scales at ``height`` (m above the ground, clamped to LOW_ALTITUDE_FT):
    (L_u = L_v m, L_w m, sigma_w / sigma_u). ``L_u = h / (0.177 + 0.000823 h)**1.2``, ``L_w = h``,
    ``sigma_u / sigma_w = (0.177 + 0.000823 h)**-0.4``, h in ft."""
    h = min(max(height / FOOT, LOW_ALTITUDE_FT[0]), LOW_ALTITUDE_FT[1])
    a = 0.177 + 0.000823 * h
    return h / a**1.2 * FOOT, h * FOOT, a**0.4


def dryden_step(h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation over ``h`` = dt V / L (scale lengths flown) of the shaping states x' = A x + B n,
    A = [[-1, 0], [1, -1]], B = [1, 0] (time in L / V, n unit white noise): (Phi, Cholesky factor of the
    discrete noise covariance), shapes (2, 2). Stationary covariance [[1/2, 1/4], [1/4, 1/4]]."""
    e, e2 = math.exp(-h), math.exp(-2.0 * h)
    q11 = 0.5 * (1.0 - e2)
    q12 = 0.25 * (1.0 - e2 * (1.0 + 2.0 * h))
    q22 = 0.25 * (1.0 - e2 * (1.0 + 2.0 * h + 2.0 * h * h))
    l11 = math.sqrt(q11)
    l21 = q12 / l11
    return e * np.array([[1.0, 0.0], [h, 1.0]]), np.array([[l11, 0.0], [l21, math.sqrt(max(q22 - l21 * l21, 0.0))]])


STATIONARY = np.linalg.cholesky(np.array([[0.5, 0.25], [0.25, 0.25]]))
"""Cholesky factor of the shaping states' stationary covariance (the gusts start in it)."""
LATERAL = np.array([math.sqrt(3.0), 1.0 - math.sqrt(3.0)])
"""Output of the second-order Dryden filter: (1 + sqrt(3) s) / (1 + s)**2, unit variance."""


class DrydenGusts:
    """Dryden turbulence (MIL-F-8785C, low altitude), seeded: the gust the aircraft flies through.

    Each component is white noise through its Dryden filter, in time scaled by L / V (frozen
    turbulence flown through at the airspeed V): u, along the air heading, ``sigma_u sqrt(2 L_u / (pi V))
    / (1 + L_u / V s)``; v, to the right, and w, down, ``sigma sqrt(L / (pi V)) (1 + sqrt(3) L / V s) / (1 +
    L / V s)**2`` with L_v = L_u and L_w. sigma_u = sigma_v = ``rms``, sigma_w and the scale lengths
    from the height (:func:`dryden_scales`; the model's 1000-2000 ft blend to the medium-altitude
    L = 1750 ft is not made: above 1000 ft the 1000 ft values hold). The filters' states are
    dimensionless and discretised exactly (:func:`dryden_step`), so the variances hold at any step and
    as the height changes; they start in their stationary distribution.
    """

    def __init__(self, gusts: Gusts) -> None:
        self.rms = gusts.rms
        self._rng = np.random.default_rng(gusts.seed)
        self._x = [STATIONARY @ self._rng.standard_normal(2) for _ in range(3)]
        """Shaping states of u (its first state), v and w."""

    def advance(self, dt: float, airspeed: float, height: float) -> None:
        """Fly ``dt`` s on through the turbulence at ``airspeed`` (m/s), ``height`` m above the ground."""
        if self.rms <= 0.0:
            return
        l_uv, l_w, _ = dryden_scales(height)
        for i, length in enumerate((l_uv, l_uv, l_w)):
            phi, chol = dryden_step(dt * airspeed / length)
            self._x[i] = phi @ self._x[i] + chol @ self._rng.standard_normal(2)

    def along(self) -> float:
        """The gust's component along the air heading now (m/s, + a tailwind): u."""
        return self.rms * math.sqrt(2.0) * float(self._x[0][0]) if self.rms > 0.0 else 0.0

    def gust(self, height: float, heading: float) -> tuple[float, float, float]:
        """The gust now (east, north, up; m/s, blowing toward) at ``height`` m on the air ``heading`` (rad)."""
        if self.rms <= 0.0:
            return 0.0, 0.0, 0.0
        ratio = dryden_scales(height)[2]
        u = self.along()
        v = self.rms * float(LATERAL @ self._x[1])
        w = self.rms * ratio * float(LATERAL @ self._x[2])
        c, s = math.cos(heading), math.sin(heading)
        return u * c + v * s, u * s - v * c, -w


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
    gusts: Gusts = field(default_factory=lambda: Gusts())
    """Turbulence on top of the constant wind (none by default)."""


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
    wind_east: float = 0.0
    """The air mass's velocity at the aircraft, east (m/s, blowing toward: the constant wind and the gust)."""
    wind_north: float = 0.0
    """... north (m/s)."""
    wind_up: float = 0.0
    """... up (m/s)."""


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
    """0: level flight; > 0: glide with this wings-level lift-to-drag ratio E0."""
    induced_share: float = 0.0
    """f: the induced share of the drag when gliding wings level (0: a bank costs no height)."""

    def gamma(self, bank: float = 0.0) -> float:
        """Flight-path angle (rad, negative descending) at ``bank`` (rad)."""
        if self.glide_ratio <= 0.0:
            return 0.0
        return -math.atan((1.0 + self.induced_share * math.tan(bank) ** 2) / self.glide_ratio)


def point_mass_derivatives(v: np.ndarray, bank_cmd: float, rate_ff: float, m: PointMassParameters,
                           wind: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """d/dt of (x, y, z, psi, phi): seed Eq. 3-6 in a coordinated turn in the air mass moving at ``wind``
    (east, north, up; m/s), bank lag with rate limit."""
    _, _, _, psi, phi = v
    gamma = m.gamma(phi)
    horizontal = m.airspeed * math.cos(gamma)
    roll_rate = min(max(rate_ff + (bank_cmd - phi) / m.bank_lag, -m.max_roll_rate), m.max_roll_rate)
    return np.array([horizontal * math.cos(psi) + wind[0], horizontal * math.sin(psi) + wind[1],
                     m.airspeed * math.sin(gamma) + wind[2], -G * math.tan(phi) / m.airspeed, roll_rate])


class PointMass:
    """The point-mass aircraft (module docstring) behind the :class:`Aircraft` interface."""

    name = "point_mass"

    def __init__(self, params: PointMassParameters) -> None:
        self.params = params
        self._state: FlightState | None = None
        self._psi = 0.0
        """Heading of the air velocity (rad, ENU yaw)."""
        self._ground = 0.0
        self._steady = Wind()
        self._gusts = DrydenGusts(Gusts())

    def reset(self, start: InitialState, env: Environment) -> FlightState:
        """At ``start`` (its heading the ground track: the air heading from the wind triangle, in the wind at
        the start, gust included); ValueError if the wind does not let it fly that track."""
        self._ground, self._steady = env.ground_elevation, Wind(env.wind_east, env.wind_north)
        self._gusts = DrydenGusts(env.gusts)
        height = start.altitude - self._ground
        axes = float(air_heading(start.heading, self._horizontal, self._steady))
        wind = self._wind(height, axes)
        self._psi = float(air_heading(start.heading, self._horizontal, Wind(wind[0], wind[1])))
        self._state = self._with_ground(FlightState(0.0, start.x, start.y, start.altitude, start.heading,
                                                    self.params.airspeed, start.bank, wind_east=wind[0],
                                                    wind_north=wind[1], wind_up=wind[2]))
        return self._state

    def step(self, bank_command: float, bank_rate: float, dt: float) -> FlightState:
        """One RK4 step with the bank command (and its rate feed-forward) and the wind of the step's start held."""
        s, m = self._state, self.params
        w = (s.wind_east, s.wind_north, s.wind_up)
        v = np.array([s.x, s.y, s.z, self._psi, s.bank])
        k1 = point_mass_derivatives(v, bank_command, bank_rate, m, w)
        k2 = point_mass_derivatives(v + 0.5 * dt * k1, bank_command, bank_rate, m, w)
        k3 = point_mass_derivatives(v + 0.5 * dt * k2, bank_command, bank_rate, m, w)
        k4 = point_mass_derivatives(v + dt * k3, bank_command, bank_rate, m, w)
        x, y, z, psi, phi = v + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self._psi = float(psi)
        along = self._gusts.along()
        self._gusts.advance(dt, m.airspeed, z - self._ground)
        z -= self._horizontal * (self._gusts.along() - along) / G  # the speed hold's trade (module docstring)
        wind = self._wind(z - self._ground, self._psi)
        track = float(ground_track(self._psi, self._horizontal, Wind(wind[0], wind[1])))
        self._state = self._with_ground(FlightState(s.t + dt, x, y, z, track, m.airspeed, phi,
                                                    roll_rate=(phi - s.bank) / dt, wind_east=wind[0],
                                                    wind_north=wind[1], wind_up=wind[2]))
        return self._state

    def _wind(self, height: float, heading: float) -> tuple[float, float, float]:
        """The constant wind plus the gust now (east, north, up; m/s)."""
        east, north, up = self._gusts.gust(height, heading)
        return self._steady.east + east, self._steady.north + north, up

    @property
    def _horizontal(self) -> float:
        return self.params.airspeed * math.cos(self.params.gamma())

    def _with_ground(self, s: FlightState) -> FlightState:
        height = s.z - self._ground
        return replace(s, lowest_height=height, on_ground=height <= 0.0)
