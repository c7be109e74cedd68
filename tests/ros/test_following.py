"""Path following (homotopy_guidance.following), the glide estimate (glide_estimate) and the replanning
policy of the guidance (capture, turn-direction hysteresis, a failed replan): no ROS."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import homotopy_core as hc
from homotopy_core import STANDARD_GRAVITY as G
from homotopy_guidance import following_sim
from homotopy_guidance.config import GuidanceConfig
from homotopy_guidance.energy import GlideModel
from homotopy_guidance.following import LOW_HEIGHT_BANK, FollowingParams, PathFollower, l1_correction
from homotopy_guidance.glide_estimate import MIN_SPACING, GlideEstimateParams, GlideEstimator
from homotopy_guidance.guidance import KEPT_NOTE, Guidance, following_params
from homotopy_guidance.planner import Planner, StateSample, Status, prefer_branch, progress
from homotopy_guidance.wind import WindSample

PARAMS = FollowingParams()
V = 40.0


def test_a_50_m_step_offset_converges_without_overshoot_beyond_10_percent_within_the_bank_limit():
    r = following_sim.fly_step(following_sim.point_mass(V), PARAMS, offset=50.0, airspeed=V)
    assert r.overshoot <= 0.10, r
    assert math.isfinite(r.settling_time), r
    assert r.max_command <= PARAMS.max_correction + 1e-12 and r.max_bank <= PARAMS.max_bank, r
    assert r.max_command_rate <= PARAMS.max_roll_rate + 1e-9, r


def test_on_the_path_the_command_is_the_plans_bank_the_curvature_is_not_counted_twice():
    plan = following_sim.arc_plan(radius=600.0, angle=1.5, airspeed=V)
    i = 80
    c = PathFollower(PARAMS).command(plan, plan.x[i], plan.y[i], plan.heading[i], V, 0.05)
    assert abs(c.correction) < 1e-9
    assert c.bank == pytest.approx(plan.bank_angle[i], abs=1e-12)
    assert c.bank < 0.0  # a left arc: left wing down (REP-103)


def test_the_correction_turns_toward_the_path_and_is_bounded():
    right_of_path = l1_correction(-30.0, 0.0, V, PARAMS)
    left_of_path = l1_correction(30.0, 0.0, V, PARAMS)
    assert right_of_path < 0.0 < left_of_path  # left of the path: bank right (+) to come back
    assert abs(l1_correction(5000.0, 0.0, V, PARAMS)) == pytest.approx(PARAMS.max_correction)
    assert l1_correction(0.0, 0.0, V, PARAMS) == 0.0


def test_below_final_min_height_the_command_is_the_small_correction_only():
    plan = following_sim.arc_plan(radius=300.0, angle=1.0, airspeed=V)
    follower = PathFollower(PARAMS)
    c = follower.command(plan, plan.x[50], plan.y[50] + 200.0, plan.heading[50], V, 0.05, low=True)
    assert abs(c.bank) <= LOW_HEIGHT_BANK + 1e-12
    assert abs(plan.bank_angle[50]) > 2 * LOW_HEIGHT_BANK  # the plan itself banks more


def test_the_command_moves_at_most_at_the_roll_rate_limit():
    plan = following_sim.straight_plan(5000.0, V)
    follower = PathFollower(PARAMS)
    follower.reset(math.radians(-25.0))
    dt = 0.05
    c = follower.command(plan, 100.0, 0.0, 0.0, V, dt)
    assert c.bank == pytest.approx(math.radians(-25.0) + PARAMS.max_roll_rate * dt)
    assert c.bank_rate == pytest.approx(PARAMS.max_roll_rate)
    again = follower.command(plan, 100.0, 0.0, 0.0, V, 0.0)  # a second command at the same time
    assert again.bank == c.bank


# ------------------------------------------------------------------------------ glide estimate
def glide(estimator: GlideEstimator, ratio: float, seconds: float, t0: float = 0.0, h0: float = 1500.0,
          speed: float = 40.0) -> float:
    """Feed a wings-level glide at ``ratio`` for ``seconds`` at 10 Hz; the estimate at the end."""
    sink = speed * math.sin(math.atan(1.0 / ratio))
    for k in range(round(seconds * 10.0)):
        t = t0 + 0.1 * k
        estimator.update(t, speed * (t - t0), 0.0, h0 - sink * (t - t0), speed, 0.0)
    return estimator.estimate


def test_the_estimate_adopts_a_worse_glide_quickly_and_a_better_one_slowly():
    params = GlideEstimateParams(GlideModel(10.0, 0.5))
    worse = glide(GlideEstimator(params), 8.0, 40.0)
    better = glide(GlideEstimator(params), 12.0, 40.0)
    assert worse == pytest.approx(8.0, rel=0.02)  # 30 s after the first window: ~6 time constants of 5 s
    assert 10.0 < better < 10.5  # 30 s of a 120 s time constant: a quarter of the way at most


def test_the_estimate_counts_the_turns_by_the_glide_model():
    model = GlideModel(9.0, 0.55)
    estimator = GlideEstimator(GlideEstimateParams(model))
    bank, speed = math.radians(25.0), 40.0
    gamma = math.atan(1.0 / float(model.ratio_at(bank)))
    for k in range(600):
        estimator.update(0.1 * k, 4.0 * k, 0.0, 1500.0 - speed * math.sin(gamma) * 0.1 * k, speed, bank)
    assert estimator.ready and estimator.estimate == pytest.approx(9.0, rel=1e-3)


def test_a_jump_of_the_state_starts_a_new_window_instead_of_reading_as_a_glide():
    estimator = GlideEstimator(GlideEstimateParams(GlideModel(10.0, 0.5)))
    glide(estimator, 10.0, 30.0)
    assert estimator.ready and estimator.estimate == pytest.approx(10.0, rel=0.01)
    glide(estimator, 10.0, 8.0, t0=30.1, h0=900.0)  # a restarted simulation 600 m lower, within max_gap
    assert estimator.estimate == pytest.approx(10.0, rel=0.01)
    assert glide(GlideEstimator(estimator.params), 2.0, 40.0) == pytest.approx(10.0 * 0.5, rel=0.01)  # ESTIMATE_RANGE


def test_the_air_mass_lift_and_a_gusts_speed_change_are_not_read_as_a_glide_change():
    """A glide at E0 10 in rising and sinking air (w up to 2.5 m/s) and through gusts that the speed hold trades
    for height (-V du / g): given the wind, the estimate stays at 10; not given it, sinking air reads as a
    worse glide."""
    params, speed, sink = GlideEstimateParams(GlideModel(10.0, 0.5)), 40.0, 40.0 * math.sin(math.atan(0.1))
    given, blind = GlideEstimator(params), GlideEstimator(params)
    lift, w_last = 0.0, 0.0
    for k in range(600):
        t = 0.1 * k
        w = 2.5 * math.sin(2.0 * math.pi * t / 23.0)  # m/s up
        u = 3.0 * math.sin(2.0 * math.pi * t / 7.0)  # m/s gust along the track (a tailwind when > 0)
        if k:
            lift += 0.5 * (w + w_last) * 0.1
        x = speed * t + 3.0 * 7.0 / (2.0 * math.pi) * (1.0 - math.cos(2.0 * math.pi * t / 7.0))
        z_now = 1500.0 - sink * t + lift - speed * u / G
        given.update(t, x, 0.0, z_now, speed, 0.0, 0.0, (u, 0.0, w))
        blind.update(t, x, 0.0, z_now, speed, 0.0)
        w_last = w
    assert given.ready and given.estimate == pytest.approx(10.0, rel=0.01)
    assert blind.estimate < 9.0  # the sink's phases adopted quickly, the lift's slowly


def test_before_a_window_counts_plans_use_the_parameter():
    estimator = GlideEstimator(GlideEstimateParams(GlideModel(10.0, 0.5), estimate_weight=0.5))
    assert not estimator.ready and estimator.glide_ratio == 10.0 and math.isnan(estimator.uncertainty)
    glide(estimator, 8.0, 60.0)
    assert estimator.glide_ratio == pytest.approx(9.0, rel=0.02)  # halfway by the weight


# ------------------------------------------------------------------------------ replanning policy
CFG = GuidanceConfig(downrange_mode="fixed", downrange_length=6500.0)


def state(stamp: float, x: float = -2000.0, y: float = -1000.0, heading: float = 3.0 * math.pi / 4.0,
          z: float = 600.0) -> StateSample:
    return StateSample(stamp, "map", x, y, z, heading, 55.0)


def guidance(cfg: GuidanceConfig = CFG) -> Guidance:
    return Guidance(Planner(cfg), replan_period=1.0, input_timeout=1.0)


def test_the_command_stays_the_command_margin_inside_the_bank_limit():
    plan = following_sim.arc_plan(radius=250.0, angle=1.5, airspeed=V)  # a plan banking 33 deg
    follower = PathFollower(following_params(CFG))
    for _ in range(200):  # at the roll-rate limit from wings level
        c = follower.command(plan, plan.x[50], plan.y[50], plan.heading[50], V, 0.05)
    assert abs(plan.bank_angle[50]) > CFG.max_bank > CFG.command_bank
    assert abs(c.bank) == pytest.approx(CFG.max_bank - CFG.command_margin, abs=1e-12)


def test_a_failed_replan_keeps_the_path_following_on_the_plan_in_force():
    g = guidance()
    g.accept(state(0.0), 0.0)
    plan = g.plan(g.due(0.0), 0.0)
    assert plan.ok
    i = 40  # along the plan, 300 m to its left: far beyond the deviation, toward the end of the downrange
    x, y = plan.x[i], plan.y[i]
    nx, ny = -math.sin(plan.heading[i]), math.cos(plan.heading[i])
    s = state(1.0, x + 300.0 * nx, y + 300.0 * ny, float(plan.heading[i]))
    assert g.accept(s, 1.0) == ""
    failed = g.plan(s, 1.0)
    assert not failed.flyable, failed.message  # the remaining downrange is too short from there
    assert g.plan_in_force is plan
    c = g.command(1.0)
    assert c.status is failed.status
    assert c.cross_track == pytest.approx(300.0, rel=0.01)
    assert c.correction > 0.0  # left of the path: bank right, back toward it
    bound = CFG.command_bank
    expected = max(min(plan.bank_angle[i] + c.correction, bound), -bound)
    assert c.bank_angle == pytest.approx(expected, abs=math.radians(1.0))


def test_a_best_effort_path_replaces_the_plan_in_force_only_if_shorter_or_off_it():
    """Short of height, 1.1 km before the threshold heading across the centreline: at the planning bank the
    shortest path is a loop; a plan in force made with 50 deg of bank reaches the threshold in a third of it."""
    cfg = GuidanceConfig()  # glide mode
    s = StateSample(0.0, "map", -1100.0, 300.0, 130.0, -0.5 * math.pi, 40.0)
    tight = Planner(dataclasses.replace(cfg, max_bank=math.radians(50.0))).plan(s)
    assert tight.best_effort, tight.message
    g = guidance(cfg)
    g.plan_in_force = tight
    loop = g.plan(s, 0.0)
    assert loop.best_effort and loop.downrange > 2.0 * tight.downrange, loop.message
    assert g.plan_in_force is tight and loop.message.endswith(KEPT_NOTE) and g.last_attempt is loop
    off = StateSample(1.0, "map", -1100.0, 300.0 + 3.0 * cfg.replan_deviation, 130.0, -0.5 * math.pi, 40.0)
    shortest = g.plan(off, 1.0)  # farther than replan_deviation from the plan in force
    assert shortest.downrange > progress(tight, off.x, off.y)[1]  # longer, yet off the plan in force: replaced
    assert shortest.best_effort and g.plan_in_force is shortest and not shortest.message.endswith(KEPT_NOTE)


def test_no_replan_once_captured_near_the_end_of_the_plan():
    g = guidance()
    g.accept(state(0.0), 0.0)
    plan = g.plan(g.due(0.0), 0.0)
    near_end = int(np.searchsorted(plan.arc_length, plan.downrange - 0.5 * CFG.capture_time * 55.0))
    s = state(5.0, plan.x[near_end], plan.y[near_end], float(plan.heading[near_end]))
    g.accept(s, 5.0)
    assert g.captured() and g.due(5.0) is None  # the replan period is long over
    early = state(6.0, plan.x[5], plan.y[5], float(plan.heading[5]))
    g.accept(early, 6.0)
    assert not g.captured() and g.due(6.0) is early


def test_a_replan_keeps_the_branch_in_force_unless_another_is_cheaper_by_the_hysteresis():
    """Flying away from the runway: a right and a left turn-around, 9 % apart in cost."""
    p = hc.ApproachProblem(-1.0, -0.05, math.pi, 3.0, 100, limits=hc.Limits.of_aircraft(0.44, 0.17, 55.0, 3000.0))
    outcome = hc.plan(p)
    best, other = (c for c in outcome.candidates if c.within_limits)
    assert best.result.turn_direction == -other.result.turn_direction != 0
    gain = 1.0 - best.result.cost / other.result.cost
    assert 0.05 < gain < 0.2
    in_force = (other.result.r, other.result.x, other.result.y)
    assert prefer_branch(outcome, in_force, gain + 0.01).candidates[0] is other
    assert prefer_branch(outcome, in_force, gain - 0.01).candidates[0] is best
    assert prefer_branch(outcome, (best.result.r, best.result.x, best.result.y), 1.0).candidates[0] is best
    assert prefer_branch(outcome, None, 1.0) is outcome


def test_the_guidance_plans_with_the_estimated_glide_ratio():
    cfg = dataclasses.replace(CFG, downrange_mode="glide", glide_ratio=10.0)
    g = guidance(cfg)
    speed = 55.0
    for k in range(400):  # 40 s gliding east at 8 (not 10), far from the runway
        t = 0.1 * k
        g.accept(StateSample(t, "map", -9000.0 + speed * t, -1000.0, 1400.0 - speed * t / 8.0, 0.0, speed), t)
    assert g.estimator.glide_ratio == pytest.approx(8.0, rel=0.03)
    plan = g.plan(g.latest, 40.0)
    at_estimate = Planner(dataclasses.replace(cfg, glide_ratio=g.estimator.glide_ratio)).plan(g.latest)
    assert plan.status is Status.OK and plan.downrange == at_estimate.downrange
    assert plan.downrange < 0.85 * Planner(cfg).plan(g.latest).downrange


def test_in_gusts_the_guidance_plans_in_the_mean_wind_and_keeps_a_gust_reserve():
    cfg = dataclasses.replace(CFG, downrange_mode="glide", glide_ratio=10.0)
    g, rng, speed = guidance(cfg), np.random.default_rng(3), 55.0
    for k in range(600):  # 60 s of a 4 m/s east wind with 3 m/s rms gusts, samples at 10 Hz
        t = 0.1 * k
        east, north = 4.0 + 3.0 * rng.standard_normal(), 3.0 * rng.standard_normal()
        g.accept_wind(WindSample(t, east, north, 0.0), t)
        g.accept(StateSample(t, "map", -12000.0 + speed * t, -1000.0, 1400.0 - speed * t / 10.0, 0.0, speed), t)
    wind, source, _ = g.wind_now(60.0)
    assert source == "topic" and abs(wind.east - 4.0) < 1.0 and abs(wind.north) < 1.0  # the mean, not a gust
    values, _ = g.diagnostic_values(60.0)
    rms = float(values["wind gust rms [m/s]"])
    assert rms == pytest.approx(3.0, rel=0.15)
    plan = g.plan(g.latest, 60.0)
    extra = cfg.gust_reserve * speed * rms / G
    assert plan.status is Status.OK and plan.height_margin == pytest.approx(cfg.reserve + extra, abs=0.5)
    wild = guidance(cfg)  # a wind estimate scattering by 300 m/s: the reserve stays a valid parameter value
    for k in range(300):
        wild.accept_wind(WindSample(30.0 + 0.1 * k, 99.0 * (-1) ** k, 0.0, 0.0), 30.0 + 0.1 * k)
    assert float(wild.diagnostic_values(60.0)[0]["wind gust rms [m/s]"]) > 60.0  # k V sigma_g / g > 1000 m
    wild.accept(g.latest, 60.0)
    assert wild.plan(wild.latest, 60.0).status is Status.INFEASIBLE  # short of energy, not a crash
    calm = guidance(cfg)
    calm.accept(g.latest, 60.0)
    assert calm.plan(calm.latest, 60.0).height_margin == pytest.approx(cfg.reserve, abs=0.5)


def test_the_first_wind_estimate_is_no_gust_to_the_glide_estimate():
    """The parameters' still air, then the topic's 10 m/s: the step starts a new window, not a 40 m energy jump."""
    cfg = dataclasses.replace(CFG, downrange_mode="glide", glide_ratio=9.0)
    g, speed = guidance(cfg), 40.0
    for k in range(390):  # 39 s gliding east at 10 (better than the 9 of the parameter, adopted slowly)
        t = 0.1 * k
        if k >= 300:  # the topic's estimate from 30 s on
            g.accept_wind(WindSample(t, 10.0, 0.0, 0.0), t)
        x = -12000.0 + speed * t + (10.0 * (t - 30.0) if k >= 300 else 0.0)
        g.accept(StateSample(t, "map", x, -1000.0, 1400.0 - speed * t / 10.0, 0.0, speed), t)
    assert g.wind_now(39.0)[1] == "topic"  # the latest window (30-39 s, 360 m) is after the step
    assert 9.0 < g.estimator.estimate < 9.5 and g.estimator.window_gradient == pytest.approx(0.1, rel=0.01)


def test_a_faulty_speed_gives_a_finite_command_within_the_limits():
    plan = following_sim.straight_plan(5000.0, V)
    for speed in (1e300, 1e-300):
        c = PathFollower(PARAMS).command(plan, 100.0, 80.0, 0.3, speed, 0.05)
        assert math.isfinite(c.bank) and abs(c.bank) <= PARAMS.max_bank
    estimator = GlideEstimator(GlideEstimateParams(GlideModel(10.0, 0.5)))
    estimator.update(0.0, 0.0, 0.0, 1000.0, 1e300, 0.0)
    glide(estimator, 10.0, 30.0, t0=0.1)
    assert estimator.estimate == pytest.approx(10.0, rel=0.01)


def test_the_estimate_window_stays_small_at_any_input_rate():
    params = GlideEstimateParams(GlideModel(10.0, 0.5))
    slow, fast = GlideEstimator(params), GlideEstimator(params)
    sink = 40.0 * math.sin(math.atan(1.0 / 8.0))
    for rate, estimator in ((20.0, slow), (800.0, fast)):
        for k in range(round(40.0 * rate)):
            t = k / rate
            estimator.update(t, 40.0 * t, 0.0, 1500.0 - sink * t, 40.0, 0.0)
    assert fast.estimate == pytest.approx(slow.estimate, rel=0.01) and slow.estimate == pytest.approx(8.0, rel=0.02)
    assert len(fast._window) <= params.window / MIN_SPACING + 1


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_a_gain_or_a_time_constant_not_finite_and_positive_is_refused_by_name(value):
    with pytest.raises(ValueError, match=rf"^l1_damping must be finite and > 0, got {value}$"):
        FollowingParams(l1_damping=value)
    with pytest.raises(ValueError, match=rf"^window must be finite and > 0, got {value}$"):
        GlideEstimateParams(GlideModel(10.0, 0.5), window=value)
    with pytest.raises(ValueError, match=r"^glide_ratio must be finite and > 0, got -1.0$"):
        GlideEstimateParams(GlideModel(-1.0, 0.5), window=value)
