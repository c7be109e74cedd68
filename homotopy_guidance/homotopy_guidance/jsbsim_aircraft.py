"""JSBSim, engine out, behind the :class:`~homotopy_guidance.aircraft.Aircraft` interface.

:class:`JSBSimAircraft` flies one of JSBSim's aircraft (a bundled one by name, ``--model
jsbsim:c172p``, or one of a user's own JSBSim root) with its engine(s) off and the autopilot loops
below closed around JSBSim's controls; in: the bank command and its rate feed-forward, out:
:class:`~homotopy_guidance.aircraft.FlightState`. Needs the ``jsbsim`` wheel (the lock pins 1.3.3).
The bundled c172p (default) and c182 are tuned and measured; other models fly with the c172p's
gains and have their best-glide speed measured at the first ``reset`` (a golden-section search,
~1 s CPU).

Engine out
----------
``propulsion/set-running`` is no way to stop an engine: writing n to it *starts* engine n
(JSBSim 1.3.3, c172p: running, 2609 rpm, 423 lbf, ``fcs/mixture-cmd-norm`` set to 1; the throttle
command is left as it was). Every engine is switched off through its own controls instead:
``fcs/throttle-cmd-norm[n]`` = 0, ``fcs/mixture-cmd-norm[n]`` = 0 (idle cut-off: no fuel flow),
``propulsion/magneto_cmd`` = 0 (no spark; the property sets every piston engine's magnetos),
``propulsion/starter_cmd`` = 0, ``propulsion/engine[n]/cutoff_cmd`` = 1 where it exists
(turbines) and ``propulsion/engine[n]/set-running`` = 0. A piston engine only re-lights with
spark *and* fuel flow, so it stays off; this is applied before and after every re-initialisation.
``FlightState.engine_running`` is ``propulsion/engine[n]/set-running`` (any engine), ``thrust`` is
``forces/fbx-prop-lbs`` in N, as JSBSim computes it: nothing is forced. The bundled propellers'
``C_POWER`` tables are >= 0 at every advance ratio (c172p prop_75in2f, c182 prop_81in2v, pa28
propC8v), so in JSBSim an unpowered propeller does not windmill: it spins down (thrust negative,
drag, while it turns: -22 lbf at 580 rpm for the c172p) and stops within ~5 s, and a stopped
propeller makes no thrust and no drag in JSBSim. The settled glides here therefore have thrust 0
(never positive); a user model whose propeller windmills reports its negative thrust.

Frames
------
The ENU frame is the tangent plane at ``env.origin``; ENU z is the height on the datum of the
runway elevation, and ``env.origin.height`` is taken as that datum's height above the WGS-84
ellipsoid. JSBSim's "sea level" *is* the WGS-84 ellipsoid (no geoid: ``position/h-sl-ft`` is the
height along the geocentric radius, within ~h (lat_gd - lat_gc)^2 / 2 of ``position/geod-alt-ft``,
5 mm at 900 m, corrected at the start), so JSBSim's height above the ellipsoid = origin.height + z
and its terrain (``position/terrain-elevation-asl-ft``, ``ic/terrain-elevation-ft``) =
origin.height + ground_elevation, an ellipsoid-parallel surface. The ENU point is mapped *level*,
so that the ground is flat in ENU (the runway's z everywhere, as the planner assumes, instead of
the tangent plane's 7.8 m curvature drop at 10 km): (x, y) is where the point's geodetic normal
meets the tangent plane, z its height (:func:`enu_to_geodetic_level`, :func:`geodetic_to_enu_level`,
exact round trip). Directions (the track, the wind) are rotated between the local NED frame at
the aircraft and the ENU axes at the origin (:func:`ned_to_enu_at`, :func:`enu_to_ned_at`; the
meridian convergence is 0.09 deg at 10 km east at 47 deg N). JSBSim's wind is the env wind rotated
into the local NED frame at the start and held there. The four conversions live in
:mod:`homotopy_guidance.frames`; the wind triangle is :func:`homotopy_guidance.wind.air_heading`,
the point mass's too. Gusts (``env.gusts``): the point mass's Dryden turbulence
(:class:`~homotopy_guidance.aircraft.DrydenGusts`, same seed, same model), started in the initial
condition's (horizontal) wind, then advanced after every JSBSim step at the true airspeed, the CG's
height above the terrain and the heading (``attitude/psi-rad``), and written to JSBSim's gust
(``atmosphere/gust-north-fps``, ``-east-fps``, ``-down-fps``: local NED, ft/s, blowing toward), which
JSBSim adds to the constant wind; JSBSim's own turbulence stays off. The state's wind is JSBSim's
total wind (``atmosphere/total-wind-*-fps``) on the ENU axes at the origin.
JSBSim models the Earth's rotation: a wings-level glide's ground track turns by Coriolis,
~0.3 deg/min to the right at 47 deg N.

The reported state: ``heading`` the ground track from the NED velocity (unwrapped, starting on the
branch of ``InitialState.heading``; held below 0.5 m/s ground speed), ``z`` the CG height,
``lowest_height`` the lowest contact point (every ``gear/unit[i]`` / ``contact/unit[i]``
``AGL-ft``: gear, skids, wing tips) above the ground, 0 while touching (JSBSim's contacts are
springs; it reports AGL 0 in contact), ``on_ground`` any contact's ``WOW``; the c172p's CG
stands 1.35 m up on its wheels. ``bank`` is the Euler roll (JSBSim's phi is REP-103's: right wing
down positive), ``roll_rate`` its rate ``velocities/phidot-rad_sec``, ``sideslip``
``aero/beta-rad``, ``airspeed`` the true airspeed.

The start: a steady glide settled by simulation
-----------------------------------------------
JSBSim's trim needs thrust, so ``reset`` settles the glide by flying it (:meth:`JSBSimAircraft.settle`):
at the start's height and latitude, ISA, no wind, terrain 1000 m below (no ground effect), engine
off, the autopilot holding the start's bank and airspeed, in stages (20 s, then 8 s); the mean
angle of attack, sideslip, air-path angle, pitch, body rates and control positions over each
stage's last second become the next stage's initial condition and the controllers' trim
references (integrators reset), until alpha, the elevator and the air-path angle move less than
0.01 deg / 0.001 / 0.01 deg and the airspeed is within 0.05 m/s (2-9 stages, ~45 s flown, ~0.07 s
CPU; cached per airspeed, bank, height to 25 m and latitude to 1 deg). Then JSBSim is
re-initialised (``reset_to_initial_conditions`` + ``run_ic``) at the scenario's state: position,
true airspeed, Euler bank = ``start.bank``, the settled alpha, sideslip, air-path angle and body
rates, the attitude (:func:`glide_attitude`) whose air course makes the *ground track*
``start.heading`` in the wind (wind triangle), the ground velocity = air velocity + wind
(``ic/vn-fps``, ``ic/ve-fps``, ``ic/vd-fps``), the wind (``ic/vw-mag-fps``, ``ic/vw-dir-deg``: the
direction blown toward; checked against ``atmosphere/wind-north-fps`` / ``wind-east-fps``), the
terrain, and the settled aileron, rudder and elevator (the trim commands ``fcs/*-trim-cmd-norm``
stay 0: the autopilot's references carry the trim). A start with a contact point in the ground, or
below 0.9 x the stall speed (at the bank's load factor), is a ValueError. After the start the speed
reference moves from the start's airspeed to the hold speed (best glide unless given) at
``speed_ramp`` (0.5 m/s^2).

Autopilot (in Python, every JSBSim step; normalised commands, clipped to [-1, 1])
---------------------------------------------------------------------------------
- roll: p_cmd = clip(k_ff p_ff + k_phi e, +-p_max), e = phi_c - phi, p_ff the command's rate;
  aileron = a_trim + k_p (p_cmd - phidot) + I + k_pa k_ff p_ff + k_ta (r_turn - r_turn_trim),
  dI/dt = k_i e while |e| < 3 deg and the aileron is not pushed further into saturation.
  A PI on the bank error with roll-rate damping, the rate feed-forward in both the rate command
  and the aileron (the inverse roll-rate gain), and the turn's overbanking feed-forward.
- yaw: rudder = r_trim - k_beta beta - I_beta - k_ari (aileron - a_trim) - k_r (r_turn - r_turn_trim),
  dI_beta/dt = k_beta_i beta, r_turn = g sin(phi) cos(theta) / V the steady turn's yaw rate: a
  sideslip loop with an aileron-rudder interconnect and the turn's yaw-rate feed-forward.
- speed: theta_c = theta_trim + clip(k_v (V - V_ref) + I_v, +-12 deg), dI_v/dt = k_v_i (V - V_ref);
  elevator = e_trim - k_theta (theta_c - theta) + k_q (q - q_turn) + k_turn (1 / cos(phi) - 1),
  q_turn = g sin(phi) tan(phi) cos(theta) / V: a pitch-attitude inner loop under a PI speed loop.

Gains (:class:`AutopilotGains`; c172p = the defaults, c182 where different):
k_phi 3.0 1/s, k_i 1.0 /(rad s), k_p 1.5 /(rad/s), k_ff 1, k_pa 1.3 (c182 1.6) /(rad/s), p_max 20 deg/s,
k_ta -0.2 (c182 -0.6) /(rad/s); k_beta 8 /rad, k_beta_i 2 /(rad s), k_ari 0.6 (c182 0.8),
k_r 1.0 (c182 0.4) /(rad/s); k_v 0.012 rad/(m/s), k_v_i 0.002 rad/m, k_theta 2.0 /rad,
k_q 0.8 /(rad/s), k_turn -0.6 (c182 -0.5). The feed-forwards are the slopes of the settled
glides' controls against the turn's yaw rate and load factor (bank 0/10/20/30 deg at 40 m/s).
``roll_step_response`` (20 deg step from wings level at best glide, 600 m): c172p +20: 90 % in
1.92 s, overshoot 1.0 %, |beta| <= 0.29 deg; -20: 1.76 s, 1.2 %, 0.49 deg. c182 +20: 2.20 s, 0.6 %,
0.35 deg; -20: 2.00 s, 0.9 %, 0.62 deg. It meets the bar (2.5 s, 10 %, 2 deg) from 33 to 58 m/s on
both.

Glide (still air, ISA, 600 m, TAS; :func:`measure_glide`, ``GLIDE_DATA``)
-------------------------------------------------------------------------
c172p: best glide 40.5 m/s, E 10.40; E(V) bumpy below 37 m/s (the model's CL(alpha) kinks at
5.2 deg). E(phi) at 40.5 m/s, bank 0/10/20/30 deg: 10.40 / 10.17 / 9.46 / 8.35, fit
E0 / (1 + f tan^2 phi): E0 10.40, f 0.74 (at 35 m/s: 9.20 / 9.06 / 8.67 / 7.56, E0 9.25, f 0.64).
c182: best glide 43 m/s, E 10.51; 10.51 / 10.36 / 9.86 / 8.74, E0 10.56, f 0.60.

Stall
-----
``stalled`` = alpha > the stall angle, or equivalent airspeed < the 1-g stall speed (EAS), or
JSBSim's stall hysteresis (``aero/stall-hyst-norm``) set. The stall angle is the alpha of the
maximum trimmed lift coefficient, measured at construction from JSBSim's aerodynamics by
``run_ic`` (quasi-steady 1-g glides, the elevator zeroing the pitching moment); the stall speed
V_s = sqrt(2 W / (rho_0 S CL_max)). c172p (1880 lb): alpha 0.280 rad (16.0 deg, the CL table's
peak and its ``alphalimits`` max), CL_max 1.27 trimmed (1.47 untrimmed), V_s 24.4 m/s EAS. c182
(2280 lb): 0.280 rad, CL_max 1.37, V_s 24.9 m/s EAS. (The pa28 runs out of nose-up elevator at
alpha 0.13 rad, CL 0.93, V_s 31.0 m/s, and glides at E 6.9: why the c182 is the second model.)

Performance: JSBSim at 100 Hz (``model_dt`` 0.01 s, so 0.02 / 0.05 / 0.1 s steps are whole
steps); 0.32 s CPU per simulated minute with ``step(dt=0.02)`` (1.6 s for a 5-minute glide; most of
it the per-step frame conversions), 0.13 s with dt = 0.1; a first ``reset`` 0.07 s, cached 0.4 ms.
JSBSim's console is silenced (debug level 0 and, around every call into JSBSim, a logger that keeps
its warnings and errors in :attr:`JSBSimAircraft.messages`; ``verbose=True`` lets it print).
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from homotopy_core import STANDARD_GRAVITY as G

from .aircraft import DrydenGusts, Environment, FlightState, Gusts, InitialState
from .frames import (
    FOOT,
    GeodeticPoint,
    enu_to_geodetic_level,
    enu_to_ned,
    enu_to_ned_at,
    feet_to_metres,
    geodetic_to_enu_level,
    heading_enu_to_ned,
    heading_ned_to_enu,
    metres_to_feet,
    ned_to_enu_at,
    wrap_angle,
)
from .wind import Wind, air_heading

LBF = 4.4482216152605
"""Newtons per pound-force."""
SLUG_FT3 = 515.3788183932
"""kg/m^3 per slug/ft^3."""
MODEL_DT = 0.01
"""Default JSBSim step (s): 100 Hz, so the simulator's 0.02/0.05/0.1 s steps are whole steps."""


# ------------------------------------------------------------------------------ attitude
def _euler_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-from-NED rotation of the Euler angles (3-2-1)."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([[ct * cp, ct * sp, -st],
                     [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
                     [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct]])


def glide_attitude(alpha: float, beta: float, phi: float, gamma: float, course: float) -> tuple[float, float]:
    """Euler pitch and yaw (rad, NED) that put the air velocity at air-path angle ``gamma`` and air
    course ``course`` (NED, rad) with angle of attack ``alpha``, sideslip ``beta`` and Euler bank ``phi``.

    sin(gamma) = a sin(theta) - b cos(theta) with a = cos(alpha) cos(beta), b = sin(phi) sin(beta)
    + cos(phi) sin(alpha) cos(beta) (Stevens & Lewis' rate-of-climb constraint), the branch near
    theta = gamma + alpha; psi = course minus the velocity's horizontal angle off the nose.
    """
    a = math.cos(alpha) * math.cos(beta)
    b = math.sin(phi) * math.sin(beta) + math.cos(phi) * math.sin(alpha) * math.cos(beta)
    theta = math.asin(max(-1.0, min(1.0, math.sin(gamma) / math.hypot(a, b)))) + math.atan2(b, a)
    v_body = np.array([math.cos(alpha) * math.cos(beta), math.sin(beta), math.sin(alpha) * math.cos(beta)])
    v_level = _euler_matrix(phi, theta, 0.0).T @ v_body  # NED axes rotated by psi
    return theta, course - math.atan2(v_level[1], v_level[0])


# ------------------------------------------------------------------------------ data
@dataclass(frozen=True)
class AutopilotGains:
    """The gains of the autopilot loops (module docstring); commands are JSBSim's normalised ones
    (aileron, rudder, elevator in [-1, 1]). The defaults are the c172p's, tuned at its best-glide
    speed with ``roll_step_response``; the feed-forwards (turn_*, yaw_rate_ff) are the slopes of
    the settled glides' control positions against the turn's yaw rate / load factor."""

    bank_p: float = 3.0
    """k_phi: roll-rate command per rad of bank error (1/s)."""
    bank_i: float = 1.0
    """k_i: aileron per rad s of bank error."""
    bank_i_zone: float = math.radians(3.0)
    """The bank integrator only runs while |bank error| is below this (rad): no wind-up in a step."""
    rate_p: float = 1.5
    """k_p: aileron per rad/s of roll-rate error."""
    rate_ff: float = 1.0
    """k_ff: weight of the command's rate feed-forward in the roll-rate command."""
    rate_aileron: float = 1.3
    """k_pa: aileron per rad/s of the command's rate feed-forward (the inverse of the steady roll
    rate per aileron, ~0.75 rad/s at best glide), so a commanded ramp needs no bank error."""
    max_roll_rate: float = math.radians(20.0)
    """p_max: limit of the roll-rate command (rad/s)."""
    turn_aileron: float = -0.2
    """k_ta: aileron per rad/s of the steady turn's yaw rate (feed-forward against the overbanking)."""
    beta_p: float = 8.0
    """k_beta: rudder per rad of sideslip."""
    beta_i: float = 2.0
    """k_beta_i: rudder per rad s of sideslip."""
    aileron_rudder: float = 0.6
    """k_ari: rudder per aileron (aileron-rudder interconnect, against the adverse yaw)."""
    yaw_rate_ff: float = 1.0
    """k_r: rudder per rad/s of the steady turn's yaw rate g sin(phi) cos(theta) / V (feed-forward)."""
    speed_p: float = 0.012
    """k_v: pitch command per m/s of airspeed error (rad s/m)."""
    speed_i: float = 0.002
    """k_v_i: pitch command per m of integrated airspeed error (rad/m)."""
    max_pitch_offset: float = math.radians(12.0)
    """Limit of theta_c - theta_trim (rad)."""
    pitch_p: float = 2.0
    """k_theta: elevator per rad of pitch error."""
    pitch_rate_p: float = 0.8
    """k_q: elevator per rad/s of pitch rate (about the steady turn's)."""
    turn_elevator: float = -0.6
    """k_turn: elevator per (1/cos(phi) - 1), the turn's load-factor feed-forward."""


@dataclass(frozen=True)
class GlideData:
    """A model's measured engine-out glide (:func:`measure_glide`: still air, ISA, 600 m)."""

    best_glide_speed: float
    """True airspeed of the best straight glide ratio (m/s), at ``altitude``."""
    glide_ratio: float
    """The straight glide ratio measured at that speed."""
    e0: float
    """E0 of the fit E(phi) = E0 / (1 + f tan^2 phi) to the glides at bank 0, 10, 20, 30 deg."""
    bank_factor: float
    """f of that fit."""
    altitude: float = 600.0
    """Altitude (m above the ellipsoid, ISA) of the measurements."""


DEFAULT_GAINS: dict[str, AutopilotGains] = {
    "c172p": AutopilotGains(),
    "c182": AutopilotGains(turn_aileron=-0.6, yaw_rate_ff=0.4, aileron_rudder=0.8, turn_elevator=-0.5,
                           rate_aileron=1.6),
}
"""Gains per model (tuned with ``roll_step_response``); other models use the c172p's."""

GLIDE_DATA: dict[str, GlideData] = {
    # c172p, TAS m/s -> E: 32 8.51, 34 9.28, 35 9.20, 36 9.33, 37 9.59, 38 9.86, 39 10.08, 40 10.30,
    # 40.5 10.40, 41 10.37, 42 10.26, 43 10.14, 44 10.02, 45 9.84, 46 9.64, 48 9.25, 50 8.80;
    # at 40.5 m/s, bank 0/10/20/30 deg: 10.40 / 10.17 / 9.46 / 8.35 (bumps: the model's CL and CD
    # tables are piecewise linear, CL(alpha) kinks at 5.2 deg).
    "c172p": GlideData(best_glide_speed=40.5, glide_ratio=10.40, e0=10.40, bank_factor=0.74),
    # c182: 36 9.42, 38 9.92, 40 10.32, 42 10.51, 43 10.51, 44 10.50, 45 10.43, 46 10.33, 48 10.13,
    # 50 9.80, 52 9.46, 55 8.89; at 43 m/s, bank 0/10/20/30 deg: 10.51 / 10.36 / 9.86 / 8.74.
    "c182": GlideData(best_glide_speed=43.0, glide_ratio=10.51, e0=10.56, bank_factor=0.60),
}
"""Measured glide data of bundled models (others are measured at their first ``reset``)."""


@dataclass(frozen=True)
class StallData:
    """A model's stall numbers, measured at load (module docstring)."""

    alpha: float
    """Stall angle of attack (rad): alpha of the maximum trimmed lift coefficient."""
    lift_coefficient: float
    """CL_max (trimmed)."""
    speed_eas: float
    """1-g stall speed, equivalent airspeed (m/s)."""
    alpha_table: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    """The measured alphas (rad) up to the stall ..."""
    lift_table: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    """... and their trimmed lift coefficients."""

    def speed_tas(self, density_ratio: float, load_factor: float = 1.0) -> float:
        """Stall true airspeed (m/s) at density ratio sigma and load factor n."""
        return self.speed_eas * math.sqrt(load_factor / density_ratio)


@dataclass(frozen=True)
class SettledGlide:
    """A steady glide relative to the air: what ``reset`` re-initialises the flight with."""

    airspeed: float
    bank: float
    alpha: float
    beta: float
    gamma: float
    """Air-path angle (rad, negative descending)."""
    theta: float
    pqr: tuple[float, float, float]
    """Body rates (rad/s)."""
    aileron: float
    rudder: float
    elevator: float
    stages: int = 0
    sim_time: float = 0.0
    """Seconds flown to settle it."""

    @property
    def glide_ratio(self) -> float:
        return -1.0 / math.tan(self.gamma) if self.gamma < 0.0 else math.inf


@dataclass(frozen=True)
class RollStepResponse:
    """A bank step's time series (from the step, s; rad, rad/s, m/s) and its metrics."""

    t: np.ndarray
    command: np.ndarray
    bank: np.ndarray
    roll_rate: np.ndarray
    sideslip: np.ndarray
    airspeed: np.ndarray
    aileron: np.ndarray
    rudder: np.ndarray
    step: float
    rise_time: float
    """Time to 90 % of the step (s; inf if never)."""
    overshoot: float
    """max(bank) / step - 1, >= 0 (fraction)."""
    max_sideslip: float
    """max |sideslip| over the response (rad)."""
    settling_time: float
    """Time after which the bank stays within 5 % of the step (s)."""
    final_error: float
    """Mean bank error over the last second (rad)."""

    def meets(self, rise_time: float = 2.5, overshoot: float = 0.10, sideslip: float = math.radians(2.0)) -> bool:
        """The bar: 90 % within ``rise_time`` s, overshoot <= ``overshoot``, |beta| <= ``sideslip``."""
        return self.rise_time <= rise_time and self.overshoot <= overshoot and self.max_sideslip <= sideslip


def _isa_density_ratio(height: float) -> float:
    """ISA troposphere density ratio sigma at a height (m; for first guesses and limits only)."""
    return (1.0 - 2.25577e-5 * min(max(height, -500.0), 11000.0)) ** 4.2559


# ------------------------------------------------------------------------------ JSBSim plumbing
def _jsbsim():
    try:
        import jsbsim
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("JSBSimAircraft needs the jsbsim package (pip install jsbsim==1.3.3)") from e
    return jsbsim


def available_models(root: str | os.PathLike | None = None) -> list[str]:
    """Aircraft in a JSBSim root (default: the wheel's): folders aircraft/<name>/<name>.xml."""
    base = os.path.join(os.fspath(root) if root is not None else _jsbsim().get_default_root_dir(), "aircraft")
    if not os.path.isdir(base):
        return []
    return sorted(n for n in os.listdir(base) if os.path.isfile(os.path.join(base, n, n + ".xml")))


class _QuietLogger:
    """JSBSim's console silenced: a logger that keeps the last warnings and errors instead."""

    def __init__(self, jsbsim) -> None:
        class Logger(jsbsim.FGLogger):
            def __init__(self) -> None:
                super().__init__()
                self.level = 0
                self.parts: list[str] = []
                self.kept: deque[str] = deque(maxlen=50)

            def set_level(self, level) -> None:
                self.level, self.parts = int(level), []

            def file_location(self, filename, line) -> None:
                self.parts.append(f"{filename}:{line}: ")

            def message(self, message) -> None:
                self.parts.append(message)

            def format(self, format) -> None:
                pass

            def flush(self) -> None:
                if self.level >= int(jsbsim.LogLevel.WARN) and self.parts:
                    self.kept.append("".join(self.parts).strip())
                self.parts = []

        self._jsbsim = jsbsim
        self.logger = Logger()
        self._previous = None

    def __enter__(self) -> _QuietLogger:
        self._previous = self._jsbsim.get_logger()
        self._jsbsim.set_logger(self.logger)
        return self

    def __exit__(self, *exc) -> None:
        self._jsbsim.set_logger(self._previous)


class _Autopilot:
    """The three loops of the module docstring, with their trim references and integrators."""

    def __init__(self, gains: AutopilotGains) -> None:
        self.g = gains
        self.trim(0.0, 0.0, 0.0, 0.0)

    def trim(self, aileron: float, rudder: float, elevator: float, theta: float, bank: float = 0.0,
             airspeed: float = 1.0) -> None:
        """Trim references (the settled glide's) and integrators reset."""
        self.a_trim, self.r_trim, self.e_trim, self.theta_trim = aileron, rudder, elevator, theta
        self.r_turn_trim = G * math.sin(bank) * math.cos(theta) / max(airspeed, 1.0)
        self.i_bank = self.i_beta = self.i_speed = 0.0

    def update(self, dt: float, bank_c: float, rate_ff: float, v_ref: float, phi: float, phidot: float,
               theta: float, q: float, beta: float, v: float) -> tuple[float, float, float]:
        g = self.g
        e = bank_c - phi
        p_cmd = min(max(g.rate_ff * rate_ff + g.bank_p * e, -g.max_roll_rate), g.max_roll_rate)
        r_turn = G * math.sin(phi) * math.cos(theta) / max(v, 1.0)  # the steady turn's yaw rate
        a_raw = (self.a_trim + g.rate_p * (p_cmd - phidot) + self.i_bank + g.turn_aileron * (r_turn - self.r_turn_trim)
                 + g.rate_aileron * g.rate_ff * rate_ff)
        aileron = min(max(a_raw, -1.0), 1.0)
        if abs(e) < g.bank_i_zone and (aileron == a_raw or (a_raw > 1.0) != (e > 0.0)):
            self.i_bank += g.bank_i * e * dt
        c = max(math.cos(phi), 0.2)
        rudder = min(max(self.r_trim - g.beta_p * beta - self.i_beta - g.aileron_rudder * (aileron - self.a_trim)
                         - g.yaw_rate_ff * (r_turn - self.r_turn_trim), -1.0), 1.0)
        self.i_beta += g.beta_i * beta * dt
        ev = v - v_ref
        off = g.speed_p * ev + self.i_speed
        if abs(off) < g.max_pitch_offset or (off > 0.0) != (ev > 0.0):
            self.i_speed += g.speed_i * ev * dt
        off = min(max(off, -g.max_pitch_offset), g.max_pitch_offset)
        q_turn = G * math.sin(phi) * math.sin(phi) / c * math.cos(theta) / max(v, 1.0)
        elevator = min(max(self.e_trim - g.pitch_p * (self.theta_trim + off - theta) + g.pitch_rate_p * (q - q_turn)
                           + g.turn_elevator * (1.0 / c - 1.0), -1.0), 1.0)
        return aileron, rudder, elevator


# ------------------------------------------------------------------------------ the aircraft
class JSBSimAircraft:
    """A JSBSim aircraft, engine out, flying bank commands (module docstring).

    Parameters
    ----------
    model : str
        JSBSim aircraft name (a folder ``aircraft/<model>/<model>.xml`` of the root).
    root : path, optional
        A JSBSim root with aircraft/, engine/ and systems/ folders; default the jsbsim wheel's.
    seed : int, optional
        JSBSim's ``simulation/randomseed`` (only JSBSim's own stochastic models read it; none is
        enabled here, the flight is deterministic).
    glide_speed : float, optional
        True airspeed (m/s) the speed loop holds; default the model's measured best-glide speed.
    gains : AutopilotGains, optional
        Default ``DEFAULT_GAINS[model]`` (the c172p's for other models).
    model_dt : float
        JSBSim's step (s); ``step(dt)`` runs round(dt / model_dt) of them (dt that is no multiple
        is accumulated: the state is at the last whole JSBSim step, ``FlightState.t`` says when).
    speed_ramp : float
        Rate (m/s^2) at which the speed reference moves from the start's airspeed to glide_speed.
    verbose : bool
        Let JSBSim print to the console (default: silenced; warnings kept in ``messages``).
    """

    def __init__(self, model: str = "c172p", root: str | os.PathLike | None = None, seed: int | None = None, *,
                 glide_speed: float | None = None, gains: AutopilotGains | None = None, model_dt: float = MODEL_DT,
                 speed_ramp: float = 0.5, verbose: bool = False) -> None:
        jsbsim = _jsbsim()
        root_dir = os.fspath(root) if root is not None else jsbsim.get_default_root_dir()
        models = available_models(root_dir)
        if model not in models:
            raise ValueError(f"unknown JSBSim model {model!r} in {root_dir}: available models are {', '.join(models)}")
        if not model_dt > 0.0:
            raise ValueError(f"model_dt must be > 0, got {model_dt}")
        self.model, self.root, self.model_dt, self.speed_ramp = model, root_dir, float(model_dt), float(speed_ramp)
        self.name = f"jsbsim:{model}"
        self.gains = gains if gains is not None else DEFAULT_GAINS.get(model, DEFAULT_GAINS["c172p"])
        self._verbose = verbose
        self._quiet = _QuietLogger(jsbsim)
        with self._console():
            self.fdm = jsbsim.FGFDMExec(root_dir)
            self.fdm.set_debug_level(0)
            if not self.fdm.load_model(model):
                raise ValueError(f"JSBSim could not load {model!r} from {root_dir}: {self.messages[-3:]}")
            self.fdm.set_dt(self.model_dt)
            if seed is not None:
                self.fdm["simulation/randomseed"] = int(seed)
        pm = self.fdm.get_property_manager()
        self._pm = pm
        node = self._node
        self._n_engines = self.fdm.get_propulsion().get_num_engines()
        self._running = [node(f"propulsion/engine[{i}]/set-running") for i in range(self._n_engines)]
        self._contacts = []
        for i in range(int(self.fdm["gear/num-units"])):
            for prefix in (f"gear/unit[{i}]", f"contact/unit[{i}]"):
                if pm.hasNode(prefix + "/WOW"):
                    self._contacts.append((node(prefix + "/AGL-ft"), node(prefix + "/WOW")))
                    break
        names = ["position/lat-geod-deg", "position/long-gc-deg", "position/geod-alt-ft",
                 "velocities/v-north-fps", "velocities/v-east-fps", "velocities/v-down-fps", "velocities/vtrue-fps",
                 "velocities/ve-fps", "attitude/phi-rad", "attitude/theta-rad", "velocities/phidot-rad_sec",
                 "velocities/q-rad_sec", "aero/beta-rad", "aero/alpha-rad", "forces/fbx-prop-lbs",
                 "aero/stall-hyst-norm", "flight-path/gamma-rad", "velocities/p-rad_sec", "velocities/r-rad_sec",
                 "velocities/u-aero-fps", "velocities/v-aero-fps", "velocities/w-aero-fps", "attitude/psi-rad",
                 "position/h-agl-ft", "atmosphere/total-wind-north-fps", "atmosphere/total-wind-east-fps",
                 "atmosphere/total-wind-down-fps"]
        self._n = {k: node(k) for k in names}
        self._cmd = {k: node(k) for k in ("fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm", "fcs/elevator-cmd-norm")}
        self._ap = _Autopilot(self.gains)
        self._settled: dict[tuple[float, float, float, float], SettledGlide] = {}
        self._gust = [node(f"atmosphere/gust-{axis}-fps") for axis in ("north", "east", "down")]
        self._env = Environment()
        self._gusts = DrydenGusts(Gusts())
        self._steady_ned = (0.0, 0.0)
        """The constant wind (north, east; m/s) in the local NED frame at the start."""
        self._state: FlightState | None = None
        self._steps = 0
        self._time = 0.0
        self._track = 0.0
        self._v_ref = self._v_target = 0.0
        self._glide_speed = glide_speed
        self._stall = self._measure_stall()

    # -------------------------------------------------------------- public
    @property
    def messages(self) -> list[str]:
        """JSBSim's last warnings and errors (its console is silenced)."""
        return list(self._quiet.logger.kept)

    @property
    def stall(self) -> StallData:
        return self._stall

    @property
    def glide_speed(self) -> float:
        """The true airspeed the speed loop holds (m/s): the best-glide speed unless given."""
        if self._glide_speed is None:
            data = GLIDE_DATA.get(self.model) if self.root == _jsbsim().get_default_root_dir() else None
            self._glide_speed = data.best_glide_speed if data else self._find_best_glide()
        return self._glide_speed

    def best_glide(self) -> tuple[float, float]:
        """(best-glide true airspeed m/s, straight glide ratio): ``GLIDE_DATA`` for a bundled model it
        has, else measured (:func:`measure_glide` at the best-glide speed, ~1 s CPU more)."""
        data = GLIDE_DATA.get(self.model) if self.root == _jsbsim().get_default_root_dir() else None
        if data is not None:
            return data.best_glide_speed, data.glide_ratio
        return self.glide_speed, round(measure_glide(self, self.glide_speed), 2)

    def reset(self, start: InitialState, env: Environment) -> FlightState:
        """Put the aircraft in ``start`` in a settled steady glide (module docstring); the state at t = 0."""
        v_hold = self.glide_speed
        if start.airspeed <= 0.0:
            raise ValueError(f"airspeed must be > 0, got {start.airspeed}")
        p0 = enu_to_geodetic_level(start.x, start.y, start.altitude, env.origin)
        glide = self.settle(start.airspeed, start.bank, p0.height, p0.latitude)
        self._env, self._gusts = env, DrydenGusts(env.gusts)
        self._steady_ned = enu_to_ned_at(env.wind_east, env.wind_north, 0.0, p0, env.origin)[:2]
        gust = self._gusts.gust(start.altitude - env.ground_elevation, start.heading)  # axes: the track
        for node in self._gust:  # a previous flight's
            node.set_double_value(0.0)
        with self._console():  # started in the horizontal wind of the start, gust included: no jump at t = 0
            self._initialise(p0, start.heading, glide, replace(env, wind_east=env.wind_east + gust[0],
                                                               wind_north=env.wind_north + gust[1]))
        self._ap.trim(glide.aileron, glide.rudder, glide.elevator, glide.theta, glide.bank, glide.airspeed)
        self._v_ref, self._v_target = start.airspeed, v_hold
        self._steps, self._time = 0, 0.0
        self._track = float(start.heading)
        self._track = self._read_track()
        self._state = self._read_state(0.0)
        return self._state

    def step(self, bank_command: float, bank_rate: float, dt: float) -> FlightState:
        """Fly ``dt`` s holding the bank command (rad, REP-103) and its rate feed-forward (rad/s)."""
        if self._state is None:
            raise RuntimeError("reset() first")
        if dt < 0.0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        self._time += dt
        target = math.floor(self._time / self.model_dt + 1e-6)
        with self._console():
            for _ in range(target - self._steps):
                self._control(bank_command, bank_rate)
                self.fdm.run()
                self._advance_gust()
        self._steps = max(self._steps, target)
        self._state = self._read_state(self._steps * self.model_dt)
        return self._state

    def settle(self, airspeed: float, bank: float, altitude_asl: float, latitude: float = 45.0) -> SettledGlide:
        """The steady engine-out glide at this true airspeed, Euler bank, height above the ellipsoid
        (m) and latitude (deg, for gravity), settled by simulation (module docstring); cached per
        (airspeed, bank, altitude to 25 m, latitude to 1 deg)."""
        key = (round(float(airspeed), 6), round(float(bank), 6), round(float(altitude_asl) / 25.0) * 25.0,
               float(round(latitude)))
        if key not in self._settled:
            with self._console():
                self._settled[key] = self._settle(float(airspeed), float(bank), key[2], key[3])
        return self._settled[key]

    def roll_step_response(self, step: float = math.radians(20.0), airspeed: float | None = None,
                           altitude: float = 600.0, before: float = 1.0, duration: float = 8.0,
                           dt: float = 0.02) -> RollStepResponse:
        """Self-test: a bank step of ``step`` rad (no rate feed-forward) from a settled wings-level
        glide at ``airspeed`` (default the hold speed), ``altitude`` m, after ``before`` s; the time
        series over ``duration`` s and their metrics (:class:`RollStepResponse`). Resets the aircraft.
        The bar (:meth:`RollStepResponse.meets`): 90 % within 2.5 s, overshoot <= 10 %, |beta| <= 2 deg."""
        v = self.glide_speed if airspeed is None else airspeed
        env = Environment(ground_elevation=0.0, origin=GeodeticPoint(0.0, 0.0, 0.0))
        self.reset(InitialState(0.0, 0.0, altitude, 0.0, v, 0.0), env)
        for _ in range(round(before / dt)):
            self.step(0.0, 0.0, dt)
        rows = []
        for _ in range(round(duration / dt)):
            s = self.step(step, 0.0, dt)
            rows.append((s.t, step, s.bank, s.roll_rate, s.sideslip, s.airspeed,
                         self._cmd["fcs/aileron-cmd-norm"].get_double_value(),
                         self._cmd["fcs/rudder-cmd-norm"].get_double_value()))
        a = np.array(rows)
        t = a[:, 0] - a[0, 0] + dt
        bank = a[:, 2]
        frac = bank / step
        reached = np.nonzero(frac >= 0.9)[0]
        outside = np.nonzero(np.abs(frac - 1.0) > 0.05)[0]
        last = t >= t[-1] - 1.0
        return RollStepResponse(
            t=t, command=a[:, 1], bank=bank, roll_rate=a[:, 3], sideslip=a[:, 4], airspeed=a[:, 5],
            aileron=a[:, 6], rudder=a[:, 7], step=step,
            rise_time=float(t[reached[0]]) if reached.size else math.inf,
            overshoot=max(0.0, float(frac.max()) - 1.0), max_sideslip=float(np.abs(a[:, 4]).max()),
            settling_time=(0.0 if not outside.size else math.inf if outside[-1] == t.size - 1
                           else float(t[outside[-1] + 1])),
            final_error=float(np.mean(step - bank[last])))

    # -------------------------------------------------------------- internals
    def _node(self, name: str):
        n = self._pm.get_node(name)
        if n is None:
            raise KeyError(f"JSBSim property {name!r} missing in {self.model}")
        return n

    def _console(self):
        if self._verbose:
            import contextlib
            return contextlib.nullcontext()
        return self._quiet

    def _advance_gust(self) -> None:
        """The turbulence one JSBSim step on, into JSBSim's gust (local NED, ft/s, blowing toward)."""
        if self._gusts.rms <= 0.0:
            return
        n = self._n
        height = feet_to_metres(n["position/h-agl-ft"].get_double_value())
        self._gusts.advance(self.model_dt, n["velocities/vtrue-fps"].get_double_value() * FOOT, height)
        gust = self._gusts.gust(height, heading_ned_to_enu(n["attitude/psi-rad"].get_double_value()))
        for node, value in zip(self._gust, enu_to_ned(*gust), strict=True):
            node.set_double_value(metres_to_feet(value))
        # the start's wind (gust included) back to the constant one: the gust is JSBSim's from now on
        self.fdm["atmosphere/wind-north-fps"], self.fdm["atmosphere/wind-east-fps"] = \
            (metres_to_feet(w) for w in self._steady_ned)

    def _engines_off(self) -> None:
        fdm, pm = self.fdm, self._pm
        for i in range(self._n_engines):
            for name, value in ((f"fcs/throttle-cmd-norm[{i}]", 0.0), (f"fcs/mixture-cmd-norm[{i}]", 0.0),
                                (f"propulsion/engine[{i}]/cutoff_cmd", 1.0)):
                if pm.hasNode(name):
                    fdm[name] = value
        fdm["propulsion/magneto_cmd"] = 0.0
        fdm["propulsion/starter_cmd"] = 0.0
        for node in self._running:
            node.set_double_value(0.0)

    def _control(self, bank_command: float, bank_rate: float) -> None:
        n = self._n
        if self._v_ref != self._v_target:
            d = self.speed_ramp * self.model_dt
            self._v_ref = min(self._v_ref + d, self._v_target) if self._v_ref < self._v_target \
                else max(self._v_ref - d, self._v_target)
        a, r, e = self._ap.update(self.model_dt, bank_command, bank_rate, self._v_ref,
                                  n["attitude/phi-rad"].get_double_value(),
                                  n["velocities/phidot-rad_sec"].get_double_value(),
                                  n["attitude/theta-rad"].get_double_value(),
                                  n["velocities/q-rad_sec"].get_double_value(),
                                  n["aero/beta-rad"].get_double_value(),
                                  n["velocities/vtrue-fps"].get_double_value() * FOOT)
        self._cmd["fcs/aileron-cmd-norm"].set_double_value(a)
        self._cmd["fcs/rudder-cmd-norm"].set_double_value(r)
        self._cmd["fcs/elevator-cmd-norm"].set_double_value(e)

    def _initialise(self, p: GeodeticPoint, track_enu: float, glide: SettledGlide, env: Environment,
                    terrain_asl: float | None = None) -> None:
        """JSBSim's initial condition: at ``p``, ground track ``track_enu``, in ``glide``, in ``env``'s wind."""
        fdm = self.fdm
        w_n, w_e, _ = enu_to_ned_at(env.wind_east, env.wind_north, 0.0, p, env.origin)
        # the track as a local NED course, then the wind triangle for the air course
        d_n, d_e, _ = enu_to_ned_at(math.cos(track_enu), math.sin(track_enu), 0.0, p, env.origin)
        v_h = glide.airspeed * math.cos(glide.gamma)
        # the wind triangle on the local axes (east, north at p), the air course back in NED
        chi_air = heading_enu_to_ned(float(air_heading(math.atan2(d_n, d_e), v_h, Wind(w_e, w_n))))
        theta, psi = glide_attitude(glide.alpha, glide.beta, glide.bank, glide.gamma, chi_air)
        v_air = np.array([v_h * math.cos(chi_air), v_h * math.sin(chi_air), -glide.airspeed * math.sin(glide.gamma)])
        v_ground = v_air + np.array([w_n, w_e, 0.0])
        if terrain_asl is None:
            terrain_asl = env.origin.height + env.ground_elevation
        fdm["ic/lat-geod-deg"] = p.latitude
        fdm["ic/long-gc-deg"] = p.longitude
        fdm["ic/h-sl-ft"] = metres_to_feet(p.height)
        fdm["ic/terrain-elevation-ft"] = metres_to_feet(terrain_asl)
        fdm["ic/vn-fps"], fdm["ic/ve-fps"], fdm["ic/vd-fps"] = (metres_to_feet(float(c)) for c in v_ground)
        fdm["ic/phi-rad"] = glide.bank
        fdm["ic/theta-rad"] = theta
        fdm["ic/psi-true-rad"] = psi % (2.0 * math.pi)
        fdm["ic/p-rad_sec"], fdm["ic/q-rad_sec"], fdm["ic/r-rad_sec"] = glide.pqr
        w = math.hypot(w_n, w_e)
        fdm["ic/vw-mag-fps"] = metres_to_feet(w)
        if w > 0.0:
            fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(w_e, w_n))  # JSBSim: the direction blown toward
        self._cmd["fcs/aileron-cmd-norm"].set_double_value(glide.aileron)
        self._cmd["fcs/rudder-cmd-norm"].set_double_value(glide.rudder)
        self._cmd["fcs/elevator-cmd-norm"].set_double_value(glide.elevator)
        for name in ("fcs/pitch-trim-cmd-norm", "fcs/roll-trim-cmd-norm", "fcs/yaw-trim-cmd-norm", "fcs/flap-cmd-norm",
                     "fcs/speedbrake-cmd-norm", "fcs/spoiler-cmd-norm"):
            fdm[name] = 0.0
        self._engines_off()
        fdm.reset_to_initial_conditions(0)
        self._engines_off()
        fdm["position/terrain-elevation-asl-ft"] = metres_to_feet(terrain_asl)
        fdm.run_ic()
        # ic/h-sl-ft is the height above the ellipsoid along the geocentric radius; the geodetic
        # height differs by ~h (lat_geodetic - lat_geocentric)^2 / 2 (5 mm at 900 m): one correction
        dz = p.height - feet_to_metres(fdm["position/geod-alt-ft"])
        if abs(dz) > 1e-4:
            fdm["ic/h-sl-ft"] = fdm["ic/h-sl-ft"] + metres_to_feet(dz)
            fdm.run_ic()
        self._engines_off()
        if any(w.get_double_value() > 0.5 for _, w in self._contacts):  # JSBSim clamps AGL-ft at 0 in contact
            raise ValueError(f"the start is in the ground: a contact point touches with the CG "
                             f"{p.height - terrain_asl:.2f} m above the terrain")
        got_n, got_e = fdm["atmosphere/wind-north-fps"] * FOOT, fdm["atmosphere/wind-east-fps"] * FOOT
        if abs(got_n - w_n) > 1e-6 or abs(got_e - w_e) > 1e-6:  # pragma: no cover - JSBSim's convention changed
            raise RuntimeError(f"JSBSim's wind is ({got_n}, {got_e}) m/s NED, set ({w_n}, {w_e})")

    def _read_track(self) -> float:
        n = self._n
        p = GeodeticPoint(n["position/lat-geod-deg"].get_double_value(), n["position/long-gc-deg"].get_double_value(),
                          0.0)
        ve, vn, _ = ned_to_enu_at(n["velocities/v-north-fps"].get_double_value(),
                                  n["velocities/v-east-fps"].get_double_value(),
                                  n["velocities/v-down-fps"].get_double_value(), p, self._env.origin)
        if math.hypot(ve, vn) * FOOT < 0.5:  # the track is undefined below 0.5 m/s ground speed
            return self._track
        raw = math.atan2(vn, ve)
        return self._track + float(wrap_angle(raw - self._track))

    def _read_state(self, t: float) -> FlightState:
        n = self._n
        p = GeodeticPoint(n["position/lat-geod-deg"].get_double_value(), n["position/long-gc-deg"].get_double_value(),
                          feet_to_metres(n["position/geod-alt-ft"].get_double_value()))
        x, y, z = geodetic_to_enu_level(p, self._env.origin)
        self._track = self._read_track()
        agl = min(node.get_double_value() for node, _ in self._contacts) if self._contacts else math.nan
        wow = any(w.get_double_value() > 0.5 for _, w in self._contacts)
        alpha = n["aero/alpha-rad"].get_double_value()
        ve = n["velocities/ve-fps"].get_double_value() * FOOT
        stalled = (alpha > self._stall.alpha or ve < self._stall.speed_eas
                   or n["aero/stall-hyst-norm"].get_double_value() > 0.5)
        wind = ned_to_enu_at(*(n[f"atmosphere/total-wind-{a}-fps"].get_double_value() * FOOT
                               for a in ("north", "east", "down")), p, self._env.origin)
        return FlightState(
            t=t, x=x, y=y, z=z, heading=self._track,
            airspeed=n["velocities/vtrue-fps"].get_double_value() * FOOT,
            bank=n["attitude/phi-rad"].get_double_value(),
            roll_rate=n["velocities/phidot-rad_sec"].get_double_value(),
            lowest_height=0.0 if wow else max(0.0, feet_to_metres(agl)),
            on_ground=wow, stalled=stalled,
            engine_running=any(r.get_double_value() > 0.5 for r in self._running),
            thrust=n["forces/fbx-prop-lbs"].get_double_value() * LBF,
            sideslip=n["aero/beta-rad"].get_double_value(), wind_east=wind[0], wind_north=wind[1], wind_up=wind[2])

    def _measure_stall(self) -> StallData:
        """CL_max trimmed and its alpha, from JSBSim's aerodynamics evaluated by run_ic (no integration).

        At each alpha the state is a quasi-steady 1-g glide (the airspeed making lift = weight
        cos(gamma), gamma = -atan(D / L), q = 0), so that the accelerations JSBSim's alpha-dot terms
        read are ~0, and the elevator zeroes the pitching moment (secant iteration). The alphas
        run up to 0.42 rad; the stall is the maximum trimmed CL (past it lift falls or trim ends).
        """
        fdm = self.fdm
        alphas = np.concatenate([np.arange(0.0, 0.15, 0.01), np.arange(0.15, 0.42, 0.0025)])
        cl = np.full(alphas.shape, np.nan)
        w = fdm["inertia/weight-lbs"]
        sw = fdm["metrics/Sw-sqft"]
        elevator = self._cmd["fcs/elevator-cmd-norm"]
        with self._console():
            fdm["ic/h-sl-ft"] = metres_to_feet(1500.0)
            fdm["ic/terrain-elevation-ft"] = 0.0
            fdm["ic/phi-rad"] = fdm["ic/beta-rad"] = 0.0
            fdm["ic/p-rad_sec"] = fdm["ic/q-rad_sec"] = fdm["ic/r-rad_sec"] = 0.0
            self._engines_off()
            rho = None

            def evaluate(alpha: float, vt: float, gamma: float, de: float) -> tuple[float, float, float]:
                fdm["ic/vt-fps"] = vt
                fdm["ic/gamma-rad"] = gamma
                fdm["ic/alpha-rad"] = alpha
                elevator.set_double_value(de)
                fdm.run_ic()
                qs = fdm["aero/qbar-psf"] * sw
                # wind axes: fwx-aero is the drag, fwz-aero the lift (positive up)
                return fdm["forces/fwz-aero-lbs"] / qs, fdm["forces/fwx-aero-lbs"] / qs, fdm["moments/m-aero-lbsft"]

            c_l, c_d = 0.3, 0.03
            for i, a in enumerate(alphas):
                for _ in range(3):  # the 1-g glide for the current CL, CD estimate
                    gamma = -math.atan2(c_d, c_l)
                    if rho is None:
                        evaluate(float(a), 150.0, gamma, 0.0)
                        rho = fdm["atmosphere/rho-slugs_ft3"]
                    vt = math.sqrt(2.0 * w * math.cos(gamma) / (rho * sw * max(c_l, 0.05)))
                    d0, d1 = 0.0, -0.3
                    _, _, m0 = evaluate(float(a), vt, gamma, d0)
                    c_l, c_d, m1 = evaluate(float(a), vt, gamma, d1)
                    for _ in range(6):  # secant on the elevator for zero pitching moment
                        if m1 == m0:
                            break
                        d0, d1, m0 = d1, min(max(d1 - m1 * (d1 - d0) / (m1 - m0), -1.0), 1.0), m1
                        c_l, c_d, m1 = evaluate(float(a), vt, gamma, d1)
                        if abs(m1) < 1e-3 * w:
                            break
                    if abs(m1) >= 1e-2 * w:  # out of elevator: no trim at this alpha
                        break
                if abs(m1) < 1e-2 * w:
                    cl[i] = c_l
            elevator.set_double_value(0.0)
        ok = np.isfinite(cl)
        if not ok.any():
            raise RuntimeError(f"{self.model}: no trimmed lift coefficient found for alpha in [0, 0.42] rad")
        i = int(np.argmax(np.where(ok, cl, -np.inf)))
        keep = ok & (np.arange(alphas.size) <= i)
        rho0 = fdm["atmosphere/rho-sl-slugs_ft3"] * SLUG_FT3
        return StallData(alpha=float(alphas[i]), lift_coefficient=float(cl[i]),
                         speed_eas=math.sqrt(2.0 * w * LBF / (rho0 * sw * FOOT * FOOT * cl[i])),
                         alpha_table=alphas[keep], lift_table=cl[keep])

    def _alpha_guess(self, airspeed: float, bank: float, altitude: float) -> float:
        rho = 1.225 * _isa_density_ratio(altitude)
        w = self.fdm["inertia/weight-lbs"] * LBF
        s = self.fdm["metrics/Sw-sqft"] * FOOT * FOOT
        need = w * math.cos(math.radians(6.0)) / (0.5 * rho * airspeed ** 2 * s * max(math.cos(bank), 0.2))
        a, c = self._stall.alpha_table, self._stall.lift_table
        order = np.argsort(c)
        return float(np.interp(need, c[order], a[order]))

    def _settle(self, airspeed: float, bank: float, altitude: float, latitude: float) -> SettledGlide:
        v_stall = self._stall.speed_tas(_isa_density_ratio(altitude), 1.0 / max(math.cos(bank), 0.2))
        if airspeed < 0.9 * v_stall:
            raise ValueError(f"{self.model}: {airspeed} m/s is below the stall speed: no steady glide "
                             f"({v_stall:.1f} m/s TAS at {altitude:.0f} m and bank {math.degrees(bank):.0f} deg)")
        env = Environment(0.0, GeodeticPoint(latitude, 0.0, 0.0))
        alpha = self._alpha_guess(airspeed, bank, altitude)
        guess = SettledGlide(airspeed, bank, alpha, 0.0, math.radians(-6.0), 0.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
        guess = replace(guess, theta=glide_attitude(alpha, 0.0, bank, guess.gamma, 0.0)[0])
        n = self._n
        total = 0.0
        stage_lengths = [20.0] + [8.0] * 11
        self._v_ref = self._v_target = airspeed
        for stage, length in enumerate(stage_lengths, start=1):
            sink = -airspeed * math.sin(guess.gamma)
            start = GeodeticPoint(latitude, 0.0, altitude + 0.5 * sink * length)
            self._env = env
            self._initialise(start, 0.0, guess, env, terrain_asl=altitude - 1000.0)
            self._ap.trim(guess.aileron, guess.rudder, guess.elevator, guess.theta, bank, airspeed)
            steps = round(length / self.model_dt)
            avg_from = steps - round(1.0 / self.model_dt)
            acc = np.zeros(11)
            for k in range(steps):
                self._control(bank, 0.0)
                self.fdm.run()
                if k >= avg_from:
                    acc += (n["aero/alpha-rad"].get_double_value(), n["aero/beta-rad"].get_double_value(),
                            self._air_path_angle(), n["attitude/theta-rad"].get_double_value(),
                            n["velocities/p-rad_sec"].get_double_value(), n["velocities/q-rad_sec"].get_double_value(),
                            n["velocities/r-rad_sec"].get_double_value(),
                            self._cmd["fcs/aileron-cmd-norm"].get_double_value(),
                            self._cmd["fcs/rudder-cmd-norm"].get_double_value(),
                            self._cmd["fcs/elevator-cmd-norm"].get_double_value(),
                            n["velocities/vtrue-fps"].get_double_value() * FOOT)
            total += length
            m = acc / (steps - avg_from)
            new = SettledGlide(airspeed, bank, float(m[0]), float(m[1]), float(m[2]), float(m[3]),
                               (float(m[4]), float(m[5]), float(m[6])), float(m[7]), float(m[8]), float(m[9]),
                               stage, total)
            done = (abs(new.alpha - guess.alpha) < math.radians(0.01) and abs(new.elevator - guess.elevator) < 1e-3
                    and abs(new.gamma - guess.gamma) < math.radians(0.01) and abs(m[10] - airspeed) < 0.05)
            guess = new
            if done:
                break
        return guess

    def _air_path_angle(self) -> float:
        """Flight-path angle relative to the air (rad): the air velocity's elevation."""
        n = self._n
        ua, va, wa = (n[k].get_double_value() for k in ("velocities/u-aero-fps", "velocities/v-aero-fps",
                                                        "velocities/w-aero-fps"))
        c = _euler_matrix(n["attitude/phi-rad"].get_double_value(), n["attitude/theta-rad"].get_double_value(), 0.0)
        v = c.T @ np.array([ua, va, wa])
        return math.atan2(-v[2], math.hypot(v[0], v[1]))

    def _find_best_glide(self) -> float:
        """Best-glide true airspeed at 600 m by a golden-section search on the straight glide ratio."""
        lo, hi = 1.15 * self._stall.speed_tas(1.0), 2.2 * self._stall.speed_tas(1.0)
        h = 600.0
        r = (math.sqrt(5.0) - 1.0) / 2.0
        a, b = hi - r * (hi - lo), lo + r * (hi - lo)
        fa, fb = self.settle(a, 0.0, h).glide_ratio, self.settle(b, 0.0, h).glide_ratio  # latitude 45 deg
        while hi - lo > 0.5:
            if fa > fb:
                hi, b, fb = b, a, fa
                a = hi - r * (hi - lo)
                fa = self.settle(a, 0.0, h).glide_ratio
            else:
                lo, a, fa = a, b, fb
                b = lo + r * (hi - lo)
                fb = self.settle(b, 0.0, h).glide_ratio
        return round(0.5 * (lo + hi), 1)


def measure_glide(aircraft: JSBSimAircraft, airspeed: float, bank: float = 0.0, altitude: float = 600.0,
                  duration: float = 30.0) -> float:
    """Glide ratio (air distance / height lost, still air) of a steady glide at this true airspeed
    and bank, flown for ``duration`` s from ``altitude`` m (after ``reset`` settles it)."""
    env = Environment(ground_elevation=0.0, origin=GeodeticPoint(0.0, 0.0, 0.0))
    aircraft._glide_speed, saved = airspeed, aircraft._glide_speed
    try:
        s0 = aircraft.reset(InitialState(0.0, 0.0, altitude, 0.0, airspeed, bank), env)
        dist, dt, s = 0.0, 0.02, s0
        for _ in range(round(duration / dt)):
            s1 = aircraft.step(bank, 0.0, dt)
            dist += math.hypot(s1.x - s.x, s1.y - s.y)
            s = s1
        return dist / (s0.z - s.z)
    finally:
        aircraft._glide_speed = saved
