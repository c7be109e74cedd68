"""Energy planning (homotopy_guidance.energy and the planner's glide mode), no ROS needed.

The defaults of the node (glide mode, arrival height, reserve, final, planning margin) on a runway
at the origin: a balanced plan arrives over the threshold with the reserve, its turns cost height by
the glide model, it ends on a straight wings-level final, banks within the planning margin, plans
no turn below final.min_height, keeps the plan in force on the final, and says "short by" with a
best-effort path when the height is not enough; its solves stay within the bound.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import homotopy_core as hc
from homotopy_guidance import energy
from homotopy_guidance.aircraft import Environment, InitialState, PointMass, PointMassParameters
from homotopy_guidance.config import GuidanceConfig
from homotopy_guidance.planner import ON_FINAL_NOTE, Planner, StateSample, Status

CFG = GuidanceConfig(frame_id="map", runway_x=0.0, runway_y=0.0, runway_course=0.0, glide_ratio=9.0)
PLANNER = Planner(CFG)
V = 40.0
DOWNWIND = (-2000.0, -1000.0, 3.0 * math.pi / 4.0)
"""Seed Fig. 3 scaled by 2000 m: x, y (m, ENU = runway frame here), heading (rad)."""


def state(x: float, y: float, heading: float, height: float, airspeed: float = V, bank: float = 0.0) -> StateSample:
    return StateSample(0.0, "map", x, y, height, heading, airspeed, bank)


def test_a_balanced_plan_arrives_with_the_reserve_and_passes_the_height_check():
    plan = PLANNER.plan(state(*DOWNWIND, 800.0))
    assert plan.ok, plan.message
    assert plan.height_margin == pytest.approx(CFG.reserve, abs=1.0)
    assert plan.height[0] == 800.0 and plan.height[-1] == pytest.approx(CFG.arrival_height + CFG.reserve, abs=1.0)
    assert plan.height_to_spend == pytest.approx(800.0 - CFG.arrival_height - CFG.reserve)
    glide = (plan.height_to_spend, CFG.glide_ratio, CFG.induced_share)
    check = hc.verify_path(plan.arc_length, plan.x, plan.y, plan.heading, plan.curvature, plan.curvature_rate,
                           plan.bank_angle, start=DOWNWIND, end=(0.0, 0.0, 0.0), length=plan.downrange,
                           airspeed=V, max_bank=CFG.max_bank, max_roll_rate=CFG.max_roll_rate, glide=glide)
    assert check.ok, check.failures
    assert np.all(np.diff(plan.height) < 0.0)  # a glide only descends


def test_turns_cost_height_by_the_glide_model():
    """The path is shorter than E0 x height by f (V**2 / g)**2 int kappa**2 ds, the height lost along it
    (integrated at each sample's bank) is the height to spend."""
    plan = PLANNER.plan(state(*DOWNWIND, 800.0))
    model = energy.GlideModel(CFG.glide_ratio, CFG.induced_share)
    q = energy.kappa_squared_integral(plan.arc_length, plan.curvature)
    turns = model.turn_length(q, V)
    assert turns > 50.0  # a 135 deg turn onto the final
    assert plan.downrange == pytest.approx(CFG.glide_ratio * plan.height_to_spend - turns, rel=2e-3)
    assert model.height_lost(plan.arc_length, plan.bank_angle) == pytest.approx(plan.height_to_spend, rel=2e-3)
    assert model.ratio_at(math.radians(30.0)) == pytest.approx(9.0 / (1.0 + 0.5 / 3.0))


def test_a_faster_state_has_more_to_spend():
    slow, fast = PLANNER.plan(state(*DOWNWIND, 800.0)), PLANNER.plan(state(*DOWNWIND, 800.0, airspeed=V + 10.0))
    assert slow.ok and fast.ok  # the fast one plans at its own airspeed: the extra is its speed height
    extra = energy.speed_height(V + 10.0, V + 10.0)
    assert extra == 0.0 and energy.speed_height(50.0, 40.0) == pytest.approx((2500.0 - 1600.0) / (2 * 9.80665))


def test_the_plan_ends_on_a_straight_wings_level_final():
    plan = PLANNER.plan(state(*DOWNWIND, 800.0))
    on_final = plan.arc_length >= plan.downrange - CFG.final_length - 1e-6
    assert plan.final_length == CFG.final_length and on_final.sum() >= 2
    assert np.all(plan.curvature[on_final] == 0.0) and np.all(plan.bank_angle[on_final] == 0.0)
    assert np.allclose(plan.y[on_final], 0.0, atol=1.0) and np.allclose(plan.heading[on_final], 0.0, atol=1e-3)
    assert plan.x[on_final][0] == pytest.approx(-CFG.final_length, abs=1.0)


@pytest.mark.parametrize(("x", "final"), [(-5000.0, 500.0), (-1000.0, 500.0), (-800.0, 400.0), (-200.0, 100.0),
                                          (0.0, 0.0), (300.0, 0.0)])
def test_the_final_is_shortened_for_an_aircraft_already_close(x, final):
    assert energy.final_length(x, 0.0, 500.0) == final


def test_plans_bank_within_the_planning_margin():
    tight = state(1500.0, 1200.0, math.pi, 700.0)  # a close downwind: a hard turn onto the final
    plan = PLANNER.plan(tight)
    assert plan.ok, plan.message
    assert np.max(np.abs(plan.bank_angle)) <= CFG.max_bank - CFG.planning_margin + 1e-9
    assert CFG.planning_bank == pytest.approx(math.radians(25.0))


def test_no_new_plan_below_the_final_min_height():
    plan = PLANNER.plan(state(-3000.0, -800.0, 0.5, CFG.final_min_height - 1.0))
    assert plan.status is Status.INFEASIBLE and "below final.min_height" in plan.message and len(plan.x) == 0


def test_on_the_final_the_plan_in_force_is_kept():
    """A state on the final (within its length, near the centreline, heading along it) keeps the plan in
    force, re-stamped, its message noted once; 200 m off the centreline it is replanned."""
    first = PLANNER.plan(state(-4000.0, -300.0, 0.0, 500.0))
    assert first.ok, first.message
    i = int(np.searchsorted(first.arc_length, first.downrange - 300.0))
    on = StateSample(5.0, "map", float(first.x[i]), float(first.y[i]) + 10.0, float(first.height[i]) + 10.0,
                     float(first.heading[i]) + 0.05, V)
    kept = PLANNER.plan(on, first)
    assert kept.ok and kept.stamp == 5.0 and kept.linear_solves == 0 and np.array_equal(kept.x, first.x)
    again = PLANNER.plan(on, kept)
    assert again.message == kept.message == first.message + ON_FINAL_NOTE
    off = PLANNER.plan(StateSample(6.0, "map", float(first.x[i]), 200.0, float(first.height[i]), 0.0, V), kept)
    assert ON_FINAL_NOTE not in off.message and not np.array_equal(off.x, first.x)


def test_short_of_energy_is_said_with_the_best_effort_path():
    plan = PLANNER.plan(state(*DOWNWIND, 200.0))
    assert plan.status is Status.INFEASIBLE and plan.message.startswith("short by ") and plan.flyable
    short = float(plan.message.split()[2])
    assert short == pytest.approx(CFG.reserve - plan.height_margin, abs=1.0) and plan.height_margin < 0.0
    assert plan.downrange <= 1.25 * plan.shortest  # the shortest flyable path, not a loop
    assert np.max(np.abs(plan.bank_angle)) <= CFG.max_bank
    assert math.hypot(plan.x[-1], plan.y[-1]) < 1.0


@pytest.mark.parametrize("height", [200.0, 450.0, 800.0, 2000.0])
def test_the_solves_stay_within_the_bound(height):
    plan = PLANNER.plan(state(*DOWNWIND, height))
    assert plan.linear_solves <= plan.linear_solve_bound == PLANNER.solve_bound(warm=False)


def test_a_barrier_solution_the_balance_loses_is_planned_again_with_the_limits_inside_alone(monkeypatch):
    """State 876 of `make envelope-energy`: the first plan's best is a barrier solution, the balance's first
    resize (5 % shorter) loses it, and stage 3 alone plans that length again (not the full cold plan)."""
    calls = {"plan": 0, "plan_with_limits": 0}

    def counting(name: str):
        solve = getattr(hc, name)

        def counted(*args, **kwargs):
            calls[name] += 1
            return solve(*args, **kwargs)
        return counted

    for name in calls:
        monkeypatch.setattr(hc, name, counting(name))
    plan = PLANNER.plan(state(-85.73, 1404.78, 0.6952, 692.06, 55.907, 0.12579))
    assert plan.ok, plan.message
    assert calls == {"plan": 1, "plan_with_limits": 1}
    assert plan.linear_solves <= plan.linear_solve_bound == PLANNER.solve_bound(warm=False)
    assert plan.height_margin == pytest.approx(CFG.reserve, abs=1.0)


def test_the_point_mass_glides_by_the_same_model():
    """The sim's point mass with f = 0.5 loses, in a steady 25 deg turn, the height the planner's model says."""
    bank = math.radians(25.0)
    aircraft = PointMass(PointMassParameters(airspeed=V, glide_ratio=9.0, induced_share=0.5, bank_lag=0.01,
                                             max_roll_rate=10.0))
    s = aircraft.reset(InitialState(0.0, 0.0, 1000.0, 0.0, V, bank), Environment())
    for _ in range(1000):
        s = aircraft.step(bank, 0.0, 0.01)
    ratio = energy.GlideModel(9.0, 0.5).ratio_at(bank)
    flown = V * 10.0 * math.cos(math.atan(1.0 / ratio))  # the horizontal path in 10 s
    assert 1000.0 - s.z == pytest.approx(flown / ratio, rel=1e-6)
