"""JSBSimAircraft against real JSBSim (no mock): engine out, roll step, ground, turns, frames, wind."""

from __future__ import annotations

import math
import time

import jsbsim  # noqa: F401 -- a pinned dependency: its absence is a failure, not a skip
import numpy as np
import pytest

from homotopy_core import STANDARD_GRAVITY as G
from homotopy_guidance.aircraft import Environment, InitialState
from homotopy_guidance.frames import FOOT, GeodeticPoint
from homotopy_guidance.jsbsim_aircraft import JSBSimAircraft, available_models

DT = 0.02
ORIGIN = GeodeticPoint(47.0, 8.0, 50.0)
"""A mid-latitude ENU origin (Coriolis, meridian convergence and the ellipsoid all matter there)."""


@pytest.fixture(scope="module")
def c172p() -> JSBSimAircraft:
    return JSBSimAircraft("c172p")


def fly(ac: JSBSimAircraft, seconds: float, bank: float = 0.0, rate: float = 0.0) -> list:
    return [ac.step(bank, rate, DT) for _ in range(round(seconds / DT))]


# ------------------------------------------------------------------------------ construction
def test_unknown_model_is_a_value_error_listing_the_models() -> None:
    with pytest.raises(ValueError, match="c172p") as e:
        JSBSimAircraft("no_such_aircraft")
    assert "available models" in str(e.value)
    assert {"c172p", "c182", "pa28"} <= set(available_models())


def test_console_is_quiet(capfd: pytest.CaptureFixture[str]) -> None:
    ac = JSBSimAircraft("c172p", seed=1)
    ac.reset(InitialState(0.0, 0.0, 300.0, 0.0, ac.glide_speed), Environment())
    fly(ac, 1.0)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert ac.name == "jsbsim:c172p"


# ------------------------------------------------------------------------------ engine out
def test_engine_is_off_and_thrust_never_positive(c172p: JSBSimAircraft) -> None:
    s0 = c172p.reset(InitialState(0.0, 0.0, 800.0, 0.0, c172p.glide_speed), Environment())
    assert not s0.engine_running and s0.thrust <= 0.0
    fdm = c172p.fdm
    assert fdm["fcs/mixture-cmd-norm[0]"] == 0.0 and fdm["fcs/throttle-cmd-norm[0]"] == 0.0
    states = fly(c172p, 20.0)
    assert not any(s.engine_running for s in states)
    assert max(s.thrust for s in states) <= 0.0
    assert fdm["propulsion/engine[0]/fuel-flow-rate-pps"] == 0.0
    # a steady glide, not a dive: the speed loop holds best glide and the height falls at ~V/E
    assert abs(states[-1].airspeed - c172p.glide_speed) < 0.3
    sink = (states[0].z - states[-1].z) / (states[-1].t - states[0].t)
    assert 3.0 < sink < 5.0
    assert not any(s.stalled for s in states)


def test_set_running_starts_an_engine_so_it_is_not_used(c172p: JSBSimAircraft) -> None:
    """Why the engine is switched off through its controls: propulsion/set-running = 0 starts it."""
    c172p.reset(InitialState(0.0, 0.0, 800.0, 0.0, c172p.glide_speed), Environment())
    c172p.fdm["propulsion/set-running"] = 0
    s = c172p.step(0.0, 0.0, DT)
    assert s.engine_running and s.thrust > 0.0
    assert c172p.fdm["fcs/mixture-cmd-norm[0]"] == 1.0


# ------------------------------------------------------------------------------ roll loop
@pytest.mark.parametrize(("model", "step_deg"), [("c172p", 20.0), ("c172p", -20.0), ("c182", 20.0)])
def test_roll_step_meets_the_bar(model: str, step_deg: float) -> None:
    ac = JSBSimAircraft(model)
    r = ac.roll_step_response(step=math.radians(step_deg))
    assert r.rise_time <= 2.5, r.rise_time
    assert r.overshoot <= 0.10, r.overshoot
    assert r.max_sideslip <= math.radians(2.0), math.degrees(r.max_sideslip)
    assert r.meets()
    assert abs(r.final_error) < math.radians(0.5)
    assert len(r.t) == len(r.bank) == len(r.sideslip)


# ------------------------------------------------------------------------------ ground
def test_descent_into_the_ground_ends_on_the_gear(c172p: JSBSimAircraft) -> None:
    ground = 250.0
    env = Environment(ground_elevation=ground, origin=ORIGIN)
    s0 = c172p.reset(InitialState(100.0, -50.0, ground + 20.0, 1.0, c172p.glide_speed), env)
    assert not s0.on_ground and 18.0 < s0.lowest_height < 19.0  # the gear hangs ~1.5 m below the CG
    states = fly(c172p, 8.0)
    touch = next(i for i, s in enumerate(states) if s.on_ground)
    assert all(s.lowest_height > 0.0 for s in states[:touch])
    assert 3.0 < states[touch].t < 7.0  # ~20 m at ~4 m/s sink
    last = states[-1]
    assert last.on_ground and last.lowest_height == pytest.approx(0.0, abs=0.05)
    assert 1.0 < last.z - ground < 1.8  # the CG stands ~1.35 m up on the wheels


def test_a_start_in_the_ground_is_refused(c172p: JSBSimAircraft) -> None:
    with pytest.raises(ValueError, match="in the ground"):
        c172p.reset(InitialState(0.0, 0.0, 100.5, 0.0, c172p.glide_speed), Environment(ground_elevation=100.0))


# ------------------------------------------------------------------------------ turns
@pytest.mark.parametrize("bank_deg", [20.0, -20.0])
def test_constant_bank_turns_the_track_the_rep103_way(c172p: JSBSimAircraft, bank_deg: float) -> None:
    bank = math.radians(bank_deg)
    s0 = c172p.reset(InitialState(0.0, 0.0, 1000.0, 0.5, c172p.glide_speed, bank), Environment(origin=ORIGIN))
    assert s0.bank == pytest.approx(bank, abs=1e-6)
    states = fly(c172p, 15.0, bank)
    rate = (states[-1].heading - states[0].heading) / (states[-1].t - states[0].t)
    expected = -G * math.tan(bank) / c172p.glide_speed  # positive bank: clockwise, ENU heading decreasing
    assert math.copysign(1.0, rate) == -math.copysign(1.0, bank)
    assert rate == pytest.approx(expected, rel=0.05)
    assert max(abs(s.bank - bank) for s in states) < math.radians(1.0)
    assert max(abs(s.sideslip) for s in states) < math.radians(1.0)


def test_rate_feed_forward_ramp_is_tracked(c172p: JSBSimAircraft) -> None:
    """A guidance-like ramp (10 deg/s to 25 deg, command and its rate) is followed within 1.5 deg."""
    c172p.reset(InitialState(0.0, 0.0, 1000.0, 0.0, c172p.glide_speed), Environment())
    rate, target, worst = math.radians(10.0), math.radians(25.0), 0.0
    for k in range(round(5.0 / DT)):
        t = k * DT
        cmd, ff = (rate * t, rate) if rate * t < target else (target, 0.0)
        s = c172p.step(cmd, ff, DT)
        worst = max(worst, abs(s.bank - min(rate * s.t, target)))
    assert worst < math.radians(1.5)


# ------------------------------------------------------------------------------ frames
def test_the_start_is_reported_where_and_how_it_was_asked(c172p: JSBSimAircraft) -> None:
    env = Environment(ground_elevation=300.0, origin=ORIGIN)
    start = InitialState(x=-2000.0, y=1500.0, altitude=900.0, heading=2.0, airspeed=c172p.glide_speed)
    s = c172p.reset(start, env)
    assert s.t == 0.0
    assert math.hypot(s.x - start.x, s.y - start.y) < 1.0 and abs(s.z - start.altitude) < 1.0
    assert abs(s.heading - start.heading) < math.radians(0.1)
    assert s.airspeed == pytest.approx(start.airspeed, abs=0.01)
    assert c172p.fdm["position/terrain-elevation-asl-ft"] * FOOT == pytest.approx(ORIGIN.height + 300.0, abs=0.01)
    s1 = fly(c172p, 2.0)[-1]  # it moves along that track
    assert abs(math.atan2(s1.y - s.y, s1.x - s.x) - start.heading) < math.radians(0.1)
    assert abs(s1.heading - start.heading) < math.radians(0.1)


def test_heading_is_unwrapped_from_the_start_branch(c172p: JSBSimAircraft) -> None:
    s = c172p.reset(InitialState(0.0, 0.0, 1000.0, 3.0 + 2.0 * math.pi, c172p.glide_speed), Environment())
    assert s.heading == pytest.approx(3.0 + 2.0 * math.pi, abs=1e-3)
    s = fly(c172p, 10.0, math.radians(-25.0))[-1]  # left turn: heading grows through pi, not wrapped
    assert s.heading > 3.0 + 2.0 * math.pi + 0.5


def test_step_counts_whole_model_steps(c172p: JSBSimAircraft) -> None:
    c172p.reset(InitialState(0.0, 0.0, 1000.0, 0.0, c172p.glide_speed), Environment())
    assert c172p.step(0.0, 0.0, 0.015).t == pytest.approx(0.01)
    assert c172p.step(0.0, 0.0, 0.015).t == pytest.approx(0.03)
    assert [c172p.step(0.0, 0.0, DT).t for _ in range(50)][-1] == pytest.approx(1.03)


# ------------------------------------------------------------------------------ wind
def test_crosswind_crab_and_ground_speed(c172p: JSBSimAircraft) -> None:
    """5 m/s from the west (blowing east), ground track north: the nose points west of north and
    the ground velocity is the air velocity plus the wind."""
    env = Environment(origin=ORIGIN, wind_east=5.0, wind_north=0.0)
    track = 0.5 * math.pi
    s0 = c172p.reset(InitialState(0.0, 0.0, 1000.0, track, c172p.glide_speed), env)
    fdm = c172p.fdm
    assert fdm["atmosphere/wind-east-fps"] * FOOT == pytest.approx(5.0, abs=1e-3)
    assert abs(s0.heading - track) < math.radians(0.1)
    states = fly(c172p, 5.0)
    a, b = states[-51], states[-1]
    dt = b.t - a.t
    vg = np.array([(b.x - a.x) / dt, (b.y - a.y) / dt, (b.z - a.z) / dt])
    assert abs(math.atan2(vg[1], vg[0]) - track) < math.radians(0.2)  # the track holds in the wind
    # JSBSim's own air velocity (body axes, rotated to ENU through the attitude), plus the wind
    from homotopy_guidance.jsbsim_aircraft import _euler_matrix
    uvw = np.array([fdm["velocities/u-aero-fps"], fdm["velocities/v-aero-fps"], fdm["velocities/w-aero-fps"]]) * FOOT
    n, e, d = _euler_matrix(fdm["attitude/phi-rad"], fdm["attitude/theta-rad"], fdm["attitude/psi-rad"]).T @ uvw
    air = np.array([e, n, -d])
    assert np.linalg.norm(air) == pytest.approx(b.airspeed, rel=1e-6)
    air_heading = math.atan2(air[1], air[0])
    crab = math.asin(5.0 / math.hypot(air[0], air[1]))
    assert air_heading - track == pytest.approx(crab, abs=math.radians(0.2))  # into the wind: west of north
    ground_speed = math.hypot(vg[0], vg[1])
    assert ground_speed == pytest.approx(math.hypot(air[0] + 5.0, air[1]), rel=0.005)
    assert math.hypot(vg[0] - 5.0, vg[1]) == pytest.approx(math.hypot(air[0], air[1]), rel=0.005)


# ------------------------------------------------------------------------------ stall, performance
def test_stall_numbers_and_a_start_below_the_stall_speed(c172p: JSBSimAircraft) -> None:
    st = c172p.stall
    assert st.alpha == pytest.approx(0.28, abs=0.003)  # the c172p's CL peak (and its alphalimits max)
    assert 1.2 < st.lift_coefficient < 1.35 and 22.0 < st.speed_eas < 27.0
    with pytest.raises(ValueError, match="stall"):
        c172p.reset(InitialState(0.0, 0.0, 1000.0, 0.0, 15.0), Environment())


def test_five_minute_glide_is_cheap(c172p: JSBSimAircraft) -> None:
    c172p.reset(InitialState(0.0, 0.0, 2500.0, 0.0, 55.0), Environment())  # slows to best glide on the way
    t0 = time.process_time()
    states = fly(c172p, 300.0, math.radians(10.0))
    cpu = time.process_time() - t0
    assert states[-1].t == pytest.approx(300.0) and not states[-1].on_ground
    assert abs(states[-1].airspeed - c172p.glide_speed) < 0.5
    assert cpu < 5.0, cpu
