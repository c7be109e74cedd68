"""Planning within the limits (homotopy_core.approach.planning): the bound D, the stages, the bounded work.

States are in metres in the runway frame (threshold at the origin, landing along +x), bank
limit 30 deg, roll-rate limit 20 deg/s, made nondimensional as the planner does (length unit
= the distance to the threshold). Each example state was picked from the seeded envelope of
the constrained-planning issue as one that the named stage plans.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import homotopy_core as hc
from homotopy_core.approach.homotopy import solve_bound
from homotopy_core.approach.planning import (
    BOUND_MARGIN,
    HOMOTOPY,
    LIMITS_INSIDE,
    RESOLUTION,
    TWO_TURNS_FIT,
    base_branches,
    chord_shortfall,
    continued_branch,
    cost_lower_bound,
    extra_branches,
    turns_that_fit,
)

MAX_BANK, MAX_ROLL_RATE = math.radians(30.0), math.radians(20.0)
# (x, y [m], heading [rad], airspeed [m/s], bank [rad], downrange [m])
PLAIN = (-6311.5, 2030.4, -2.2358, 77.43, -0.0985, 20739.9)
LONG = (8504.4, -5457.2, 0.3116, 31.38, 0.1327, 37387.0)
TIGHT_BANK = (-1777.8, 422.5, 0.2514, 68.69, 0.0153, 7429.3)
NEAR_D = (1450.5, 1607.4, -0.7513, 66.26, 0.0806, 6858.1)
BELOW_D = (2692.2, 174.5, -2.2368, 65.87, -0.1171, 4554.0)


def problem_of(state: tuple) -> hc.ApproachProblem:
    x, y, psi, v, bank, length = state
    d = math.hypot(x, y)
    limits = hc.Limits.of_aircraft(MAX_BANK, MAX_ROLL_RATE, v, d)
    return hc.ApproachProblem(x / d, y / d, psi, length / d, 100, hc.curvature_from_bank(bank, v) * d, limits)


def check_best(outcome: hc.PlanOutcome, problem: hc.ApproachProblem) -> hc.ApproachResult:
    """SUCCESS, the best candidate converged within the limits, the work within the bound."""
    assert outcome.status is hc.SolveStatus.SUCCESS, outcome.message
    best = outcome.best.result
    assert best.converged and problem.limits.violation(best.kappa, best.u) == ""
    assert 0 < outcome.linear_solves <= outcome.linear_solve_bound
    within = [c.result.cost for c in outcome.candidates if c.within_limits]
    assert within == sorted(within) and within[0] == best.cost
    return best


@pytest.mark.parametrize(("state", "stage"), [(PLAIN, HOMOTOPY), (TIGHT_BANK, LIMITS_INSIDE), (NEAR_D, LIMITS_INSIDE)],
                         ids=["homotopy", "limits inside", "limits inside, near D"])
def test_each_stage_plans_its_example_within_the_limits(state, stage):
    problem = problem_of(state)
    outcome = hc.plan(problem)
    check_best(outcome, problem)
    assert outcome.best.stage == stage
    assert outcome.shortest <= problem.rf and outcome.shortest >= math.hypot(problem.x0, problem.y0)


def test_a_long_downrange_is_flown_with_whole_turns_on_a_finer_grid():
    """LONG (37 km of path 10 km out, at 31 m/s): the cheapest path has two extra turns, a branch the
    seed's two turn branches do not hold; its nodes do not resolve the turns, so it is refined on
    twice the nodes (cost counted twice per solve)."""
    problem = problem_of(LONG)
    assert turns_that_fit(problem, hc.shortest_length(problem.x0, problem.y0, problem.psi0,
                                                      problem.limits.radius)) >= TWO_TURNS_FIT
    outcome = hc.plan(problem)
    best = check_best(outcome, problem)
    right, _ = hc.turn_branches(problem.psi0)
    assert best.psi[0] == pytest.approx(right + 4 * math.pi) and outcome.best.stage == HOMOTOPY
    assert len(best.r) == 2 * problem.nodes + 1 and chord_shortfall(best) <= RESOLUTION
    polyline = float(np.hypot(np.diff(best.x), np.diff(best.y)).sum())  # the trapezoid's chords, exactly
    assert 1.0 - polyline / best.r[-1] == pytest.approx(chord_shortfall(best), abs=1e-7)
    base = [c.result for c in outcome.candidates if c.result.converged and len(c.result.r) == problem.nodes + 1]
    assert all(r.cost > best.cost for r in base)


def test_the_cost_bound_holds_and_prunes_only_branches_that_cannot_win():
    """Every converged candidate costs at least its branch's lower bound; a branch left unsolved
    has a bound above the chosen plan's cost."""
    pruned = 0
    for state in (PLAIN, LONG, TIGHT_BANK, NEAR_D):
        problem = problem_of(state)
        outcome = hc.plan(problem)
        for c in outcome.candidates:
            if c.result.converged:
                bound = cost_lower_bound(float(c.result.psi[0]), problem.kappa0, problem.rf)
                assert c.result.cost >= bound * (1.0 - BOUND_MARGIN)
        solved = {round(float(c.result.psi[0]), 9) for c in outcome.candidates}
        branches = base_branches(problem.psi0, "auto") + extra_branches(
            problem.psi0, turns_that_fit(problem, outcome.shortest), "auto")
        for psi0 in branches:
            if round(psi0, 9) not in solved:
                pruned += 1
                bound = cost_lower_bound(psi0, problem.kappa0, problem.rf)
                assert bound * (1.0 - BOUND_MARGIN) >= outcome.best.result.cost
    assert pruned > 0


def test_the_bank_limit_is_inside_the_optimisation():
    """TIGHT_BANK: the seed's optimum needs more bank than allowed on both turns; with the limits
    inside, the path stays within them (the flat top at the limit) at a higher cost."""
    problem = problem_of(TIGHT_BANK)
    outcome = hc.plan(problem)
    unconstrained = [c for c in outcome.candidates if c.stage == HOMOTOPY and c.result.converged]
    assert unconstrained and all("deg bank > limit" in c.violation for c in unconstrained)
    best = check_best(outcome, problem)
    assert np.max(np.abs(best.kappa)) < problem.limits.kappa_max
    assert best.cost > min(c.result.cost for c in unconstrained)


def test_below_d_is_infeasible_at_no_cost():
    problem = problem_of(BELOW_D)
    outcome = hc.plan(problem)
    assert outcome.status is hc.SolveStatus.INFEASIBLE and outcome.linear_solves == 0 and not outcome.candidates
    assert outcome.shortest > problem.rf and "shortest flyable path D" in outcome.message
    d = hc.shortest_length(problem.x0, problem.y0, problem.psi0, problem.limits.radius)
    assert outcome.shortest == d


def test_the_bound_is_known_before_solving():
    options = hc.PlanOptions()
    one, constrained = solve_bound(hc.HomotopyOptions()), solve_bound(hc.HomotopyOptions(), options.barrier)
    assert one == 86 and constrained == 4 * 30 + 6 + 2 * 3
    assert hc.plan_bound(options, "auto", warm=False) > hc.plan_bound(options, "left", warm=False)
    assert hc.plan_bound(options, "auto", warm=True) > hc.plan_bound(options, "auto", warm=False)
    bare = hc.PlanOptions(extra_branches=False, limits_inside=False, fine_factor=1)
    assert hc.plan_bound(bare, "auto", warm=False) == 2 * one
    refined = 2 * solve_bound(options.refine)  # each branch may be refined on twice the nodes
    assert hc.plan_bound(dataclasses.replace(bare, fine_factor=2), "auto", warm=False) == 2 * (one + refined)
    for state in (PLAIN, LONG, TIGHT_BANK, NEAR_D):
        outcome = hc.plan(problem_of(state), options)
        assert outcome.linear_solve_bound == hc.plan_bound(options, "auto", warm=False)
        assert outcome.linear_solves <= outcome.linear_solve_bound


def test_stage_3_alone_gives_the_plans_limits_inside_candidate_at_its_own_bound():
    """plan_with_limits is plan's stage 3 without stage 2: the same candidate where stage 3 gave the plan,
    its solves within plan_with_limits_bound (part of plan_bound), INFEASIBLE below D at no solve."""
    options = hc.PlanOptions()
    for state in (TIGHT_BANK, NEAR_D):
        problem = problem_of(state)
        full, alone = hc.plan(problem, options), hc.plan_with_limits(problem, options)
        check_best(alone, problem)
        assert alone.best.stage == LIMITS_INSIDE and len(alone.candidates) == 1
        assert np.array_equal(alone.best.result.kappa, full.best.result.kappa)
        assert alone.linear_solves < full.linear_solves
        assert alone.linear_solve_bound == hc.plan_with_limits_bound(options)
    assert hc.plan_with_limits_bound(options) < hc.plan_bound(options, "auto", warm=False)
    below = hc.plan_with_limits(problem_of(BELOW_D), options)
    assert below.status is hc.SolveStatus.INFEASIBLE and below.linear_solves == 0


def test_the_same_input_gives_the_same_iterates():
    first, again = hc.plan(problem_of(TIGHT_BANK)), hc.plan(problem_of(TIGHT_BANK))
    assert first.linear_solves == again.linear_solves
    assert np.array_equal(first.best.result.kappa, again.best.result.kappa)


def test_a_warm_start_that_fails_is_solved_again_from_the_straight_line():
    """The plan in force, spoilt (costates 1e12 times too large), as the warm start of its branch:
    it does not converge, the branch is solved cold (a costate estimate), both solves counted."""
    problem = problem_of(PLAIN)
    first = hc.plan(problem)
    spoilt = dataclasses.replace(first.best.result, lam=first.best.result.lam * 1e12)
    replan = hc.plan(problem, previous=hc.Candidate(spoilt, HOMOTOPY, ""))
    check_best(replan, problem)
    assert replan.best.result.costate_solves == 1
    assert replan.linear_solves > first.linear_solves  # the failed warm start is counted
    warm = hc.plan(problem, previous=first.best)
    assert warm.best.result.costate_solves == 0 and warm.best.result.cost == pytest.approx(first.best.result.cost)


def test_turn_directions_and_branches():
    right, left = hc.turn_branches(2.0)
    assert base_branches(2.0, "auto") == [right, left] and base_branches(2.0, "left") == [left]
    assert continued_branch(2.0, right + 6.2, "auto") == right + 2.0 * math.pi
    assert math.isnan(continued_branch(2.0, left - 0.1, "right"))
    assert math.isnan(continued_branch(2.0, math.nan, "auto"))
    assert extra_branches(2.0, 0.9, "auto") == []  # no whole extra turn fits
    assert extra_branches(2.0, 1.0, "auto") == extra_branches(2.0, TWO_TURNS_FIT - 0.1, "auto") == [
        right + 2 * math.pi, left - 2 * math.pi]
    assert extra_branches(2.0, TWO_TURNS_FIT, "left") == [left - 2 * math.pi, left - 4 * math.pi]
    problem = problem_of(PLAIN)
    for turn, sign in (("left", 1), ("right", -1)):
        outcome = hc.plan(problem, turn=turn)
        assert outcome.best is not None and outcome.best.result.turn_direction == sign


def test_invalid_problems_are_reported():
    problem = problem_of(PLAIN)
    no_limits = hc.ApproachProblem(problem.x0, problem.y0, problem.psi0, problem.rf, 100, problem.kappa0)
    assert hc.plan(no_limits).status is hc.SolveStatus.INVALID_INPUT
    assert "turn must be one of" in hc.plan(problem, turn="sideways").message
    bad = hc.ApproachProblem(math.nan, problem.y0, problem.psi0, problem.rf, 100, 0.0, problem.limits)
    assert hc.plan(bad).status is hc.SolveStatus.INVALID_INPUT
