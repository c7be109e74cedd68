"""Planning in the air mass (homotopy_guidance.air_path, the planner in a wind) and the wind input: no ROS."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import homotopy_core as hc
from homotopy_guidance.air_path import air_runway, shortest_air_length, to_air, to_ground
from homotopy_guidance.config import GuidanceConfig
from homotopy_guidance.guidance import Guidance
from homotopy_guidance.planner import Planner, StateSample, Status, horizontal_speed
from homotopy_guidance.wind import Wind, WindSample, ground_speed

CFG = GuidanceConfig()
STATE = StateSample(0.0, "map", -3000.0, 1500.0, 700.0, -0.6, 40.0)
WINDS = (Wind(0.0, -10.0), Wind(10.0, 0.0), Wind(-15.0, 0.0), Wind(7.0, 7.0))


def test_a_wind_below_1e_9_m_s_plans_the_still_air_plan_to_rounding():
    calm = Planner(CFG).plan(STATE)
    tiny = Planner(CFG).in_wind(Wind(1e-10, -1e-10)).plan(STATE)
    assert calm.ok and tiny.ok and tiny.downrange == pytest.approx(calm.downrange, rel=1e-12)
    for name in ("x", "y", "heading", "bank_angle", "height"):
        assert np.allclose(getattr(tiny, name), getattr(calm, name), rtol=0.0, atol=1e-7), name
    assert Planner(CFG).in_wind(Wind()).plan(STATE).x.tobytes() == calm.x.tobytes()  # still air: bit for bit


@pytest.mark.parametrize("wind", WINDS, ids=str)
def test_in_a_wind_the_ground_track_ends_on_the_runway_and_the_bank_is_the_air_paths(wind):
    p = Planner(CFG).in_wind(wind).plan(STATE)
    assert p.ok, p.message
    assert math.hypot(p.x[-1], p.y[-1]) < 1.0  # the threshold (runway at the origin, course 0)
    assert abs(math.remainder(p.heading[-1], 2 * math.pi)) < math.radians(0.2)
    assert p.wind == (wind.east, wind.north)
    vh = horizontal_speed(STATE, CFG)
    gx, gy = to_ground(p.air_x, p.air_y, p.arc_length, wind, vh)
    assert np.allclose(gx, p.x) and np.allclose(gy, p.y)  # p_g = p_a + W s / V_h
    assert np.allclose(np.tan(p.bank_angle), -p.curvature * p.airspeed**2 / hc.STANDARD_GRAVITY)
    final = p.arc_length >= p.downrange - p.final_length * vh / float(ground_speed(0.0, vh, wind)) + 1e-6
    assert np.allclose(p.y[final], 0.0, atol=1e-6) and np.allclose(p.bank_angle[final], 0.0)  # on the centreline


def test_a_wind_at_or_above_the_airspeed_is_infeasible_with_the_reason():
    p = Planner(CFG).in_wind(Wind(0.0, 45.0)).plan(STATE)
    assert p.status is Status.INFEASIBLE and "at or above the airspeed" in p.message and len(p.x) == 0


def test_the_air_runway_moves_with_the_flight_time_and_is_the_runway_in_still_air():
    runway, vh = CFG.threshold, 40.0
    assert air_runway(runway, Wind(), vh, 5000.0, 500.0).frame is runway
    air = air_runway(runway, Wind(0.0, 10.0), vh, 4000.0, 500.0)
    assert air.time == pytest.approx(100.0)
    assert (air.frame.x, air.frame.y) == pytest.approx((0.0, -1000.0))  # threshold - W T
    assert air.frame.course == pytest.approx(-math.asin(10.0 / vh))  # crab into the wind from the left
    assert air.final == pytest.approx(500.0 * vh / math.sqrt(vh**2 - 100.0))
    x, y = np.array([1.0, 2.0]), np.array([3.0, 4.0])
    back = to_air(*to_ground(x, y, np.array([40.0, 80.0]), Wind(3.0, -2.0), vh), np.array([40.0, 80.0]),
                  Wind(3.0, -2.0), vh)
    assert np.allclose(back, (x, y))


@pytest.mark.parametrize("wind", (Wind(), Wind(-12.0, 0.0), Wind(12.0, 0.0), Wind(0.0, 12.0)), ids=str)
def test_the_shortest_air_length_is_the_fixed_point_of_the_moving_target_bound(wind):
    runway, vh, radius = CFG.threshold, 40.0, 300.0
    length = shortest_air_length(runway, wind, vh, 500.0, -3000.0, 1500.0, -0.6, radius)
    air = air_runway(runway, wind, vh, length, 500.0)
    xr, yr = air.frame.to_runway(-3000.0, 1500.0)
    d = hc.shortest_length(float(xr) + air.final, float(yr), float(air.frame.heading_to_runway(-0.6)), radius)
    assert length == pytest.approx(air.final + d, rel=1e-8)


def test_an_odometry_ground_speed_is_taken_as_the_air_velocity_in_a_wind():
    wind = Wind(-10.0, 0.0)  # a headwind for a track east: 40 m/s of air, 30 over the ground
    s = dataclasses.replace(STATE, heading=0.0, airspeed=30.0, over_ground=True)
    air = dataclasses.replace(STATE, heading=0.0, airspeed=40.0)
    p, q = Planner(CFG).in_wind(wind).plan(s), Planner(CFG).in_wind(wind).plan(air)
    assert p.ok and p.airspeed == pytest.approx(40.0) and p.downrange == pytest.approx(q.downrange)


# ------------------------------------------------------------------------------ the guidance's wind input
def guidance(**fields: object) -> Guidance:
    cfg = dataclasses.replace(CFG, wind_east=1.0, wind_north=2.0, **fields)
    return Guidance(Planner(cfg), replan_period=1.0, input_timeout=1.0)


def test_the_wind_in_use_is_the_topics_then_held_then_the_parameters():
    g = guidance(wind_timeout=5.0, wind_hold=10.0)
    assert g.wind_now(0.0) == (Wind(1.0, 2.0), "parameter (no wind received)", False)
    assert g.accept_wind(WindSample(0.0, -8.0, 3.0, 0.0), 0.0) == ""
    assert g.wind_now(4.0)[:2] == (Wind(-8.0, 3.0), "topic")
    wind, source, warn = g.wind_now(12.0)
    assert wind == Wind(-8.0, 3.0) and "held: 12.0 s old" in source and warn
    wind, source, warn = g.wind_now(16.0)
    assert wind == Wind(1.0, 2.0) and source.startswith("parameter: the topic's wind is 16.0 s old") and warn
    values, warning = g.diagnostic_values(16.0)
    assert values["wind east [m/s]"] == "1.00" and warning.startswith("wind: parameter")
    p = guidance(wind_source="parameter")
    p.accept_wind(WindSample(0.0, -8.0, 3.0, 0.0), 0.0)
    assert p.wind_now(1.0) == (Wind(1.0, 2.0), "parameter", False)


@pytest.mark.parametrize("bad", ((math.nan, 0.0), (math.inf, 1.0), (80.0, 80.0)))
def test_a_bad_wind_is_counted_with_its_reason_and_changes_nothing(bad):
    g = guidance()
    reason = g.accept_wind(WindSample(0.0, *bad, 0.0), 0.0)
    assert reason and g.wind_rejections == 1 and g.last_wind_rejection == reason
    assert g.wind_now(0.0)[0] == Wind(1.0, 2.0)


def test_a_wind_change_beyond_replan_change_triggers_a_replan_in_it():
    g = guidance(wind_replan_change=2.0, wind_time_constant=0.0)  # the latest estimate, not its mean
    g.accept(STATE, 0.0)
    first = g.plan(g.due(0.0), 0.0)
    assert first.ok and first.wind == (1.0, 2.0)
    g.accept(dataclasses.replace(STATE, stamp=0.2), 0.2)
    g.accept_wind(WindSample(0.2, 2.0, 3.0, 0.0), 0.2)  # 1.4 m/s: not yet
    assert g.due(0.2) is None
    g.accept_wind(WindSample(0.3, 4.0, 2.0, 0.0), 0.3)  # 3 m/s from the plan's: due with the next state
    assert g.due(0.3) is None
    g.accept(dataclasses.replace(STATE, stamp=0.35), 0.35)
    s = g.due(0.35)
    assert s is not None and g.plan(s, 0.35).wind == (4.0, 2.0)


def test_plans_use_the_topics_mean_wind_which_follows_a_step_with_its_time_constant():
    g = guidance(wind_time_constant=20.0)
    g.accept_wind(WindSample(0.0, 2.0, 3.0, 0.0), 0.0)
    assert g.wind_now(0.0)[0] == Wind(2.0, 3.0)  # the first estimate at once
    for k in range(1, 201):  # then 6 m/s more east for 20 s, at 10 Hz
        g.accept_wind(WindSample(0.1 * k, 8.0, 3.0, 0.0), 0.1 * k)
    assert g.wind_now(20.0)[0].east == pytest.approx(2.0 + 6.0 * (1.0 - math.exp(-1.0)), rel=1e-9)
