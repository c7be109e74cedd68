"""Path following: the plan's feed-forward bank plus a bounded L1 correction of the path error.

No ROS import. The command at the aircraft's progress s along the plan in force
(:func:`homotopy_guidance.planner.progress`) is

    phi_c = rate_limit(clip(phi_ff(s) + clip(phi_L1, +-max_correction), +-bound), previous, dt)

with bound = ``max_bank`` (``limits.max_bank - limits.command_margin``: room for the autopilot's overshoot
in gusts), and below ``final.min_height`` :data:`LOW_HEIGHT_BANK` (no turn near the ground beyond the
feedback's small correction).

- ``phi_ff(s)`` is the plan's bank (its curvature at the plan's airspeed,
  tan(phi) = -kappa V**2 / g) at the aircraft's progress: what Planner.command commands today.
- ``phi_L1`` is the L1 guidance law of Park, Deyst & How ("A New Nonlinear Guidance Logic for
  Trajectory Tracking", AIAA GNC 2004), in the line-following form PX4 and ArduPilot use, applied
  to the errors relative to the path *tangent* at s: the cross-track error y (m, + left of the
  path) and the track error e = wrap(track - path heading) (rad, + pointing left of it)::

      L1  = zeta T V / pi                               (look-ahead distance, m)
      eta = clip(clip(asin(clip(y / L1, +-1)), +-theta_max) + e, +-pi/2)
      a   = 4 zeta**2 V**2 sin(eta) / L1                (lateral acceleration to the right)
      phi_L1 = atan(a / g)                              (REP-103: right wing down, a right turn)

  with T = ``l1_period`` (s), zeta = ``l1_damping`` (4 zeta**2 = 2 for zeta = 1/sqrt 2: the paper's
  a = 2 V**2 sin(eta) / L1) and V the speed. Linearised (small y, e; ydot = V e, edot = -a / V)
  it is ydd + 2 zeta w ydot + w**2 y = 0 with w = 2 pi / T: T is the period and zeta the
  damping of the closed loop, independent of the speed. theta_max, the intercept angle of a path
  far away, is PX4's 45 deg at most, and less where the bounded correction could not roll out of
  it before crossing the path (:func:`intercept_limit`: 14.9 deg with the defaults at 40 m/s).

Why curvature is not counted twice. The paper's law on a curved path aims at a point L1 ahead *on
the path*, and on a perfectly tracked arc of radius R it commands the arc's own centripetal
acceleration (sin eta = L1 / 2R, a = V**2 / R): adding the plan's feed-forward bank to it would
fly the curvature twice. Here the L1 point lies on the tangent line at s instead, so the
correction is a function of the error alone: zero on the path, aligned with it (y = e = 0),
whatever the curvature. The curvature is the feed-forward's alone; the correction only pulls the
error to zero. (In the path's frame, edot = (a_ff + a) / V - kappa V / (1 - kappa y): with a_ff =
kappa V**2 the curvature cancels to first order, leaving the straight-line error dynamics above
plus a kappa**2 V y term that is second order in the error.)

Before the plan's start and past its end, the projection stays at the end point
(:func:`~homotopy_guidance.frames.polyline_progress`), so y is the offset from the extended
first/last segment (past the threshold: from the extended centreline) and phi_ff the end's bank.

Speed: V is the ground speed with the ground track (the law is kinematic: in a steady wind on a
straight path it has no steady error); the airspeed and the heading do in still air.

Tuning (JSBSim c172p engine out at 35-40 m/s, ``python -m homotopy_guidance.following_sim``): T = 14 s
and zeta = 0.9 settle a 50 m step offset without overshoot beyond 10 % in the roll lag of the
autopilot; a shorter T overshoots, a longer one leaves metres at the threshold (docs/following.md).

Limits: the correction is bounded by ``max_correction`` (rad), the total by ``max_bank``, and its
change from the previous command by ``max_roll_rate`` x dt. The published rate is the plan's
feed-forward bank rate at s (clipped to the limit, and toward the bound no more than reaches it
within :data:`RATE_HORIZON`: an autopilot follows a rate feed-forward past a command held at the
bound; the correction is slow, period T, and needs none: a differenced correction
would feed sensor noise into the autopilot's rate loop), and while the rate limiter acts, the
limited rate at which the command moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from homotopy_core import STANDARD_GRAVITY as G
from homotopy_core.validation import require_positive

from .frames import wrap_angle
from .planner import Plan, progress

MAX_CROSS_TRACK_ANGLE = math.asin(math.sqrt(0.5))
"""Largest angle (rad) of the cross-track part of eta: a 45 deg intercept of a path far away (PX4's)."""
SPEED_RANGE = (1.0, 400.0)
"""m/s: the speed the law uses is clipped to this (the ``airspeed`` parameter's range): a fuzzed or faulty
input of 1e300 m/s must not overflow the command."""
RATE_HORIZON = 0.5
"""s: toward the bank bound, the rate feed-forward reaches it no sooner than this (about an autopilot's roll
time constant), so that a command at the bound is not overshot."""
LOW_HEIGHT_BANK = math.radians(5.0)
"""Largest bank (rad) commanded below ``final.min_height``: the feedback's small correction only."""
CAPTURE_MARGIN = 0.75
"""Fraction of the intercept angle a roll-out at max_correction can just stop from (:func:`intercept_limit`);
below 1 for the autopilot's roll lag and the rate limit (tuned: 1 overshoots large offsets by up to 12 %)."""


def _clip(value: float, limit: float) -> float:
    return min(max(value, -limit), limit)


@dataclass(frozen=True)
class FollowingParams:
    """The path follower's gains (node parameters ``guidance.*``) and the command limits (``limits.*``).

    Defaults tuned for a light aircraft (JSBSim c172p at 40 m/s; docs/following.md).
    """

    l1_period: float = 14.0
    """T (s): ``guidance.l1_period``, the period of the closed loop's error response."""
    l1_damping: float = 0.9
    """zeta: ``guidance.l1_damping``, its damping ratio."""
    max_correction: float = math.radians(10.0)
    """Bound of the L1 correction (rad of bank): ``guidance.max_correction``."""
    max_bank: float = math.radians(30.0)
    """Bound of the total command (rad): ``limits.max_bank - limits.command_margin``."""
    max_roll_rate: float = math.radians(10.0)
    """Bound of the command's rate (rad/s): ``limits.max_roll_rate``."""

    def __post_init__(self) -> None:
        names = ("l1_period", "l1_damping", "max_correction", "max_bank", "max_roll_rate")
        require_positive({name: getattr(self, name) for name in names})


@dataclass(frozen=True)
class PathError:
    """Where the aircraft is relative to the plan, at its progress."""

    arc_length: float
    """Progress s along the plan (m)."""
    remaining: float
    """Downrange left (m; 0 at and past the end)."""
    cross_track: float
    """y (m): offset from the path tangent at s, + to the left of the path."""
    track_error: float
    """e (rad, wrapped): ground track minus the path heading at s, + pointing left of the path."""
    feed_forward_bank: float
    """The plan's bank at s (rad, REP-103)."""
    feed_forward_rate: float
    """The plan's bank rate at s (rad/s)."""


@dataclass(frozen=True)
class FollowingCommand:
    """A path-following bank command and the errors it was made from."""

    bank: float
    """Commanded bank (rad, REP-103), within max_bank and the rate limit."""
    bank_rate: float
    """Its rate feed-forward (rad/s), within max_roll_rate."""
    correction: float
    """The bounded L1 correction in it (rad)."""
    error: PathError


def path_error(plan: Plan, x: float, y: float, track: float) -> PathError:
    """The aircraft's errors relative to the plan at its progress (ENU position in m, track in rad).

    The plan needs at least two points (any status: a failed replan leaves an older plan in force).
    """
    s, remaining, _ = progress(plan, x, y)
    px = float(np.interp(s, plan.arc_length, plan.x))
    py = float(np.interp(s, plan.arc_length, plan.y))
    tangent = float(np.interp(s, plan.arc_length, np.unwrap(plan.heading)))
    cross_track = -(x - px) * math.sin(tangent) + (y - py) * math.cos(tangent)
    return PathError(s, remaining, cross_track, float(wrap_angle(track - tangent)),
                     float(np.interp(s, plan.arc_length, plan.bank_angle)),
                     float(np.interp(s, plan.arc_length, plan.bank_rate)))


def l1_distance(speed: float, params: FollowingParams) -> float:
    """L1 = zeta T V / pi (m), the look-ahead distance at ``speed`` (m/s)."""
    return params.l1_damping * params.l1_period * speed / math.pi


def intercept_limit(speed: float, params: FollowingParams) -> float:
    """theta_max (rad): the largest cross-track part of eta, min(45 deg, CAPTURE_MARGIN x 2 L1 / R).

    R = V**2 / (g tan(max_correction)) is the turn radius of the bounded correction. Beyond a few
    metres of error the law is saturated at max_correction, and an intercept at theta starts its
    roll-out about where y = L1 theta; the roll-out at the bound takes R theta**2 / 2 of lateral
    distance, so it ends on the path, not beyond, if theta <= 2 L1 / R.
    """
    radius = speed**2 / (G * math.tan(params.max_correction))
    return min(MAX_CROSS_TRACK_ANGLE, CAPTURE_MARGIN * 2.0 * l1_distance(speed, params) / radius)


def l1_correction(cross_track: float, track_error: float, speed: float, params: FollowingParams) -> float:
    """The L1 bank correction (rad, REP-103) of a path error, bounded by ``max_correction``.

    Parameters
    ----------
    cross_track : float
        y (m), + left of the path.
    track_error : float
        e (rad, wrapped), + pointing left of the path.
    speed : float
        V (m/s), > 0.
    params : FollowingParams
    """
    l1 = l1_distance(speed, params)
    eta = _clip(_clip(math.asin(_clip(cross_track / l1, 1.0)), intercept_limit(speed, params)) + track_error,
                0.5 * math.pi)
    accel = 4.0 * params.l1_damping**2 * speed**2 * math.sin(eta) / l1
    return _clip(math.atan(accel / G), params.max_correction)


def rate_limited(bank: float, previous: float | None, dt: float, max_rate: float) -> tuple[float, float | None]:
    """``bank`` moved from ``previous`` by at most ``max_rate`` x ``dt``: (bank, the limited rate or None).

    The rate (rad/s) is None when the limit does not act (or there is no previous command). At
    ``dt`` <= 0 (a second command at the same time) the previous command is kept.
    """
    if previous is None:
        return bank, None
    if dt <= 0.0:
        return previous, None
    step = bank - previous
    if abs(step) <= max_rate * dt:
        return bank, None
    rate = math.copysign(max_rate, step)
    return previous + rate * dt, rate


class PathFollower:
    """Path-following bank commands (module docstring), with the previous command as its only state.

    Call :meth:`command` once per command period with the plan in force; :meth:`reset` (e.g. with
    the aircraft's bank) when the commands restart. ``previous`` is the last command (rad) or None.
    """

    def __init__(self, params: FollowingParams | None = None) -> None:
        self.params = params if params is not None else FollowingParams()
        self.previous: float | None = None

    def reset(self, bank: float | None = None) -> None:
        """Forget the previous command (None: the next one is not rate limited) or set it (rad)."""
        self.previous = bank

    def command(self, plan: Plan, x: float, y: float, track: float, speed: float, dt: float,
                low: bool = False) -> FollowingCommand:
        """The command for the aircraft at ENU (x, y) m, ground track (rad) and speed (m/s, > 0),
        ``dt`` s after the previous command; ``low``: below ``final.min_height`` (:data:`LOW_HEIGHT_BANK`)."""
        p = self.params
        error = path_error(plan, x, y, track)
        speed = min(max(speed, SPEED_RANGE[0]), SPEED_RANGE[1])
        correction = l1_correction(error.cross_track, error.track_error, speed, p)
        bound = min(p.max_bank, LOW_HEIGHT_BANK) if low else p.max_bank
        bank = _clip(error.feed_forward_bank + correction, bound)
        bank, limited_rate = rate_limited(bank, self.previous, dt, p.max_roll_rate)
        rate = self._feed_forward_rate(bank, error.feed_forward_rate if limited_rate is None else limited_rate, bound)
        self.previous = bank
        return FollowingCommand(bank, rate, correction, error)

    def _feed_forward_rate(self, bank: float, rate: float, bound: float) -> float:
        """A rate (rad/s: the plan's, or the rate limiter's) clipped to the limit, and toward the bound no more
        than reaches it within :data:`RATE_HORIZON` (an autopilot follows a rate feed-forward beyond a command
        held at the bound)."""
        rate = _clip(rate, self.params.max_roll_rate)
        if rate * bank > 0.0:
            return math.copysign(min(abs(rate), max(bound - abs(bank), 0.0) / RATE_HORIZON), rate)
        return rate
