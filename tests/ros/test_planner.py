"""The planner's warm starts (homotopy_guidance.planner, no ROS): which branch is continued, and
what happens when continuing it fails.

A replan solves both 2 pi branches of the heading (a right and a left turn onto the threshold).
The branch that continues the plan in force is the one within pi of the heading the
re-gridded plan starts with (homotopy_core.guess_heading): it starts from that plan; if it
does not converge from there it is solved again from the straight line. The closed-loop
flights of the four bundled scenarios (`python
homotopy_guidance/homotopy_guidance/scenarios/make_fixtures.py`) had 17 failed replans
before these rules, some mid-flight, and 6 after, all in the last 3 s.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import homotopy_core as hc
from homotopy_guidance.config import settings_from
from homotopy_guidance.params import load_params_file
from homotopy_guidance.planner import Plan, Planner, StateSample, downrange_for, initial_curvature

SCENARIOS = Path(__file__).resolve().parents[2] / "homotopy_guidance" / "homotopy_guidance" / "scenarios"


def planner_of(name: str) -> Planner:
    return Planner(settings_from(load_params_file(SCENARIOS / f"{name}.yaml")).guidance)


def state_on(plan: Plan, i: int, stamp: float) -> StateSample:
    """The aircraft exactly on the plan at node i, banked as the plan says there."""
    return StateSample(stamp, plan.frame_id, float(plan.x[i]), float(plan.y[i]), 500.0,
                       float(plan.heading[i]), plan.airspeed, float(plan.bank_angle[i]))


def test_the_branch_through_zero_heading_continues_the_plan_in_force():
    """On the downwind-right path the runway-frame heading passes through 0 before the
    threshold: a replan just before has psi0 > 0 (branch [0, 2 pi)), one just after psi0 < 0
    (branch [-2 pi, 0)), yet it continues the same turn. It must start from the plan in force
    (before this rule it was cold-started, and in the recorded flight failed for 4 s)."""
    planner = planner_of("downwind_right")
    first = planner.plan(StateSample(0.0, "map", -2000.0, -1000.0, 500.0, math.radians(-135.0), 60.0))
    assert first.ok
    psi = np.array([planner.cfg.threshold.heading_to_runway(first.heading[i]) for i in range(len(first.x))])
    crossing = int(np.flatnonzero((psi[:-1] > 0.0) & (psi[1:] <= 0.0))[0])
    before = planner.plan(state_on(first, crossing - 2, 20.0), first)
    assert before.ok and before.result.psi0 > 0.0, before.message
    after = planner.plan(state_on(first, crossing + 3, 25.0), before)
    assert after.ok, after.message
    assert after.result.psi0 < 0.0
    assert after.result.costate_solves == 0  # warm-started from `before`: no costate estimate


def test_a_warm_start_that_fails_is_retried_from_the_straight_line():
    """straight_in: the first plan (wings level, 400 m off the centreline) as the guess for a
    state of the recorded flight 15 s later (heading -7 deg, 440 m off). From that guess the
    homotopy does not converge (the premise, checked below); from the straight line it does."""
    planner = planner_of("straight_in")
    first = planner.plan(StateSample(10.0, "map", -6000.0, -400.0, 510.0, 0.0, 55.0))
    assert first.ok
    s = StateSample(25.0, "map", -5179.53, -441.80, 441.49, -0.124069, 55.0, 0.057387)
    problem, psi_r, dist = nondimensional(planner, s, first)
    assert abs(psi_r - first.result.psi0) < math.pi  # the left branch continues the plan in force
    warm = hc.solve(problem, planner.options, guess=first.result, guess_length_scale=first.length / dist)
    assert not warm.converged
    replan = planner.plan(s, first)
    assert replan.ok, replan.message
    assert math.isclose(replan.result.psi0, psi_r, abs_tol=1e-12)
    assert replan.result.costate_solves == 1  # the straight line's costate estimate: the retry


def nondimensional(planner: Planner, s: StateSample, previous: Plan) -> tuple[hc.ApproachProblem, float, float]:
    """The left-branch problem the planner solves for ``s`` (as Planner.plan builds it)."""
    xr, yr = planner.cfg.threshold.to_runway(s.x, s.y)
    psi_r = planner.cfg.threshold.heading_to_runway(s.heading)
    dist = math.hypot(xr, yr)
    rf = downrange_for(s, planner.cfg, previous) / dist
    kappa0 = initial_curvature(s, planner.cfg) * dist
    return hc.ApproachProblem(xr / dist, yr / dist, psi_r, rf, planner.cfg.nodes, kappa0), psi_r, dist
