"""The planner (homotopy_guidance.planner, no ROS): warm starts, and the constrained planning's
promises on the public :meth:`Planner.plan`.

- A replan continues the plan in force on the branch within pi of the heading the re-gridded
  plan starts with (homotopy_core.approach.planning; the core's own tests cover a warm start that fails).
- Properties over the envelope of the constrained-planning issue (hypothesis): an OK plan is
  verified (homotopy_core.verify_path on the published arrays); a plan never uses more linear
  solves than its bound; a state below the bound D is INFEASIBLE with D, and no solve forced
  on it anyway yields a verified path.
- The geometric fallback is used, flagged and verified when the homotopy gives nothing.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import homotopy_core as hc
from homotopy_guidance.config import GuidanceConfig, settings_from
from homotopy_guidance.params import load_params_file
from homotopy_guidance.planner import GEOMETRIC_MESSAGE, Plan, Planner, StateSample, Status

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



ENVELOPE = GuidanceConfig(max_bank=math.radians(30.0), max_roll_rate=math.radians(20.0), planning_margin=0.0,
                          final_length=0.0, downrange_mode="fixed")
"""The envelope of the constrained-planning issue: bank limit 30 deg (planned at the limit), roll-rate
limit 20 deg/s, the downrange given, no stabilised final (tests/ros/test_energy.py has those)."""
PROPERTIES = settings(max_examples=40, deadline=None, derandomize=True,
                      suppress_health_check=[HealthCheck.too_slow])


def envelope_state(distance: float, bearing: float, heading: float, airspeed: float, bank_share: float) -> StateSample:
    """A state of the envelope: 1-12 km from the threshold, any bearing and heading, 30-80 m/s,
    initial bank within +-max_bank / 2."""
    return StateSample(0.0, "map", distance * math.cos(bearing), distance * math.sin(bearing), 500.0, heading,
                       airspeed, bank_share * 0.5 * ENVELOPE.max_bank)


STATES = st.builds(envelope_state, st.floats(1000.0, 12000.0), st.floats(-math.pi, math.pi),
                   st.floats(-math.pi, math.pi), st.floats(30.0, 80.0), st.floats(-1.0, 1.0))


def verification(s: StateSample, plan: Plan, cfg: GuidanceConfig = ENVELOPE) -> hc.Verification:
    return hc.verify_path(plan.arc_length, plan.x, plan.y, plan.heading, plan.curvature, plan.curvature_rate,
                          plan.bank_angle, start=(s.x, s.y, s.heading), end=(cfg.threshold.x, cfg.threshold.y,
                                                                             cfg.threshold.course),
                          length=plan.downrange, airspeed=plan.airspeed, max_bank=cfg.max_bank,
                          max_roll_rate=cfg.max_roll_rate)


def shortest(s: StateSample, cfg: GuidanceConfig = ENVELOPE) -> float:
    radius = hc.radius_for(s.airspeed, cfg.max_bank)
    return hc.shortest_length(s.x, s.y, s.heading, radius)


@PROPERTIES
@given(STATES, st.floats(1.02, 6.0))
def test_an_ok_plan_is_verified_and_within_its_bound(s, ratio):
    plan = Planner(ENVELOPE).plan(s, downrange=ratio * math.hypot(s.x, s.y))
    assert plan.linear_solves <= plan.linear_solve_bound
    assert plan.shortest == pytest.approx(shortest(s), rel=1e-12)
    if plan.status is Status.OK:
        check = verification(s, plan)
        assert check.ok, check.failures
        assert plan.path_margin == plan.downrange - plan.shortest >= 0.0
    else:
        assert plan.status in (Status.INFEASIBLE, Status.NOT_CONVERGED) and plan.message


@PROPERTIES
@given(STATES, st.floats(0.3, 0.999))
def test_below_d_is_infeasible_and_no_forced_solve_is_flyable(s, share):
    """D bounds every flyable path, so a downrange below it has none: the planner says so (no solve),
    and solving anyway, on both turns, without and with the limits inside, never passes the check."""
    d = shortest(s)
    length = share * d
    if length <= math.hypot(s.x, s.y):
        return  # the solver refuses a downrange below the distance itself
    planner = Planner(ENVELOPE)
    plan = planner.plan(s, downrange=length)
    assert plan.status is Status.INFEASIBLE and plan.linear_solves == 0
    assert plan.shortest == pytest.approx(d, rel=1e-12)
    assert f"D = {plan.shortest:.0f} m > downrange {length:.0f} m" in plan.message
    problem = planner.problem(s, length)  # the very problem the planner solves
    for psi0 in hc.turn_branches(problem.psi0):
        branch = hc.ApproachProblem(problem.x0, problem.y0, psi0, problem.rf, problem.nodes, 0.0, problem.limits)
        for barrier in (None, hc.BarrierOptions()):
            result = hc.solve(branch, barrier=barrier)
            if result.converged:
                forced = planner.candidate_plan(s, hc.Candidate(result, "forced", ""), planner.goal(s, None, length))
                assert not verification(s, forced).ok


def test_the_geometric_fallback_is_flagged_and_verified():
    """One RK4 step and no Newton step cannot converge: a feasible state then gets the geometric path, verified."""
    planner = Planner(ENVELOPE)
    one_step = hc.HomotopyOptions(steps=1, newton_steps=0)
    planner.options = hc.PlanOptions(homotopy=one_step, limits_homotopy=one_step)
    s = envelope_state(5000.0, 2.5, -1.0, 55.0, 0.0)
    plan = planner.plan(s, downrange=12000.0)
    assert plan.ok and plan.source == "geometric" and plan.message == GEOMETRIC_MESSAGE
    assert verification(s, plan).ok
    assert plan.linear_solves > 0  # the homotopy was tried first
