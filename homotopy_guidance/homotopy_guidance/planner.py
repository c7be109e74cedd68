"""Guidance logic without ROS: runway frame, scaling, turn choice, limits, bank commands.

The ROS node (:mod:`homotopy_guidance.node`) and the offline replay call the same code,
so a plan depends only on the state samples it is given, never on timing of threads.

Frames and signs (SI everywhere here):
- ENU input frame: x east, y north, heading = yaw of the track counter-clockwise from
  east (REP-103). Runway frame: origin at the threshold, +x along ``runway_course``;
  it is the seed's terminal condition (origin, heading 0).
- Curvature > 0 is a left (counter-clockwise) turn; bank angle is REP-103 roll (right
  wing down positive), so a left turn has negative bank: phi = -atan(kappa V**2 / g).
"""

from __future__ import annotations

import enum
import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np

import homotopy_core as hc

TWO_PI = 2.0 * math.pi


class Status(enum.IntEnum):
    """Mirrors the STATUS_* constants of ApproachPath.msg and BankCommand.msg."""

    OK = 0
    NOT_CONVERGED = 1
    INFEASIBLE = 2
    INVALID_INPUT = 3
    STALE = 4
    NO_PLAN = 5


TURNS = ("auto", "left", "right")
DOWNRANGE_MODES = ("fixed", "glide")


@dataclass(frozen=True)
class GuidanceConfig:
    """Validated node parameters (units: m, rad, s, Hz)."""

    frame_id: str = "map"
    runway_x: float = 0.0
    runway_y: float = 0.0
    runway_course: float = 0.0
    runway_elevation: float = 0.0
    downrange_mode: str = "fixed"
    downrange_length: float = 6000.0
    glide_ratio: float = 12.0
    max_bank: float = math.radians(30.0)
    max_roll_rate: float = math.radians(10.0)
    turn: str = "auto"
    nodes: int = 100
    steps: int = 20
    airspeed: float = 0.0
    """Overrides the measured speed when > 0 (m/s)."""
    envelope_radius: float = 50_000.0
    """Largest accepted distance from the threshold (m)."""
    replan_deviation: float = 30.0
    """Distance from the plan (m) that triggers a replan."""

    def invalid_reason(self) -> str:
        """Why this parameter set cannot be used, or '' if it is consistent."""
        finite = ("runway_x", "runway_y", "runway_course", "runway_elevation")
        for name in finite:
            if not math.isfinite(getattr(self, name)):
                return f"{name} must be finite"
        checks = [
            (self.downrange_mode in DOWNRANGE_MODES, f"downrange.mode must be one of {DOWNRANGE_MODES}"),
            (self.turn in TURNS, f"turn must be one of {TURNS}"),
            (self.downrange_length > 0.0, "downrange.length must be > 0"),
            (self.glide_ratio > 0.0, "glide_ratio must be > 0"),
            (0.0 < self.max_bank < math.radians(80.0), "limits.max_bank must be in (0, 80 deg)"),
            (self.max_roll_rate > 0.0, "limits.max_roll_rate must be > 0"),
            (hc.problem.MIN_NODES <= self.nodes <= 2000, "solver.nodes must be in [4, 2000]"),
            (1 <= self.steps <= 1000, "solver.steps must be in [1, 1000]"),
            (self.airspeed >= 0.0, "airspeed must be >= 0 (0: use the measured speed)"),
            (self.envelope_radius > 0.0, "envelope.radius must be > 0"),
            (self.replan_deviation > 0.0, "replan_deviation must be > 0"),
            (bool(self.frame_id), "frame_id must not be empty"),
        ]
        for ok, reason in checks:
            if not (ok is True or ok is np.True_):
                return reason
        return ""


@dataclass(frozen=True)
class StateSample:
    """One aircraft state in the ENU frame ``frame_id`` (stamp in seconds)."""

    stamp: float
    frame_id: str
    x: float
    y: float
    z: float
    heading: float
    airspeed: float
    bank: float = 0.0


@dataclass
class Plan:
    """A planned approach in the ENU input frame, SI units (see ApproachPath.msg)."""

    status: Status
    message: str
    frame_id: str
    stamp: float
    downrange: float = math.nan
    cost: float = math.nan
    residual_norm: float = math.nan
    linear_solves: int = 0
    solve_time: float = 0.0
    turn_direction: int = 0
    airspeed: float = math.nan
    arc_length: np.ndarray = field(default_factory=lambda: np.empty(0))
    x: np.ndarray = field(default_factory=lambda: np.empty(0))
    y: np.ndarray = field(default_factory=lambda: np.empty(0))
    heading: np.ndarray = field(default_factory=lambda: np.empty(0))
    curvature: np.ndarray = field(default_factory=lambda: np.empty(0))
    curvature_rate: np.ndarray = field(default_factory=lambda: np.empty(0))
    bank_angle: np.ndarray = field(default_factory=lambda: np.empty(0))
    bank_rate: np.ndarray = field(default_factory=lambda: np.empty(0))
    result: hc.ApproachResult | None = field(default=None, repr=False)
    """Nondimensional solution, kept for warm starts."""
    length: float = math.nan
    """Reference length (m) of ``result``."""

    @property
    def ok(self) -> bool:
        return self.status is Status.OK


@dataclass(frozen=True)
class Command:
    """Bank command at the aircraft's progress along the plan in force."""

    status: Status
    bank_angle: float
    bank_rate: float
    remaining_downrange: float
    cross_track: float = math.nan
    """Distance from the plan (m)."""


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) in [-pi, pi)."""
    return np.mod(np.add(a, math.pi), TWO_PI) - math.pi


def state_reason(s: StateSample, cfg: GuidanceConfig) -> str:
    """Why a state sample cannot be planned from, or ''."""
    values = (s.stamp, s.x, s.y, s.z, s.heading, s.airspeed, s.bank)
    if not all(math.isfinite(v) for v in values):
        return "non-finite field in the state"
    if s.frame_id != cfg.frame_id:
        return f"unknown frame_id {s.frame_id!r} (expected {cfg.frame_id!r})"
    if speed(s, cfg) <= 0.0:
        return f"airspeed {s.airspeed:g} m/s is not positive"
    dist = math.hypot(s.x - cfg.runway_x, s.y - cfg.runway_y)
    if dist > cfg.envelope_radius:
        return f"position {dist:.0f} m from the threshold is beyond the envelope ({cfg.envelope_radius:.0f} m)"
    if dist < 1.0:
        return "position is at the threshold"
    return ""


def speed(s: StateSample, cfg: GuidanceConfig) -> float:
    """Airspeed used for the bank conversion: the override parameter if set."""
    return cfg.airspeed if cfg.airspeed > 0.0 else s.airspeed


GEOMETRY_FIELDS = (
    "runway_x", "runway_y", "runway_course", "runway_elevation", "downrange_mode", "downrange_length", "glide_ratio",
)
"""GuidanceConfig fields that say where a plan ends and how long it is: changing one obsoletes the plan in force."""


def same_geometry(a: GuidanceConfig, b: GuidanceConfig) -> bool:
    """Whether plans made under ``a`` still lead where ``b`` wants to go (GEOMETRY_FIELDS equal)."""
    return all(getattr(a, name) == getattr(b, name) for name in GEOMETRY_FIELDS)


def to_runway(s: StateSample, cfg: GuidanceConfig) -> tuple[float, float, float]:
    """(x, y, heading) in the runway frame (metres, rad; heading not wrapped)."""
    c, n = math.cos(cfg.runway_course), math.sin(cfg.runway_course)
    dx, dy = s.x - cfg.runway_x, s.y - cfg.runway_y
    return c * dx + n * dy, -n * dx + c * dy, s.heading - cfg.runway_course


def initial_curvature(s: StateSample, cfg: GuidanceConfig) -> float:
    """Curvature (1/m) the aircraft is flying now, from its bank (clamped to the limit).

    A plan starts from it, so a replan mid-turn continues the turn instead of commanding
    wings level. Inverse of Eq. 18 with REP-103 roll: kappa = -g tan(bank) / V**2.
    """
    bank = min(max(s.bank, -cfg.max_bank), cfg.max_bank)
    return -hc.STANDARD_GRAVITY * math.tan(bank) / speed(s, cfg) ** 2


def downrange_for(s: StateSample, cfg: GuidanceConfig, previous: Plan | None) -> float:
    """Path length to fly from this state (m).

    ``glide``: glide_ratio x height above the runway. ``fixed``: downrange.length for the
    first plan, then what remains of the plan in force at the aircraft's progress.
    """
    if cfg.downrange_mode == "glide":
        return cfg.glide_ratio * (s.z - cfg.runway_elevation)
    if previous is not None and previous.ok:
        return progress(previous, s.x, s.y)[1]
    return cfg.downrange_length


def progress(plan: Plan, x: float, y: float) -> tuple[float, float, float]:
    """Projection of (x, y) on the plan polyline: (arc length, remaining, distance)."""
    px, py = plan.x, plan.y
    ex, ey = np.diff(px), np.diff(py)
    seg2 = ex * ex + ey * ey
    t = np.clip(((x - px[:-1]) * ex + (y - py[:-1]) * ey) / np.where(seg2 > 0, seg2, 1.0), 0.0, 1.0)
    qx, qy = px[:-1] + t * ex, py[:-1] + t * ey
    d2 = (qx - x) ** 2 + (qy - y) ** 2
    i = int(np.argmin(d2))
    s = plan.arc_length[i] + t[i] * (plan.arc_length[i + 1] - plan.arc_length[i])
    return float(s), float(plan.downrange - s), float(math.sqrt(d2[i]))


class Planner:
    """Plans approaches and computes bank commands for one validated configuration."""

    def __init__(self, cfg: GuidanceConfig) -> None:
        reason = cfg.invalid_reason()
        if reason:
            raise ValueError(reason)
        self.cfg = cfg
        self.options = hc.HomotopyOptions(steps=cfg.steps)

    def warm_up(self) -> None:
        """Compile and exercise the solver at the configured size before real use."""
        hc.warm_up(self.cfg.nodes)
        hc.solve(hc.ApproachProblem(-1.0, -0.5, 2.0, 2.0, self.cfg.nodes), self.options)

    def plan(self, s: StateSample, previous: Plan | None = None, downrange: float = 0.0, turn: str = "") -> Plan:
        """Plan from a state; never raises. ``downrange`` > 0 and ``turn`` override config."""
        t0 = time.perf_counter()
        reason = state_reason(s, self.cfg)
        if reason:
            return self._failed(s, Status.INVALID_INPUT, reason, t0)
        length = downrange if downrange > 0.0 else downrange_for(s, self.cfg, previous)
        xr, yr, psi_r = to_runway(s, self.cfg)
        dist = math.hypot(xr, yr)
        if not length > dist:
            return self._failed(
                s, Status.INFEASIBLE, f"downrange {length:.0f} m is not longer than the distance {dist:.0f} m", t0
            )
        try:
            kappa0 = initial_curvature(s, self.cfg) * dist
            candidates = self._solve_branches(
                xr / dist, yr / dist, psi_r, kappa0, length / dist, dist, turn or self.cfg.turn, previous
            )
            # _choose converts to SI: airspeed**2 raises OverflowError for airspeed > ~1e154 m/s
            return self._choose(s, candidates, length, dist, t0)
        except (ArithmeticError, np.linalg.LinAlgError, ValueError) as exc:
            # e.g. SingularSystemError from the costate estimate of a degenerate geometry
            return self._failed(s, Status.NOT_CONVERGED, f"solver failed: {exc}", t0)

    def _solve_branches(self, x0, y0, psi_r, kappa0, rf, dist, turn, previous) -> list[hc.ApproachResult]:
        """Solve the wanted turn branches; the branch of the plan in force warm-starts.

        That branch is the one within pi of the heading the re-gridded plan in force starts
        with (homotopy_core.guess_heading): the same turn continued, also when the heading
        has passed 0 and the branch's label changed. If it does not converge from there, it
        is solved again from the straight line (a solve's fixed cost once more).
        """
        right, left = hc.turn_branches(psi_r)
        branches = {"right": [right], "left": [left], "auto": [right, left]}[turn]
        warm = previous is not None and previous.ok and previous.result is not None
        scale = previous.length / dist if warm else 1.0
        heading = hc.guess_heading(previous.result, rf, scale) if warm else math.nan
        results = []
        for psi0 in branches:
            problem = hc.ApproachProblem(x0, y0, psi0, rf, self.cfg.nodes, kappa0)
            guess = previous.result if abs(psi0 - heading) < math.pi else None  # never for NaN
            result = hc.solve(problem, self.options, guess=guess, guess_length_scale=scale)
            if guess is not None and not result.converged:
                result = hc.solve(problem, self.options)
            results.append(result)
        return results

    def _choose(self, s: StateSample, results: list, length: float, dist: float, t0: float) -> Plan:
        """Lowest-cost converged candidate within the bank and roll-rate limits."""
        plans = [self._to_plan(s, r, length, dist) for r in results]
        ok = [p for p in plans if p.ok]
        best = min(ok, key=lambda p: p.cost) if ok else min(plans, key=lambda p: int(p.status))
        best.solve_time = time.perf_counter() - t0
        if not ok and len(plans) > 1:
            best.message = "; ".join(f"turn {p.turn_direction:+d}: {p.message}" for p in plans)
        return best

    def _to_plan(self, s: StateSample, r: hc.ApproachResult, length: float, dist: float) -> Plan:
        """Nondimensional result -> ENU plan in SI, with the limit checks."""
        cfg = self.cfg
        scale = hc.Scaling(dist)
        v = speed(s, cfg)
        c, n = math.cos(cfg.runway_course), math.sin(cfg.runway_course)
        xr, yr = scale.to_metres(r.x), scale.to_metres(r.y)
        kappa = scale.curvature_to_si(r.kappa)
        u = scale.curvature_rate_to_si(r.u)
        plan = Plan(
            status=Status.OK if r.converged else Status.NOT_CONVERGED,
            message="ok" if r.converged else r.message,
            frame_id=s.frame_id,
            stamp=s.stamp,
            downrange=length,
            cost=scale.cost_to_si(r.cost),
            residual_norm=r.residual_norm,
            linear_solves=r.linear_solves,
            turn_direction=r.turn_direction,
            airspeed=v,
            arc_length=scale.to_metres(r.r),
            x=cfg.runway_x + c * xr - n * yr,
            y=cfg.runway_y + n * xr + c * yr,
            heading=wrap_angle(r.psi + cfg.runway_course),
            curvature=kappa,
            curvature_rate=u,
            bank_angle=hc.bank_angle(kappa, v),
            bank_rate=hc.bank_rate(kappa, u, v),
            result=r,
            length=dist,
        )
        if plan.ok:
            plan.status, plan.message = self._limit_check(plan)
        return plan

    def _limit_check(self, plan: Plan) -> tuple[Status, str]:
        bank = float(np.max(np.abs(plan.bank_angle)))
        rate = float(np.max(np.abs(plan.bank_rate)))
        if bank > self.cfg.max_bank:
            return (
                Status.INFEASIBLE,
                f"needs {math.degrees(bank):.1f} deg bank > limit {math.degrees(self.cfg.max_bank):.1f}",
            )
        if rate > self.cfg.max_roll_rate:
            return Status.INFEASIBLE, (
                f"needs {math.degrees(rate):.1f} deg/s roll rate > limit {math.degrees(self.cfg.max_roll_rate):.1f}"
            )
        return Status.OK, "ok"

    def _failed(self, s: StateSample, status: Status, reason: str, t0: float) -> Plan:
        return Plan(
            status=status, message=reason, frame_id=s.frame_id, stamp=s.stamp, solve_time=time.perf_counter() - t0
        )

    def command(self, plan: Plan | None, s: StateSample | None) -> Command:
        """Bank command from the plan in force at the state's progress; wings level without one.

        The values are clamped to the configured limits, so they are always finite and
        within ``max_bank`` / ``max_roll_rate``.
        """
        if plan is None or not plan.ok or s is None:
            return Command(Status.NO_PLAN, 0.0, 0.0, math.nan)
        arc, remaining, off = progress(plan, s.x, s.y)
        bank = float(np.interp(arc, plan.arc_length, plan.bank_angle))
        rate = float(np.interp(arc, plan.arc_length, plan.bank_rate))
        lim_b, lim_r = self.cfg.max_bank, self.cfg.max_roll_rate
        return Command(
            Status.OK, min(max(bank, -lim_b), lim_b), min(max(rate, -lim_r), lim_r), max(remaining, 0.0), off
        )


class Guidance:
    """The guidance state machine shared by the node and the offline replay (thread-safe).

    Times ``now`` are the caller's clock in seconds (the node's ROS clock, so sim time in
    replay). Input freshness and replan timing use the time a sample was *received*;
    sample stamps are only checked for going backwards or being in the future. A clock
    that jumps back (a restarted bag or simulation) makes the input stale at once, and a
    stale input accepts a recent sample whose stamp went backwards (a restarted source).
    """

    def __init__(
        self, planner: Planner, replan_period: float, input_timeout: float, future_tolerance: float = 1.0
    ) -> None:
        self.planner = planner
        self.replan_period = replan_period
        self.input_timeout = input_timeout
        self.future_tolerance = future_tolerance
        self._lock = threading.Lock()
        self.latest: StateSample | None = None
        self.received_at = -math.inf
        self.plan_in_force: Plan | None = None
        self.last_attempt: Plan | None = None
        self.last_rejection = ""
        self.rejections = 0
        self.latest_rejected = False
        """Whether the most recently received sample was rejected (commands say INVALID_INPUT)."""
        self._planned_sample: StateSample | None = None
        self._planned_at = -math.inf
        self._geometry = 0
        """Count of runway or downrange changes: a plan begun under an earlier count is not put in force."""

    def accept(self, s: StateSample, now: float) -> str:
        """Take a state sample; returns the rejection reason ('' if accepted)."""
        reason = state_reason(s, self.planner.cfg)
        with self._lock:
            if not reason:
                reason = self._out_of_order(s, now)
            if not reason and s.stamp > now + self.future_tolerance:
                reason = f"stamp {s.stamp:.3f} s is in the future (now {now:.3f} s)"
            if reason:
                self._record_rejection(reason)
                return reason
            self.latest, self.received_at = s, now
            self.latest_rejected = False
            return ""

    def reject(self, reason: str) -> str:
        """Record a sample rejected before it became a StateSample (e.g. a zero quaternion)."""
        with self._lock:
            self._record_rejection(reason)
        return reason

    def _out_of_order(self, s: StateSample, now: float) -> str:
        """Why ``s``'s stamp cannot follow the latest accepted one ('' if it can)."""
        last = self.latest
        if last is None or s.stamp >= last.stamp:
            return ""
        if self._stale(now) and s.stamp >= now - self.input_timeout:
            return ""  # the source (or the clock) restarted while the input was stale: a new sequence
        return f"stamp {s.stamp:.3f} s went backwards (last {last.stamp:.3f} s)"

    def _record_rejection(self, reason: str) -> None:
        self.rejections += 1
        self.last_rejection = reason
        self.latest_rejected = True

    def reconfigure(self, planner: Planner, replan_period: float, input_timeout: float) -> None:
        """Use a new planner and timing from now on.

        The plan in force is kept unless the runway or the downrange changed
        (GEOMETRY_FIELDS): then it is dropped (NO_PLAN, wings level) and the latest sample is
        planned again at once; a plan being solved meanwhile is not put in force.
        """
        with self._lock:
            if not same_geometry(planner.cfg, self.planner.cfg):
                self.plan_in_force = self.last_attempt = self._planned_sample = None
                self._geometry += 1
            self.planner = planner
            self.replan_period = replan_period
            self.input_timeout = input_timeout

    def due(self, now: float) -> StateSample | None:
        """The sample to plan from now, or None (fresh input and a reason to replan needed)."""
        with self._lock:
            s, plan = self.latest, self.plan_in_force
            if s is None or s is self._planned_sample or self._stale(now):
                return None
            if plan is None or not 0.0 <= now - self._planned_at < self.replan_period:
                return s  # no plan, the period is over, or the clock went back
            return s if progress(plan, s.x, s.y)[2] > self.planner.cfg.replan_deviation else None

    def plan(self, s: StateSample, now: float) -> Plan:
        """Plan from ``s`` (slow: call from a worker); the plan is put in force if OK."""
        with self._lock:
            previous, planner, geometry = self.plan_in_force, self.planner, self._geometry
            self._planned_sample, self._planned_at = s, now
        p = planner.plan(s, previous)
        with self._lock:
            if geometry != self._geometry:
                return p  # made for the runway or downrange before a change
            self.last_attempt = p
            if p.ok:
                self.plan_in_force = p
        return p

    def command(self, now: float) -> Command:
        """Bank command now: the plan's, or wings level when input is stale or no plan exists.

        Status, by priority: STALE (wings level) when the input is older than input_timeout;
        INVALID_INPUT when the latest received sample was rejected (still following the plan
        in force, or wings level without one); NO_PLAN (wings level); the latest planning
        attempt's failure status while following the plan in force; OK.
        """
        with self._lock:
            s, plan, attempt = self.latest, self.plan_in_force, self.last_attempt
            stale, rejected, planner = self._stale(now), self.latest_rejected, self.planner
        if s is not None and stale:
            return Command(Status.STALE, 0.0, 0.0, math.nan)
        c = planner.command(plan, s)
        if rejected:
            return Command(Status.INVALID_INPUT, c.bank_angle, c.bank_rate, c.remaining_downrange, c.cross_track)
        if c.status is Status.OK and attempt is not None and not attempt.ok:
            return Command(attempt.status, c.bank_angle, c.bank_rate, c.remaining_downrange, c.cross_track)
        return c

    def input_age(self, now: float) -> float:
        with self._lock:
            return now - self.received_at

    def _stale(self, now: float) -> bool:
        """Input older than input_timeout, or received 'after' now (the clock went back)."""
        return not 0.0 <= now - self.received_at <= self.input_timeout
