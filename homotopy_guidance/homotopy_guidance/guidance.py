"""The guidance state machine shared by the node and the replay: which sample to plan, what to command.

Thread-safe: the node's planning thread calls :meth:`Guidance.plan` while its executor thread
calls :meth:`Guidance.accept` and :meth:`Guidance.command`. No ROS import.

**Replanning policy** (one place; parameters in brackets):

- *When to replan* (:meth:`Guidance.due`): at once without a plan in force; then from the latest
  state ``replan_period`` after the last plan, or at once when the aircraft is farther than
  ``replan_deviation`` from the plan in force.
- *When to stop* (capture, :meth:`Guidance.captured`): no replan once the aircraft is on the plan
  in force's stabilised final, within ``guidance.capture_time`` of flight to its end, or below
  ``final.min_height``, while within :data:`CAPTURE_CORRIDOR` x ``replan_deviation`` of the plan.
  The plan in force and the path following carry it in: a replan there could only add turns near
  the ground, and one that fails would leave nothing better.
- *What a failed replan leaves in force*: the plan in force (an OK plan, or a best-effort path when
  short of energy) stays; the commands carry the failed attempt's status.
- *A best-effort path* (short of energy: the shortest path at the planning bank) replaces the plan in
  force only if it reaches the threshold sooner, or the aircraft is farther than ``replan_deviation``
  from the plan in force (:meth:`Guidance.keeps`). One that is longer than what remains of a plan the
  aircraft is on is a worse way to spend too little height: in gusts, a plan that turns at the planning
  bank is soon out of reach of another at that bank (the shortest of those may be a loop), while the
  follower still flies it within its command limit (``limits.max_bank - limits.command_margin``).
- *What the command does then*: the same as ever, the plan's feed-forward bank at the aircraft's
  progress plus the path following's bounded correction of the error
  (:class:`~homotopy_guidance.following.PathFollower`; ``guidance.l1_period``,
  ``guidance.l1_damping``, ``guidance.max_correction``), within ``limits.max_bank`` less
  ``limits.command_margin`` (5 deg below ``final.min_height``) and ``limits.max_roll_rate``. Wings level
  only without any plan, or on STALE input.
- *Turn branch*: a replan keeps the branch in force (the candidate nearest what remains of the plan
  in force: turn direction, side of an S-turn) unless another cuts the cost by more than
  ``guidance.branch_hysteresis`` (:func:`~homotopy_guidance.planner.prefer_branch`).
- *Glide*: plans use the online estimate of E0 from the flown descent
  (:class:`~homotopy_guidance.glide_estimate.GlideEstimator`; ``glide.*``) in glide mode.
- *Wind*: plans are made in the air mass (:mod:`~homotopy_guidance.air_path`) of the wind in use
  (:meth:`Guidance.wind_now`): the ``wind`` topic's mean (:class:`~homotopy_guidance.wind.WindFilter`,
  ``wind.time_constant``), held ``wind.hold`` s once the latest estimate is older than
  ``wind.timeout``, then the ``wind.east`` / ``wind.north`` parameters (``wind.source``
  ``parameter``: those only). The topic's scatter about its mean is the gusts' rms sigma_g: a plan
  keeps ``glide.gust_reserve`` x V sigma_g / g of height on top of ``glide.reserve``; the glide
  estimate takes the topic's latest sample (gusts and vertical part) to take out the air mass's work.
  A change of the wind in use by more than ``wind.replan_change`` since the latest planning attempt,
  when a state comes, makes a replan due (not once captured): a state, not the wind message, so that
  the wind and the states may come in any order. A bad wind (non-finite, beyond 100 m/s) is counted
  and changes nothing.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import replace

from homotopy_core import STANDARD_GRAVITY

from .air_path import MAX_WIND
from .config import GuidanceConfig, Settings, same_geometry
from .energy import GlideModel
from .following import FollowingParams, PathFollower
from .glide_estimate import GlideEstimateParams, GlideEstimator
from .params import BY_FIELD
from .planner import Command, Plan, Planner, StateSample, Status, progress, speed, state_reason
from .wind import Wind, WindFilter, WindSample, air_velocity, ground_speed

CLOCK_RACE = 0.05
"""Seconds by which a state may seem received after the time a command or diagnostics is computed for,
without that counting as the clock going back (two callbacks' clock readings, sub-millisecond apart;
a restarted bag or simulation jumps back by far more)."""


CAPTURE_CORRIDOR = 4.0
"""Capture holds within this many times ``replan_deviation`` of the plan in force: the path following brings
the aircraft back from there (a 200 m step settles in ~23 s, docs/following.md); farther, a new plan is due."""
KEPT_NOTE = "; the plan in force is kept: it reaches the threshold sooner"
"""Appended to the message of a best-effort path that leaves the plan in force (:meth:`Guidance.keeps`)."""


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
        self.follower = PathFollower(following_params(planner.cfg))
        self.estimator = GlideEstimator(estimate_params(planner.cfg))
        self._commanded_at = math.nan
        """Time of the last committed command (the rate limit's dt)."""
        self._wind: WindSample | None = None
        self._wind_received_at = -math.inf
        self._wind_filter = WindFilter(planner.cfg.wind_time_constant)
        """The topic's mean wind (planned in) and gust rms (reserved for)."""
        self._estimated_in_topic = False
        """Whether the glide estimate's latest sample had the topic's wind (else the parameters')."""
        self._planned_wind = Wind()
        """The wind the latest planning attempt was made in."""
        self._wind_changed = False
        """Whether the wind when the latest sample came differs from it by more than wind.replan_change."""
        self.wind_rejections = 0
        self.last_wind_rejection = ""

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
            self._wind_changed = self._wind_change(now) > self.planner.cfg.wind_replan_change
            air, topic = self._air_motion(now)
            if topic != self._estimated_in_topic:  # the wind's source changed: its step is no gust
                self.estimator.restart()
                self._estimated_in_topic = topic
            speed = float(air_velocity(s.airspeed, s.heading, Wind(air[0], air[1]))[0]) if s.over_ground else s.airspeed
            self.estimator.update(s.stamp, s.x, s.y, s.z, speed, s.bank, s.heading, air)
            return ""

    def accept_wind(self, w: WindSample, now: float) -> str:
        """Take a wind estimate (topic ``wind``); returns the rejection reason ('' if accepted)."""
        reason = wind_sample_reason(w)
        with self._lock:
            if reason:
                self.wind_rejections += 1
                self.last_wind_rejection = reason
                return reason
            self._wind, self._wind_received_at = w, now
            self._wind_filter.update(w.stamp, w.east, w.north, w.sigma)
            return ""

    def wind_now(self, now: float) -> tuple[Wind, str, bool]:
        """The wind plans are made in now: (wind, where it comes from, whether that is a warning)."""
        with self._lock:
            return self._wind_at(now)

    def _wind_at(self, now: float) -> tuple[Wind, str, bool]:
        cfg = self.planner.cfg
        param = Wind(cfg.wind_east, cfg.wind_north)
        if cfg.wind_source == "parameter":
            return param, "parameter", False
        w = self._wind
        if w is None:
            return param, "parameter (no wind received)", False
        age = now - self._wind_received_at
        age = 0.0 if -CLOCK_RACE <= age < 0.0 else age
        mean = self._wind_filter.mean or Wind(w.east, w.north)
        if 0.0 <= age <= cfg.wind_timeout:
            return mean, "topic", False
        if 0.0 <= age <= cfg.wind_timeout + cfg.wind_hold:
            return mean, f"topic, held: {age:.1f} s old (wind.timeout {cfg.wind_timeout:g} s)", True
        return param, f"parameter: the topic's wind is {age:.1f} s old", True

    def _gust_rms(self, now: float) -> float:
        """The gusts' rms in the topic's wind while it is planned with (m/s; 0 otherwise)."""
        return self._wind_filter.rms if self._wind_at(now)[1].startswith("topic") else 0.0

    def _air_motion(self, now: float) -> tuple[tuple[float, float, float], bool]:
        """The air mass's velocity for the glide estimate (m/s, east, north, up): the topic's latest sample, gusts
        and vertical part included, while the topic's wind is in use; else the wind in use. And whether it is
        the topic's."""
        wind, source, _ = self._wind_at(now)
        if self._wind is not None and source.startswith("topic"):
            return (self._wind.east, self._wind.north, self._wind.up), True
        return (wind.east, wind.north, 0.0), False

    def _wind_change(self, now: float) -> float:
        """|wind in use - the latest attempt's| (m/s)."""
        wind = self._wind_at(now)[0]
        return math.hypot(wind.east - self._planned_wind.east, wind.north - self._planned_wind.north)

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
            self.follower.params = following_params(planner.cfg)
            self.estimator.params = estimate_params(planner.cfg)
            self._wind_filter.time_constant = planner.cfg.wind_time_constant

    def due(self, now: float) -> StateSample | None:
        """The sample to plan from now, or None (fresh input and a reason to replan needed)."""
        with self._lock:
            s, plan = self.latest, self.plan_in_force
            if s is None or s is self._planned_sample or self._stale(now):
                return None
            if plan is None:
                return s
            if self._captured(s, plan):
                return None
            if self._wind_changed:
                return s
            if not 0.0 <= now - self._planned_at < self.replan_period:
                return s  # the period is over, or the clock went back
            return s if progress(plan, s.x, s.y)[2] > self.planner.cfg.replan_deviation else None

    def captured(self) -> bool:
        """Whether replanning has stopped (module docstring: capture) for the latest state."""
        with self._lock:
            s, plan = self.latest, self.plan_in_force
            return s is not None and plan is not None and self._captured(s, plan)

    def _captured(self, s: StateSample, plan: Plan) -> bool:
        """Capture (module docstring), for an aircraft within CAPTURE_CORRIDOR x replan_deviation of the plan
        (one far from it, e.g. a restarted simulation, is planned for again)."""
        cfg = self.planner.cfg
        _, remaining, off = progress(plan, s.x, s.y)
        if not off <= CAPTURE_CORRIDOR * cfg.replan_deviation:
            return False
        return (s.z - cfg.runway_elevation < cfg.final_min_height or remaining <= plan.final_length
                or remaining <= cfg.capture_time * speed(s, cfg))

    def plan(self, s: StateSample, now: float) -> Plan:
        """Plan from ``s`` (slow: call from a worker); the plan is put in force if OK, or if it is the
        best-effort path of a state short of energy (INFEASIBLE with a path to fly)."""
        with self._lock:
            previous, planner, geometry = self.plan_in_force, self.planner, self._geometry
            self._planned_sample, self._planned_at = s, now
            ratio, wind, reserve = self.estimator.glide_ratio, self._wind_at(now)[0], self._reserve(s, now)
            self._planned_wind, self._wind_changed = wind, False
        p = planner.adjusted(glide_ratio=ratio, wind_east=wind.east, wind_north=wind.north, reserve=reserve).plan(
            s, previous)
        with self._lock:
            if geometry != self._geometry:
                return p  # made for the runway or downrange before a change
            kept = self.keeps(previous, p, s)
            if kept:
                p = replace(p, message=p.message + KEPT_NOTE)
            self.last_attempt = p
            if p.flyable and not kept:
                self.plan_in_force = p
        return p

    def keeps(self, in_force: Plan | None, p: Plan, s: StateSample) -> bool:
        """Whether best-effort ``p`` (from ``s``) leaves ``in_force`` in force (module docstring): a flyable plan
        in force within ``replan_deviation`` of ``s`` whose remainder is shorter than ``p``."""
        if not p.best_effort or in_force is None or not in_force.flyable:
            return False
        _, remaining, off = progress(in_force, s.x, s.y)
        return off <= self.planner.cfg.replan_deviation and remaining < p.downrange

    def _reserve(self, s: StateSample, now: float) -> float:
        """glide.reserve plus the gusts': k V sigma_g / g (k = glide.gust_reserve), m of height, within the
        parameter's range (a wild wind estimate must not make the configuration invalid)."""
        cfg = self.planner.cfg
        gusts = cfg.gust_reserve * speed(s, cfg) * self._gust_rms(now) / STANDARD_GRAVITY
        return min(cfg.reserve + gusts, BY_FIELD["reserve"].high)

    def command(self, now: float, commit: bool = True) -> Command:
        """Bank command now: the path following of the plan in force, or wings level when input is stale
        or no plan exists. ``commit=False`` (diagnostics): the same without moving the rate limit's state.

        Status, by priority: STALE (wings level) when the input is older than input_timeout;
        INVALID_INPUT when the latest received sample was rejected (still following the plan
        in force, or wings level without one); NO_PLAN (wings level); the latest planning
        attempt's failure status while following the plan in force; OK.
        """
        with self._lock:
            s, plan, attempt = self.latest, self.plan_in_force, self.last_attempt
            stale, rejected, cfg = self._stale(now), self.latest_rejected, self.planner.cfg
            c = self._follow(plan, s, cfg, now, commit) if not stale else None
            if stale and commit:
                self.follower.reset(0.0)
                self._commanded_at = now
        if c is None:
            c = Command(Status.STALE if s is not None else Status.NO_PLAN, 0.0, 0.0, math.nan)
        if rejected and c.status is not Status.STALE:
            return replace(c, status=Status.INVALID_INPUT)
        if c.status is Status.OK and attempt is not None and not attempt.ok:
            return replace(c, status=attempt.status)
        return c

    def _follow(self, plan: Plan | None, s: StateSample | None, cfg: GuidanceConfig, now: float,
                commit: bool) -> Command:
        """The path follower's command on the plan in force (NO_PLAN, wings level, without one); under the lock."""
        follower = self.follower
        previous = follower.previous
        if plan is None or not plan.flyable or s is None:
            if commit:
                follower.reset(0.0)
                self._commanded_at = now
            return Command(Status.NO_PLAN, 0.0, 0.0, math.nan)
        dt = now - self._commanded_at if math.isfinite(self._commanded_at) else 0.0
        low = s.z - cfg.runway_elevation < cfg.final_min_height
        f = follower.command(plan, s.x, s.y, s.heading, self._ground_speed(s, cfg, now), dt, low)
        if commit:
            self._commanded_at = now
        else:
            follower.previous = previous
        return Command(Status.OK, f.bank, f.bank_rate, max(f.error.remaining, 0.0), f.error.cross_track,
                       plan.height_margin, f.correction)

    def _ground_speed(self, s: StateSample, cfg: GuidanceConfig, now: float) -> float:
        """The path following's speed: over the ground (an Odometry's own, or the airspeed along the track in the
        wind in use; the airspeed where no heading holds the track)."""
        if s.over_ground:
            return s.airspeed
        v = float(ground_speed(s.heading, speed(s, cfg), self._wind_at(now)[0]))
        return v if v > 0.0 else speed(s, cfg)

    def diagnostic_values(self, now: float) -> tuple[dict[str, str], str]:
        """The path following's, the glide estimate's and the wind's key-values for /diagnostics, and a
        warning ('' if none: an old wind held or replaced by the parameters)."""
        with self._lock:
            wind, source, warn = self._wind_at(now)
            captured = self.latest is not None and self.plan_in_force is not None and \
                self._captured(self.latest, self.plan_in_force)
            values = {**self.estimator.diagnostics(), "captured": str(captured).lower(),
                      "wind east [m/s]": f"{wind.east:.2f}", "wind north [m/s]": f"{wind.north:.2f}",
                      "wind gust rms [m/s]": f"{self._gust_rms(now):.2f}",
                      "wind source": source, "wind rejections": str(self.wind_rejections),
                      "last wind rejection": self.last_wind_rejection}
            return values, (f"wind: {source}" if warn else "")

    def input_age(self, now: float) -> float:
        """Seconds since the latest accepted state (0 for one received a moment 'after' ``now``: see _age)."""
        with self._lock:
            return self._age(now)

    def _age(self, now: float) -> float:
        """now - received_at; a state received up to CLOCK_RACE after ``now`` counts as received at ``now``
        (a callback read the clock, then another accepted a state before it took the lock)."""
        age = now - self.received_at
        return 0.0 if -CLOCK_RACE <= age < 0.0 else age

    def _stale(self, now: float) -> bool:
        """Input older than input_timeout, or received 'after' now (the clock went back)."""
        return not 0.0 <= self._age(now) <= self.input_timeout


def wind_sample_reason(w: WindSample) -> str:
    """Why a wind estimate cannot be used, or ''."""
    values = (w.stamp, w.east, w.north)
    if not all(math.isfinite(v) for v in values):
        return f"non-finite wind ({w.east}, {w.north}) m/s or stamp {w.stamp}"
    if math.hypot(w.east, w.north) > MAX_WIND:
        return f"wind {math.hypot(w.east, w.north):.1f} m/s is beyond {MAX_WIND:g} m/s"
    return ""


def following_params(cfg: GuidanceConfig) -> FollowingParams:
    """The path follower's parameters from a configuration."""
    return FollowingParams(cfg.l1_period, cfg.l1_damping, cfg.max_correction, cfg.command_bank, cfg.max_roll_rate)


def estimate_params(cfg: GuidanceConfig) -> GlideEstimateParams:
    """The glide estimator's parameters from a configuration (weight 0 in fixed mode: no glide to plan)."""
    weight = cfg.estimate_weight if cfg.downrange_mode == "glide" else 0.0
    return GlideEstimateParams(GlideModel(cfg.glide_ratio, cfg.induced_share), weight, cfg.worse_time_constant,
                               cfg.better_time_constant)


def build_guidance(settings: Settings, note: Callable[[str], None] | None = None) -> Guidance:
    """The Guidance the node builds in on_configure: the planner warmed up (``note`` is told before: it may
    take a while on a cold numba cache)."""
    planner = Planner(settings.guidance)
    if note is not None:
        note("compiling/loading the solver (numba; up to ~20 s on a cold cache) ...")
    planner.warm_up()
    return Guidance(planner, settings.replan_period, settings.input_timeout)
