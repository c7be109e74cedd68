"""The guidance state machine shared by the node and the replay: which sample to plan, what to command.

Thread-safe: the node's planning thread calls :meth:`Guidance.plan` while its executor thread
calls :meth:`Guidance.accept` and :meth:`Guidance.command`. No ROS import.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import replace

from .config import Settings, same_geometry
from .planner import Command, Plan, Planner, StateSample, Status, progress, state_reason

CLOCK_RACE = 0.05
"""Seconds by which a state may seem received after the time a command or diagnostics is computed for,
without that counting as the clock going back (two callbacks' clock readings, sub-millisecond apart;
a restarted bag or simulation jumps back by far more)."""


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
        """Plan from ``s`` (slow: call from a worker); the plan is put in force if OK, or if it is the
        best-effort path of a state short of energy (INFEASIBLE with a path to fly)."""
        with self._lock:
            previous, planner, geometry = self.plan_in_force, self.planner, self._geometry
            self._planned_sample, self._planned_at = s, now
        p = planner.plan(s, previous)
        with self._lock:
            if geometry != self._geometry:
                return p  # made for the runway or downrange before a change
            self.last_attempt = p
            if p.flyable:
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
            return replace(c, status=Status.INVALID_INPUT)
        if c.status is Status.OK and attempt is not None and not attempt.ok:
            return replace(c, status=attempt.status)
        return c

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


def build_guidance(settings: Settings, note: Callable[[str], None] | None = None) -> Guidance:
    """The Guidance the node builds in on_configure: the planner warmed up (``note`` is told before: it may
    take a while on a cold numba cache)."""
    planner = Planner(settings.guidance)
    if note is not None:
        note("compiling/loading the solver (numba; up to ~20 s on a cold cache) ...")
    planner.warm_up()
    return Guidance(planner, settings.replan_period, settings.input_timeout)
