"""The guidance state machine (homotopy_guidance.guidance.Guidance, no ROS): what a clock that
jumps back and a runway changed in flight do to the input watchdog and the plan in force."""

from __future__ import annotations

import dataclasses
import math

from homotopy_guidance.config import GuidanceConfig
from homotopy_guidance.guidance import CLOCK_RACE, Guidance
from homotopy_guidance.planner import Planner, StateSample, Status

TIMEOUT = 1.0


CFG = GuidanceConfig(downrange_mode="fixed", downrange_length=6500.0)
"""The downwind_right scenario's parameters (seed Fig. 3 scaled by 2000 m)."""


def sample(stamp: float) -> StateSample:
    """The downwind_right scenario's initial state."""
    return StateSample(stamp, "map", -2000.0, -1000.0, 600.0, 3.0 * math.pi / 4.0, 55.0)


def guidance(cfg: GuidanceConfig = CFG) -> Guidance:
    return Guidance(Planner(cfg), replan_period=1.0, input_timeout=TIMEOUT)


def plan_now(g: Guidance, now: float) -> None:
    s = g.due(now)
    assert s is not None
    assert g.plan(s, now).ok


def test_a_clock_jumping_back_makes_the_input_stale_and_a_restarted_stream_is_accepted():
    """A bag or simulation restarted: the ROS clock goes from 101.5 s back to 5 s. Before, the
    node reported OK with a negative input age and rejected every later sample for ever."""
    g = guidance()
    assert g.accept(sample(100.0), 100.0) == ""
    plan_now(g, 100.0)
    assert g.command(100.5).status is Status.OK
    assert g.command(5.0).status is Status.STALE  # no input since the clock went back
    assert g.accept(sample(6.0), 6.0) == ""  # the restarted stream starts a new sequence
    assert g.command(6.1).status is not Status.STALE
    assert g.due(6.1) is not None  # and is replanned (the last plan was "at" 100 s)


def test_a_state_accepted_just_after_the_command_time_is_fresh_not_a_clock_jump():
    """The diagnostics timer reads the clock, the state callback accepts a state a moment later, then the
    timer computes: seen from its time the state was received 1 ms 'after' now. Before, that was STALE
    with input age -0.001 s (a reliability run caught it)."""
    g = guidance()
    assert g.accept(sample(100.0), 100.0) == ""
    plan_now(g, 100.0)
    assert g.accept(sample(100.5), 100.501) == ""
    assert g.command(100.5).status is Status.OK and g.input_age(100.5) == 0.0
    assert g.command(100.5 - 2 * CLOCK_RACE).status is Status.STALE  # more than a race: the clock went back


def test_a_stamp_going_backwards_is_rejected_while_the_input_is_fresh_or_the_sample_old():
    g = guidance()
    assert g.accept(sample(100.0), 100.0) == ""
    assert "went backwards" in g.accept(sample(99.9), 100.1)  # fresh input: out of order
    assert g.accept(sample(101.1), 100.2) == ""  # a source clock 0.9 s ahead (tolerated)
    assert "went backwards" in g.accept(sample(50.0), 101.5)  # stale, but a late old message
    assert g.accept(sample(101.05), 101.5) == ""  # stale and recent by this clock: a new sequence


def test_a_runway_change_drops_the_plan_in_force_and_replans_at_once():
    """Diverting to another runway (fixed downrange). Before, the plan to the old threshold
    stayed in force and every replan used what remained of it: INFEASIBLE."""
    cfg = CFG
    g = guidance(cfg)
    assert g.accept(sample(0.0), 0.0) == ""
    plan_now(g, 0.0)
    old_end = (g.plan_in_force.x[-1], g.plan_in_force.y[-1])
    g.reconfigure(Planner(dataclasses.replace(cfg, runway_x=1000.0, downrange_length=7000.0)), 1.0, TIMEOUT)
    assert g.plan_in_force is None
    assert g.command(0.1).status is Status.NO_PLAN  # wings level until the new plan
    plan_now(g, 0.1)  # the same sample, planned again at once
    new = g.plan_in_force
    assert math.isclose(new.x[-1], 1000.0, abs_tol=1e-6) and math.isclose(new.y[-1], 0.0, abs_tol=1e-6)
    assert (new.x[-1], new.y[-1]) != old_end
    assert math.isclose(new.downrange, 7000.0)


def test_a_change_of_limits_keeps_the_plan_in_force():
    cfg = CFG
    g = guidance(cfg)
    assert g.accept(sample(0.0), 0.0) == ""
    plan_now(g, 0.0)
    kept = g.plan_in_force
    g.reconfigure(Planner(dataclasses.replace(cfg, max_bank=math.radians(25.0))), 1.0, TIMEOUT)
    assert g.plan_in_force is kept
    assert g.due(0.1) is None  # nothing new to plan from


def test_a_plan_solved_across_a_runway_change_is_not_put_in_force():
    cfg = CFG
    g = guidance(cfg)
    assert g.accept(sample(0.0), 0.0) == ""
    s = g.due(0.0)
    moved = Planner(dataclasses.replace(cfg, runway_y=800.0))

    class ChangeDuringSolve(Planner):
        def plan(self, *args, **kwargs):
            result = super().plan(*args, **kwargs)
            g.reconfigure(moved, 1.0, TIMEOUT)  # the parameter change lands while this solve runs
            return result

    g.planner = ChangeDuringSolve(cfg)
    assert g.plan(s, 0.0).ok
    assert g.plan_in_force is None and g.last_attempt is None
    assert g.due(0.1) is s  # planned again, for the new runway
