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
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

import homotopy_core as hc

from .config import GuidanceConfig
from .frames import polyline_progress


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


def initial_curvature(s: StateSample, cfg: GuidanceConfig) -> float:
    """Curvature (1/m) the aircraft is flying now, from its bank (clamped to the limit).

    A plan starts from it, so a replan mid-turn continues the turn instead of commanding
    wings level (seed Eq. 18 inverted).
    """
    bank = min(max(s.bank, -cfg.max_bank), cfg.max_bank)
    return hc.curvature_from_bank(bank, speed(s, cfg))


def downrange_for(s: StateSample, cfg: GuidanceConfig, previous: Plan | None) -> float:
    """Path length to fly from this state (m).

    ``glide``: the glide ratio x the height above the runway. ``fixed``: the configured length for
    the first plan, then what remains of the plan in force at the aircraft's progress.
    """
    if cfg.downrange_mode == "glide":
        return cfg.glide_ratio * (s.z - cfg.runway_elevation)
    if previous is not None and previous.ok:
        return progress(previous, s.x, s.y)[1]
    return cfg.downrange_length


def progress(plan: Plan, x: float, y: float) -> tuple[float, float, float]:
    """Projection of (x, y) on the plan polyline: (arc length, remaining, distance)."""
    s, off = polyline_progress(plan.x, plan.y, plan.arc_length, x, y)
    return s, float(plan.downrange - s), off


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
        threshold = self.cfg.threshold
        xr, yr = threshold.to_runway(s.x, s.y)
        psi_r = threshold.heading_to_runway(s.heading)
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
        message = best.message
        if not ok and len(plans) > 1:
            message = "; ".join(f"turn {p.turn_direction:+d}: {p.message}" for p in plans)
        return replace(best, message=message, solve_time=time.perf_counter() - t0)

    def _to_plan(self, s: StateSample, r: hc.ApproachResult, length: float, dist: float) -> Plan:
        """Nondimensional result -> ENU plan in SI, with the limit checks."""
        cfg = self.cfg
        scale = hc.Scaling(dist)
        v = speed(s, cfg)
        x, y = cfg.threshold.to_enu(scale.to_metres(r.x), scale.to_metres(r.y))
        kappa = scale.curvature_to_si(r.kappa)
        u = scale.curvature_rate_to_si(r.u)
        bank, rate = hc.bank_angle(kappa, v), hc.bank_rate(kappa, u, v)
        status, message = (Status.OK, "ok") if r.converged else (Status.NOT_CONVERGED, r.message)
        if r.converged:
            status, message = self._limit_check(bank, rate)
        return Plan(
            status=status,
            message=message,
            frame_id=s.frame_id,
            stamp=s.stamp,
            downrange=length,
            cost=scale.cost_to_si(r.cost),
            residual_norm=r.residual_norm,
            linear_solves=r.linear_solves,
            turn_direction=r.turn_direction,
            airspeed=v,
            arc_length=scale.to_metres(r.r),
            x=x,
            y=y,
            heading=cfg.threshold.heading_to_enu(r.psi),
            curvature=kappa,
            curvature_rate=u,
            bank_angle=bank,
            bank_rate=rate,
            result=r,
            length=dist,
        )

    def _limit_check(self, bank_angle: np.ndarray, bank_rate: np.ndarray) -> tuple[Status, str]:
        bank = float(np.max(np.abs(bank_angle)))
        rate = float(np.max(np.abs(bank_rate)))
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
