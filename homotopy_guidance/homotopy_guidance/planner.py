"""The planner without ROS: one state sample in, one approach plan (or a failure) out; bank commands.

The ROS node (:mod:`homotopy_guidance.node`), the offline replay and the envelope tool call the
same code, so a plan depends only on the state samples it is given, never on the timing of
threads. Frames and scaling: the state goes into the runway frame
(:class:`~homotopy_guidance.frames.RunwayFrame`) and is divided by its distance to the
threshold (:class:`homotopy_core.Scaling`), the solver's unit; the plan comes back in the ENU
frame ``frame_id`` in SI units.

Signs: curvature > 0 is a left (counter-clockwise) turn; bank angle is REP-103 roll (right
wing down positive), so a left turn has negative bank: phi = -atan(kappa V**2 / g)
(:func:`homotopy_core.bank_angle`, inverse :func:`homotopy_core.curvature_from_bank`).
"""

from __future__ import annotations

import enum
import gc
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

import homotopy_core as hc

from . import energy
from .air_path import AirRunway, air_runway, shortest_air_length, to_air, to_ground, wind_reason
from .config import GuidanceConfig
from .energy import GlideModel
from .frames import polyline_progress, wrap_angle
from .wind import Wind, air_heading, air_velocity, ground_track


class Status(enum.IntEnum):
    """The STATUS_* constants of ApproachPath.msg and BankCommand.msg (a test checks all three agree)."""

    OK = 0
    NOT_CONVERGED = 1
    INFEASIBLE = 2
    INVALID_INPUT = 3
    STALE = 4
    NO_PLAN = 5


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
    over_ground: bool = False
    """Whether ``airspeed`` is the ground speed (an Odometry twist): in a wind the planner takes the air
    velocity ``v_g - W`` (:func:`homotopy_guidance.wind.air_velocity`)."""


def _empty() -> np.ndarray:
    return np.empty(0)


@dataclass(frozen=True)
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
    arc_length: np.ndarray = field(default_factory=_empty)
    x: np.ndarray = field(default_factory=_empty)
    y: np.ndarray = field(default_factory=_empty)
    heading: np.ndarray = field(default_factory=_empty)
    curvature: np.ndarray = field(default_factory=_empty)
    curvature_rate: np.ndarray = field(default_factory=_empty)
    bank_angle: np.ndarray = field(default_factory=_empty)
    bank_rate: np.ndarray = field(default_factory=_empty)
    result: hc.ApproachResult | None = field(default=None, repr=False)
    """Nondimensional solution, kept for warm starts."""
    stage: str = ""
    """The planning stage that solved it (homotopy_core.approach.planning: with the limits inside or not)."""
    length: float = math.nan
    """Reference length (m) of ``result``."""
    source: str = "homotopy"
    """Where the path comes from: ``homotopy`` (the optimum of the necessary conditions) or
    ``geometric`` (the flyable fallback path, when the homotopy gave none)."""
    linear_solve_bound: int = 0
    """Worst-case linear solves of this plan, known before solving (``linear_solves`` is what it used)."""
    shortest: float = math.nan
    """D (m): the Dubins length of the shortest path with the limits' turn radius to the final point,
    plus the final: a lower bound on any flyable path; NaN when not computed (invalid input)."""
    height: np.ndarray = field(default_factory=_empty)
    """Planned height (m, the frame's z) at each sample, by the glide model."""
    height_margin: float = math.nan
    """Planned height over the threshold above ``runway.arrival_height`` (m of height; + = surplus):
    the reserve for a gliding plan, negative when short of energy."""
    height_to_spend: float = math.nan
    """Energy height (m) the path spends in glide mode (NaN in fixed mode)."""
    final_length: float = 0.0
    """Length of the stabilised final at the end of the path (m)."""
    air_x: np.ndarray = field(default_factory=_empty)
    air_y: np.ndarray = field(default_factory=_empty)
    """Position of each sample relative to the air mass (m, ENU): x, y less wind * t (x, y in still air)."""
    air_heading: np.ndarray = field(default_factory=_empty)
    """Air heading at each sample (rad, ENU; ``heading`` is the ground track; equal in still air). Not
    published (the ground track and the wind give it back: :func:`homotopy_guidance.wind.air_heading`)."""
    wind: tuple[float, float] = (0.0, 0.0)
    """Air-mass velocity the plan was made for (m/s, ENU east and north, blowing toward)."""

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def best_effort(self) -> bool:
        """INFEASIBLE, short of energy, with the shortest flyable path toward the threshold to fly."""
        return self.status is Status.INFEASIBLE and len(self.x) > 0

    @property
    def flyable(self) -> bool:
        """A path to fly: an OK plan or the best-effort one."""
        return self.ok or self.best_effort

    @property
    def path_margin(self) -> float:
        """Downrange - D (m of path): how much longer than the shortest flyable path the plan is."""
        return self.downrange - self.shortest


@dataclass(frozen=True)
class Command:
    """Bank command at the aircraft's progress along the plan in force."""

    status: Status
    bank_angle: float
    bank_rate: float
    remaining_downrange: float
    cross_track: float = math.nan
    """Offset from the plan at the aircraft's progress (m, + left of the path)."""
    height_margin: float = math.nan
    """The plan in force's height margin (m of height; + = surplus)."""
    correction: float = 0.0
    """The path following's bank correction in ``bank_angle`` (rad, REP-103)."""


def state_reason(s: StateSample, cfg: GuidanceConfig) -> str:
    """Why a state sample cannot be planned from, or ''."""
    values = (s.stamp, s.x, s.y, s.z, s.heading, s.airspeed, s.bank)
    if not all(math.isfinite(v) for v in values):
        return "non-finite field in the state"
    if s.frame_id != cfg.frame_id:
        return f"unknown frame_id {s.frame_id!r} (expected {cfg.frame_id!r})"
    if speed(s, cfg) <= 0.0:
        return f"airspeed {s.airspeed:g} m/s is not positive"
    dist = math.hypot(s.x - cfg.threshold.x, s.y - cfg.threshold.y)
    if dist > cfg.envelope_radius:
        return f"position {dist:.0f} m from the threshold is beyond the envelope ({cfg.envelope_radius:.0f} m)"
    if dist < 1.0:
        return "position is at the threshold"
    return ""


def speed(s: StateSample, cfg: GuidanceConfig) -> float:
    """Airspeed used for the bank conversion: the override parameter if set."""
    return cfg.airspeed if cfg.airspeed > 0.0 else s.airspeed


def horizontal_speed(s: StateSample, cfg: GuidanceConfig) -> float:
    """V_h (m/s): the airspeed's horizontal part, ``V cos(gamma)`` at the glide's path angle
    ``atan(1 / glide_ratio)`` in glide mode (level in fixed mode). It sets the flight time of an air path."""
    v = speed(s, cfg)
    return v / math.hypot(1.0, 1.0 / cfg.glide_ratio) if cfg.downrange_mode == "glide" else v


def initial_curvature(s: StateSample, cfg: GuidanceConfig) -> float:
    """Curvature (1/m) the aircraft is flying now, from its bank (clamped to the planning limit).

    A plan starts from it, so a replan mid-turn continues the turn instead of commanding
    wings level (seed Eq. 18 inverted).
    """
    bank = min(max(s.bank, -cfg.planning_bank), cfg.planning_bank)
    return hc.curvature_from_bank(bank, speed(s, cfg))


def downrange_for(s: StateSample, cfg: GuidanceConfig, previous: Plan | None) -> float:
    """Path length to fly from this state in ``fixed`` mode (m): the configured length for the first
    plan, then what remains of the plan in force at the aircraft's progress. (``glide`` mode
    finds the length from the energy: :meth:`Planner.plan`.)"""
    if previous is not None and previous.ok:
        return progress(previous, s.x, s.y)[1]
    return cfg.downrange_length


BRANCH_SAMPLES = 21
"""Points at equal shares of the length at which a candidate is compared with the plan in force."""


def path_distance(a: tuple[np.ndarray, np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
    """Mean distance between two paths ``(arc, x, y)`` at :data:`BRANCH_SAMPLES` equal shares of their lengths."""
    share = np.linspace(0.0, 1.0, BRANCH_SAMPLES)
    (sa, xa, ya), (sb, xb, yb) = a, b
    at_a, at_b = sa[0] + share * (sa[-1] - sa[0]), sb[0] + share * (sb[-1] - sb[0])
    dx = np.interp(at_a, sa, xa) - np.interp(at_b, sb, xb)
    dy = np.interp(at_a, sa, ya) - np.interp(at_b, sb, yb)
    return float(np.mean(np.hypot(dx, dy)))


def prefer_branch(outcome: hc.PlanOutcome, reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
                  hysteresis: float) -> hc.PlanOutcome:
    """``outcome`` with the candidate within the limits nearest the plan in force first (``reference``: what
    remains of it, ``(arc, x, y)`` in the problem's frame and unit; None: no plan in force), unless the cheapest
    candidate cuts its cost by more than ``hysteresis`` (a share). So a replan changes branch (turn direction,
    side of an S-turn) for a real gain only, or when the branch in force has no candidate within the limits."""
    within = [c for c in outcome.candidates if c.within_limits]
    if reference is None or len(within) < 2:
        return outcome
    same = min(within, key=lambda c: path_distance((c.result.r, c.result.x, c.result.y), reference))
    if same is within[0] or not (hysteresis >= 1.0 or (1.0 - hysteresis) * same.result.cost <= within[0].result.cost):
        return outcome
    return replace(outcome, candidates=(same, *(c for c in outcome.candidates if c is not same)))


def progress(plan: Plan, x: float, y: float) -> tuple[float, float, float]:
    """Projection of (x, y) on the plan polyline: (arc length, remaining, distance)."""
    s, off = polyline_progress(plan.x, plan.y, plan.arc_length, x, y)
    return s, float(plan.downrange - s), off


GEOMETRIC_MESSAGE = "ok: geometric fallback (the homotopy gave no verified path within the limits)"
"""Message of a plan from the geometric fallback (``source = "geometric"``)."""
MESSAGE_CANDIDATES = 4
"""Candidates named in the message of a failed plan."""
ENERGY_ITERATIONS = 3
"""Most re-solves of the path length in glide mode (:meth:`Planner.plan`)."""
LENGTH_TOL = 1e-4
"""Relative change of the path length below which the energy balance has converged."""
BEST_EFFORT_SLACKS = (1e-9, 1e-3)
"""The geometric best-effort path is the first of these fractions longer than the shortest
continuous-curvature one that is built (lengths just above the shortest may have no word)."""
BEST_EFFORT_MAX = 1.25
"""No best-effort path longer than this times D: a longer one is a loop, which only loses height."""
SHORTEST_CORE = 1e-6
"""Least path length to the final point given to the core (units of the distance to it), far below D."""
ON_FINAL_CORRIDOR = 0.2
"""Half-width of the final's corridor, as a share of ``final.length`` (:meth:`Planner._on_final`)."""
ON_FINAL_HEADING = math.radians(45.0)
"""Largest heading off the runway course (rad) of an aircraft on the final (:meth:`Planner._on_final`)."""
ON_FINAL_NOTE = "; on the final: the plan in force is kept (no replan inside final.length)"
"""Appended to the message of the plan in force when a state on the final keeps it."""
BEST_EFFORT_EXCESS = 0.02
"""The planner's best-effort path is this fraction longer than D."""


@dataclass(frozen=True)
class Goal:
    """Where a plan ends and what it may spend (SI; :mod:`homotopy_guidance.energy`)."""

    final: float
    """Length of the stabilised final (m), part of the path."""
    length: float
    """Path length (m), the final included (in glide mode, the first guess)."""
    height: float = math.nan
    """Energy height the plan may spend (m); NaN in fixed mode."""
    speed_height: float = 0.0
    """(V_state**2 - V**2) / (2 g) (m): speed to be turned into height along the path."""

    @property
    def gliding(self) -> bool:
        return math.isfinite(self.height)


class Planner:
    """Plans approaches and computes bank commands for one validated configuration.

    A plan (:meth:`plan`) is the lowest-cost candidate of :func:`homotopy_core.approach.planning.plan`
    (the bound D, the seed's homotopy on the turn branches and those with extra whole turns, the
    limits inside the optimisation from a flyable path) that passes the independent check
    :func:`homotopy_core.approach.verify.verify_path` on the published ENU arrays; if none does, the
    geometric fallback (:func:`homotopy_core.approach.geometric.flyable_path`, flagged
    ``source = "geometric"``) if it passes the same check. So an OK plan is always verified, and
    a state with a downrange below D is INFEASIBLE with D, at no solve.

    The path ends on a stabilised final (``final.length``, :func:`energy.final_length`), planned
    with the bank limit less ``limits.planning_margin``. In glide mode the path length spends the
    energy height above the arrival height and the reserve by the glide model
    (:class:`energy.GlideModel`, turns included): a fixed-point iteration of warm-started
    re-solves of the length (:func:`homotopy_core.resize`, at most :data:`ENERGY_ITERATIONS`).
    Without the energy for the shortest flyable path the plan is INFEASIBLE, "short by X m of
    height", and carries the best-effort path: the shortest flyable path toward the threshold (the
    planner's path D (1 + :data:`BEST_EFFORT_EXCESS`) long, else the shortest geometric one, never a
    loop). On the final (closer to the threshold along the centreline than ``final.length``, near it and
    heading along the runway: :meth:`_on_final`) the plan in force is kept: a replan there would spend
    a surplus in S-turns near the ground. Below ``final.min_height`` no new plan is made. A replan keeps
    the branch of the plan in force unless another is cheaper by ``guidance.branch_hysteresis``
    (:func:`prefer_branch`).
    """

    def __init__(self, cfg: GuidanceConfig) -> None:
        reason = cfg.invalid_reason()
        if reason:
            raise ValueError(reason)
        self.cfg = cfg
        self.glide = GlideModel(cfg.glide_ratio, cfg.induced_share)
        self.wind = Wind(cfg.wind_east, cfg.wind_north)
        """The wind plans are made in (the ``wind.*`` parameters', or the estimate's: :meth:`in_wind`)."""
        self.options = hc.PlanOptions(homotopy=hc.HomotopyOptions(steps=cfg.steps),
                                      limits_homotopy=hc.HomotopyOptions(steps=cfg.steps))

    def warm_up(self) -> None:
        """Compile and exercise the solver at the configured size before real use (both methods), then move
        every object made so far out of the cyclic garbage collector's generations (``gc.freeze``): its full
        passes then scan only what came after, not the modules and the compiled solver (a full pass over a
        sweep worker's heap took 70-90 ms in the middle of a plan)."""
        hc.warm_up(self.cfg.nodes)
        gc.collect()
        gc.freeze()

    def adjusted(self, **changes: float) -> Planner:
        """This planner with the configuration's fields ``changes`` (the online glide estimate's ratio, the wind
        in use, the reserve with the gusts'; every other setting kept): itself if none differs."""
        if all(getattr(self.cfg, name) == value for name, value in changes.items()):
            return self
        return Planner(replace(self.cfg, **changes))

    def in_wind(self, wind: Wind) -> Planner:
        """This planner planning in ``wind`` (every other setting kept)."""
        return self.adjusted(wind_east=float(wind.east), wind_north=float(wind.north))

    def solve_bound(self, turn: str = "", warm: bool = True) -> int:
        """Most linear solves of one :meth:`plan`, known before solving."""
        turn = turn or self.cfg.turn
        bound = hc.plan_bound(self.options, turn, warm)
        return bound + (self._balance_bound(turn) if self.cfg.downrange_mode == "glide" else 0)

    def _balance_bound(self, turn: str) -> int:
        """Most linear solves of the energy balance (:meth:`_balance`): its re-solves and one replan."""
        return (ENERGY_ITERATIONS * hc.resize_bound(self.options) + hc.plan_with_limits_bound(self.options)
                + hc.plan_bound(self.options, turn, warm=False))

    def plan(self, s: StateSample, previous: Plan | None = None, downrange: float = 0.0, turn: str = "") -> Plan:
        """Plan from a state; never raises. ``downrange`` > 0 (m, the final included) gives the path
        length (no energy balance), ``turn`` overrides the configured one."""
        t0 = time.perf_counter()
        reason = state_reason(s, self.cfg)
        if reason:
            return self._failed(s, Status.INVALID_INPUT, reason, t0)
        turn = turn or self.cfg.turn
        try:
            s = self._in_air(s)
            reason = wind_reason(self.wind, horizontal_speed(s, self.cfg))
            if reason:
                return self._failed(s, Status.INFEASIBLE, reason, t0)
            # SI -> nondimensional: airspeed**2 and **3 raise OverflowError for airspeed > ~1e100 m/s
            goal = self.goal(s, previous, downrange)
            height = s.z - self.cfg.runway_elevation
            if goal.gliding and height < self.cfg.final_min_height:
                return self._failed(s, Status.INFEASIBLE, f"{height:.0f} m above the runway, below "
                                    f"final.min_height {self.cfg.final_min_height:.0f} m: no new plan", t0)
            if goal.gliding and previous is not None and previous.flyable and self._on_final(s):
                message = previous.message.removesuffix(ON_FINAL_NOTE) + ON_FINAL_NOTE
                return replace(previous, stamp=s.stamp, message=message, linear_solves=0,
                               solve_time=time.perf_counter() - t0)
            problem = self.problem(s, goal.length)
            warm = previous is not None and previous.ok and previous.result is not None
            outcome = hc.plan(problem, self.options, turn=turn,
                              previous=hc.Candidate(previous.result, previous.stage, "") if warm else None,
                              previous_scale=previous.length / self._unit(s) if warm else 1.0)
            outcome = prefer_branch(outcome, self._remaining(s, previous, goal.length), self.cfg.branch_hysteresis)
            if goal.gliding:
                problem, outcome, goal = self._balance(s, goal, problem, outcome, turn)
            return self._choose(s, goal, problem, outcome, turn, t0)
        except (ArithmeticError, np.linalg.LinAlgError, ValueError) as exc:
            return self._failed(s, Status.NOT_CONVERGED, f"solver failed: {exc}", t0)

    def goal(self, s: StateSample, previous: Plan | None = None, downrange: float = 0.0) -> Goal:
        """The final and the length of a plan from ``s`` (the length a first guess when gliding)."""
        xr, yr = self.cfg.threshold.to_runway(s.x, s.y)
        final = energy.final_length(float(xr), float(yr), self.cfg.final_length)
        if downrange > 0.0 or self.cfg.downrange_mode == "fixed":
            return Goal(final, downrange if downrange > 0.0 else downrange_for(s, self.cfg, previous))
        cfg = self.cfg
        extra = energy.speed_height(s.airspeed, speed(s, cfg))
        height = energy.height_to_spend(s.z - cfg.runway_elevation, extra, cfg.arrival_height, cfg.reserve)
        return Goal(final, cfg.glide_ratio * height, height, extra)

    def _on_final(self, s: StateSample) -> bool:
        """On the final, where the plan in force is kept (a replan would spend a surplus in S-turns near
        the ground, or find the shortened final too tight to turn onto): closer to the threshold along
        the centreline than ``final.length``, within :data:`ON_FINAL_CORRIDOR` x final.length of it
        and heading within :data:`ON_FINAL_HEADING` of the runway course."""
        frame, final = self.cfg.threshold, self.cfg.final_length
        xr, yr = (float(v) for v in frame.to_runway(s.x, s.y))
        heading = abs(float(wrap_angle(frame.heading_to_runway(s.heading))))
        return -final <= xr <= 0.0 and abs(yr) <= ON_FINAL_CORRIDOR * final and heading <= ON_FINAL_HEADING

    def _remaining(self, s: StateSample, previous: Plan | None,
                   length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """What remains of an OK plan in force from the state's progress to its final point, ``(arc, x, y)`` in
        the frame and unit of :meth:`problem` for ``length`` m (in the air mass of now; None without one)."""
        if previous is None or not previous.ok:
            return None
        start, unit = progress(previous, s.x, s.y)[0], self._unit(s)
        keep = (previous.arc_length > start) & (previous.arc_length <= previous.downrange - previous.final_length)
        if np.count_nonzero(keep) < 2:
            return None
        arc = previous.arc_length[keep]
        air = self._air(s, length)
        ax, ay = to_air(previous.x[keep], previous.y[keep], arc - start, self.wind, horizontal_speed(s, self.cfg))
        xr, yr = air.frame.to_runway(ax, ay)
        return (arc - arc[0]) / unit, (np.asarray(xr) + air.final) / unit, np.asarray(yr) / unit

    def _in_air(self, s: StateSample) -> StateSample:
        """The state with its airspeed, not its ground speed (an Odometry sample in a wind: ``v_g - W``)."""
        if not s.over_ground:
            return s
        v = s.airspeed if self.wind == Wind() else float(air_velocity(s.airspeed, s.heading, self.wind)[0])
        return replace(s, airspeed=v, over_ground=False)

    def _air(self, s: StateSample, length: float) -> AirRunway:
        """The runway as the air mass sees it for a plan of ``length`` m from ``s`` (:mod:`.air_path`; still
        air: the runway and the final)."""
        xr, yr = self.cfg.threshold.to_runway(s.x, s.y)
        final = energy.final_length(float(xr), float(yr), self.cfg.final_length)
        return air_runway(self.cfg.threshold, self.wind, horizontal_speed(s, self.cfg), length, final)

    def _air_heading(self, s: StateSample) -> float:
        """The state's air heading (rad, ENU): the heading whose air velocity plus the wind is along its track."""
        if self.wind == Wind():
            return s.heading
        return float(air_heading(s.heading, horizontal_speed(s, self.cfg), self.wind))

    def _shortest_goal(self, s: StateSample, goal: Goal) -> Goal:
        """``goal`` with the length D to the final point plus :data:`BEST_EFFORT_EXCESS`, not the energy's, and
        no height balance asked for (``height`` NaN): the best-effort path's."""
        p, unit = self.problem(s, goal.length), self._unit(s)
        if self.wind == Wind():
            d = hc.shortest_length(p.x0, p.y0, p.psi0, p.limits.radius)
            return replace(goal, length=goal.final + unit * d * (1.0 + BEST_EFFORT_EXCESS), height=math.nan)
        air = self._air(s, goal.length)
        shortest = shortest_air_length(self.cfg.threshold, self.wind, horizontal_speed(s, self.cfg), goal.final,
                                       s.x, s.y, self._air_heading(s), p.limits.radius * unit)
        return replace(goal, length=air.final + (shortest - air.final) * (1.0 + BEST_EFFORT_EXCESS), height=math.nan)

    def _unit(self, s: StateSample) -> float:
        """The solver's length unit for ``s`` (m): its distance to the final point."""
        xr, yr = self.cfg.threshold.to_runway(s.x, s.y)
        final = energy.final_length(float(xr), float(yr), self.cfg.final_length)
        return math.hypot(xr + final, yr)

    def problem(self, s: StateSample, length: float) -> hc.ApproachProblem:
        """The problem :meth:`plan` solves for a state and a path length [m] (the final included; for
        replaying a plan's stages with :func:`homotopy_core.plan`): the state in the frame of the
        final point (the runway frame moved back by the final), in units of its distance to it,
        with the planning limits at its airspeed."""
        air = self._air(s, length)
        frame, final, dist = air.frame, air.final, self._unit(s)
        xr, yr = frame.to_runway(s.x, s.y)
        limits = hc.Limits.of_aircraft(self.cfg.planning_bank, self.cfg.max_roll_rate, speed(s, self.cfg), dist)
        # a length at or below the final is shorter than any path: kept positive, so that D says INFEASIBLE
        core = max((length - final) / dist, SHORTEST_CORE)
        return hc.ApproachProblem(float(xr + final) / dist, float(yr) / dist,
                                  float(frame.heading_to_runway(self._air_heading(s))), core, self.cfg.nodes,
                                  initial_curvature(s, self.cfg) * dist, limits)

    def _balance(self, s: StateSample, goal: Goal, problem: hc.ApproachProblem, outcome: hc.PlanOutcome,
                 turn: str) -> tuple[hc.ApproachProblem, hc.PlanOutcome, Goal]:
        """Glide mode: re-solve the length until the path's height, turns included, is the goal's.

        Each re-solve is a warm :func:`homotopy_core.resize` of the best candidate; if one loses it (a
        barrier solution moved too far), the length is planned again, once (:meth:`_replan`).
        """
        unit, v = self._unit(s), speed(s, self.cfg)
        solves, bound = outcome.linear_solves, outcome.linear_solve_bound + self._balance_bound(turn)
        wings_level, replanned = self.cfg.glide_ratio * goal.height, False
        for _ in range(ENERGY_ITERATIONS):
            best = outcome.best
            if best is None:
                break
            q = energy.kappa_squared_integral(best.result.r, best.result.kappa) / unit
            length = wings_level - self.glide.turn_length(q, v)
            if abs(length - goal.length) <= LENGTH_TOL * abs(length):
                break
            goal = replace(goal, length=length)
            problem = self.problem(s, length)
            outcome = hc.resize(problem, best, self.options)
            solves += outcome.linear_solves
            if outcome.best is None and outcome.status is not hc.SolveStatus.INFEASIBLE and not replanned:
                outcome, replanned = self._replan(problem, best.stage, turn), True
                solves += outcome.linear_solves
        return problem, replace(outcome, linear_solves=solves, linear_solve_bound=bound), goal

    def _replan(self, problem: hc.ApproachProblem, stage: str, turn: str) -> hc.PlanOutcome:
        """The length planned again after a resize lost ``stage``'s candidate: cold, and for a barrier
        solution first by :func:`homotopy_core.plan_with_limits` alone (the unconstrained stage gave no path
        within the limits a little longer, and would cost twice as much; measured over `make
        envelope-energy`'s 4000 states: the same plans, 3 in 4 of these replans without the cold one)."""
        solves = 0
        if stage == hc.LIMITS_INSIDE:
            outcome = hc.plan_with_limits(problem, self.options, turn=turn)
            if outcome.best is not None:
                return outcome
            solves = outcome.linear_solves
        outcome = hc.plan(problem, self.options, turn=turn)
        return replace(outcome, linear_solves=outcome.linear_solves + solves)

    def _choose(self, s: StateSample, goal: Goal, problem: hc.ApproachProblem, outcome: hc.PlanOutcome,
                turn: str, t0: float) -> Plan:
        """The first verified candidate by cost, else the verified geometric fallback, else the failure."""
        unit = self._unit(s)
        done = {"shortest": outcome.shortest * unit + self._air(s, goal.length).final,
                "linear_solves": outcome.linear_solves,
                "linear_solve_bound": outcome.linear_solve_bound}
        if outcome.status is hc.SolveStatus.INFEASIBLE:
            # the planner's best-effort solve only at no solve yet (D said no at once): the bound holds
            plan = self._infeasible(s, goal, problem, done["shortest"], turn if outcome.linear_solves == 0 else "")
            done["linear_solves"] += plan.linear_solves
            return replace(plan, solve_time=time.perf_counter() - t0, **done)
        rejected = []
        for candidate in outcome.candidates:
            if not candidate.within_limits:
                break
            plan = self.candidate_plan(s, candidate, goal)
            check = self._verify(s, plan)
            if check.ok:
                return replace(plan, solve_time=time.perf_counter() - t0, **done)
            rejected.append(f"{candidate.stage}: {check.failures[0]}")
        fallback = self._geometric(s, goal, outcome.flyable, turn)
        if fallback is not None:
            return replace(fallback, solve_time=time.perf_counter() - t0, **done)
        return replace(self._failure(s, goal, outcome, rejected), solve_time=time.perf_counter() - t0, **done)

    def _infeasible(self, s: StateSample, goal: Goal, problem: hc.ApproachProblem, shortest: float,
                    turn: str) -> Plan:
        """Below D: INFEASIBLE with D (fixed mode) or the height it is short by, and the best-effort path."""
        if not goal.gliding:
            return self._failed(s, Status.INFEASIBLE,
                                f"shortest flyable path D = {shortest:.0f} m > downrange {goal.length:.0f} m", 0.0)
        plan, solves = self._best_effort(s, goal, problem, turn)
        if plan is None:
            short = max(shortest - goal.length, 0.0) / self.cfg.glide_ratio
            return replace(self._failed(s, Status.INFEASIBLE, f"short by {short:.0f} m of height: the shortest flyable "
                                        f"path D = {shortest:.0f} m is longer than the {goal.length:.0f} m the glide "
                                        "allows", 0.0), linear_solves=solves)
        message = (f"short by {self.cfg.reserve - plan.height_margin:.0f} m of height: the shortest flyable path, "
                   f"{plan.downrange:.0f} m (D = {shortest:.0f} m), is longer than the {goal.length:.0f} m the glide "
                   f"allows (turns counted) keeping the {self.cfg.reserve:.0f} m reserve; flying it toward the "
                   f"threshold, {plan.height_margin:+.0f} m from the arrival height")
        return replace(plan, status=Status.INFEASIBLE, message=message, linear_solves=solves)

    def _best_effort(self, s: StateSample, goal: Goal, problem: hc.ApproachProblem,
                     turn: str) -> tuple[Plan | None, int]:
        """The shortest flyable path toward the threshold, if one is found, and the linear solves used: with a
        ``turn`` the planner's path of length D (1 + :data:`BEST_EFFORT_EXCESS`) if verified, else the shortest
        geometric one (if not a loop)."""
        shortest, solves = self._shortest_goal(s, goal), 0
        if turn:
            near = self.problem(s, shortest.length)
            plan = self._choose(s, shortest, near, hc.plan(near, self.options, turn=turn), turn, 0.0)
            if plan.flyable:
                return plan, plan.linear_solves
            solves = plan.linear_solves
        if self.wind != Wind():
            return None, solves  # the geometric path's length would move its target: the planner's path only
        lim, unit = problem.limits, self._unit(s)
        length = hc.approach.geometric.shortest_flyable_length(problem.x0, problem.y0, problem.psi0, problem.kappa0,
                                                      lim.kappa_max, lim.rate_max)
        if not length <= BEST_EFFORT_MAX * hc.shortest_length(problem.x0, problem.y0, problem.psi0, lim.radius):
            return None, solves  # NaN, inf, or a loop
        for slack in BEST_EFFORT_SLACKS:
            path = hc.flyable_path(problem.x0, problem.y0, problem.psi0, problem.kappa0, length * (1.0 + slack),
                                   lim.kappa_max, lim.rate_max, self.cfg.nodes)
            plan = self._flyable_plan(s, replace(shortest, length=path.length * unit + goal.final), path,
                                      hc.Scaling(unit), "")
            if plan is not None:
                return plan, solves
        return None, solves

    def _verify(self, s: StateSample, plan: Plan) -> hc.Verification:
        """The independent check on the air path (the ground path in still air): from the state at its air
        heading to the air runway's threshold on its course (:mod:`.air_path`)."""
        frame, cfg = self._air(s, plan.downrange).frame, self.cfg
        gliding = math.isfinite(plan.height_to_spend)
        glide = (plan.height_to_spend, cfg.glide_ratio, cfg.induced_share) if gliding else None
        return hc.verify_path(plan.arc_length, plan.air_x, plan.air_y, plan.air_heading, plan.curvature,
                              plan.curvature_rate, plan.bank_angle, start=(s.x, s.y, self._air_heading(s)),
                              end=(frame.x, frame.y, frame.course),
                              length=plan.downrange, airspeed=plan.airspeed, max_bank=cfg.max_bank,
                              max_roll_rate=cfg.max_roll_rate, glide=glide)

    def candidate_plan(self, s: StateSample, candidate: hc.Candidate, goal: Goal) -> Plan:
        """A candidate of :func:`homotopy_core.plan` on :meth:`problem` as an ENU plan in SI with its final
        (status OK, not verified: :meth:`plan` verifies it)."""
        r, unit = candidate.result, self._unit(s)
        scale, air = hc.Scaling(unit), self._air(s, goal.length)
        return self._enu_plan(s, Status.OK, "ok", goal, air, scale.to_metres(r.r), scale.to_metres(r.x) - air.final,
                              scale.to_metres(r.y), r.psi, scale.curvature_to_si(r.kappa),
                              scale.curvature_rate_to_si(r.u), cost=scale.cost_to_si(r.cost),
                              residual_norm=r.residual_norm, turn_direction=r.turn_direction, result=r,
                              length=unit, stage=candidate.stage)

    def _enu_plan(self, s: StateSample, status: Status, message: str, goal: Goal, air: AirRunway, arc: np.ndarray,
                  xr: np.ndarray, yr: np.ndarray, psi: np.ndarray, kappa: np.ndarray, u: np.ndarray,
                  **fields: object) -> Plan:
        """A path to the final point (the frame of the air runway ``air``, SI) -> the ENU plan with its final,
        drifted onto the ground by the wind (:func:`.air_path.to_ground`), bank angle and rate at the plan's
        airspeed from the air path's curvature, and the height along it by the glide model."""
        arc, xr, yr, psi, kappa, u = energy.with_final(arc, xr, yr, psi, kappa, u, air.final,
                                                       energy.final_samples(air.final, arc[-1], self.cfg.nodes))
        frame, v, w = air.frame, speed(s, self.cfg), self.wind
        ax, ay = frame.to_enu(xr, yr)
        psi_a = frame.heading_to_enu(psi)
        if w == Wind():
            x, y, track = ax, ay, psi_a
        else:
            vh = horizontal_speed(s, self.cfg)
            (x, y), track = to_ground(ax, ay, arc, w, vh), ground_track(psi_a, vh, w)
        bank = hc.bank_angle(kappa, v)
        height = self.glide.height_profile(arc, bank, s.z) + goal.speed_height * arc / arc[-1]
        margin = height[-1] - self.cfg.runway_elevation - self.cfg.arrival_height
        return Plan(status=status, message=message, frame_id=s.frame_id, stamp=s.stamp, downrange=float(arc[-1]),
                    airspeed=v, arc_length=arc, x=x, y=y, heading=track, curvature=kappa,
                    curvature_rate=u, bank_angle=bank, bank_rate=hc.bank_rate(kappa, u, v), height=height,
                    air_x=ax, air_y=ay, air_heading=psi_a, wind=(float(w.east), float(w.north)),
                    height_margin=float(margin), height_to_spend=goal.height, final_length=goal.final, **fields)

    def _geometric(self, s: StateSample, goal: Goal, inside: hc.GeometricPath | None, turn: str) -> Plan | None:
        """The verified geometric fallback, or None: the path the planner's last stage built a little inside
        the limits (``inside``), else one built at the limits; in glide mode its length re-balanced."""
        scale = hc.Scaling(self._unit(s))
        plan = None if inside is None else self._flyable_plan(s, goal, inside, scale, GEOMETRIC_MESSAGE)
        for _ in range(ENERGY_ITERATIONS if plan is None else 0):
            problem = self.problem(s, goal.length)  # in a wind the target moves with the length
            lim = problem.limits
            path = hc.flyable_path(problem.x0, problem.y0, problem.psi0, problem.kappa0,
                                   problem.rf, lim.kappa_max, lim.rate_max, self.cfg.nodes,
                                   turn=hc.GEOMETRIC_TURN[turn])
            plan = self._flyable_plan(s, goal, path, scale, GEOMETRIC_MESSAGE)
            if plan is not None or not (goal.gliding and path.ok):
                break
            q = energy.kappa_squared_integral(scale.to_metres(path.s), scale.curvature_to_si(path.kappa))
            turns = self.glide.turn_length(q, speed(s, self.cfg))
            goal = replace(goal, length=self.cfg.glide_ratio * goal.height - turns)
        return plan

    def _flyable_plan(self, s: StateSample, goal: Goal, path: hc.GeometricPath, scale: hc.Scaling,
                      message: str) -> Plan | None:
        """A geometric path to the final point (lengths in ``scale``'s unit) as a plan, if built and verified."""
        if not path.ok:
            return None
        arc, kappa, u = scale.to_metres(path.s), scale.curvature_to_si(path.kappa), scale.curvature_rate_to_si(path.u)
        air = self._air(s, goal.length)
        plan = self._enu_plan(s, Status.OK, message, goal, air, arc, scale.to_metres(path.x) - air.final,
                              scale.to_metres(path.y), path.psi, kappa, u, cost=float(np.trapezoid(0.5 * u**2, arc)),
                              turn_direction=path.turn_direction, source="geometric")
        return plan if self._verify(s, plan).ok else None

    def _failure(self, s: StateSample, goal: Goal, outcome: hc.PlanOutcome, rejected: list[str]) -> Plan:
        """No verified plan: NOT_CONVERGED with the reason, and the best attempt's arrays if it has any."""
        reasons = "; ".join(f"turn {c.result.turn_direction:+d} ({c.stage}): {c.violation}"
                            for c in outcome.candidates[:MESSAGE_CANDIDATES])
        message = f"no verified path within the limits ({'; '.join([*rejected, reasons]) or outcome.message})"
        best = outcome.candidates[0] if outcome.candidates else None
        if best is None or not np.isfinite(best.result.x).all():
            return self._failed(s, Status.NOT_CONVERGED, message, 0.0)
        return replace(self.candidate_plan(s, best, goal), status=Status.NOT_CONVERGED, message=message)

    def _failed(self, s: StateSample, status: Status, reason: str, t0: float) -> Plan:
        return Plan(
            status=status, message=reason, frame_id=s.frame_id, stamp=s.stamp, solve_time=time.perf_counter() - t0
        )
