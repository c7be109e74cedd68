"""homotopy_guidance_sim: the point-mass model, the flight's end, the sensors, and closed-loop flights
against the live node.

The closed-loop tests run the console script in a child process; it spawns its own DDS-isolated
guidance node with use_sim_time:=true and drives /clock itself in lock-step with the node (as fast
as the node answers), so a ~120 s approach takes ~10 s. The bar (issue 5): every bundled scenario
reaches the threshold with |lateral error| <= 10 m, |track error| <= 2 deg and |bank| <=
limits.max_bank all the way (flown and commanded). JSBSim flights: tests/jsbsim.
"""

import dataclasses
import json
import math
import os
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from homotopy_core import STANDARD_GRAVITY
from homotopy_guidance import bags, conversions, replay, sim
from homotopy_guidance.aircraft import (
    DrydenGusts,
    Environment,
    FlightState,
    Gusts,
    InitialState,
    PointMass,
    PointMassParameters,
    dryden_scales,
)
from homotopy_guidance.flight_figure import draw_wind
from homotopy_guidance.frames import FOOT, RunwayFrame
from homotopy_guidance.params import BY_FIELD
from homotopy_guidance.scenario import SCENARIO_DIR, Sensors, load_scenario, scenario_names
from homotopy_guidance.wind import Wind, WindSample, air_heading, ground_track

NAMES = scenario_names()
STILL_AIR = [name for name in NAMES if not load_scenario(name).windy]
"""The scenarios the still-air planner must fly within the bar (the wind ones show the gap until it plans
in the air mass, issue 19)."""
WINDY = {"crosswind_final", "tailwind_downwind", "headwind_final", "gusts"}
SIM_WORK = "sim: compiling/loading the solver"
"""The sim's first line once its node runs (point mass)."""


def run_sim(*args: str, env: dict, timeout: float = 300.0) -> subprocess.CompletedProcess:
    exe = shutil.which("homotopy_guidance_sim", path=env.get("PATH"))
    assert exe, "homotopy_guidance_sim not on PATH (make setup; source ros2_ws/activate)"
    return subprocess.run([exe, *args], env=env, capture_output=True, text=True, timeout=timeout, check=False)


# ------------------------------------------------------------------------------ the model
def fly_constant(bank: float, seconds: float, params: PointMassParameters, start: InitialState,
                 env: Environment | None = None) -> FlightState:
    aircraft = PointMass(params)
    s = aircraft.reset(start, env or Environment())
    for _ in range(round(seconds / sim.DT)):
        s = aircraft.step(bank, 0.0, sim.DT)
    return s


@pytest.mark.parametrize("bank_deg", [20.0, -25.0])
def test_coordinated_turn_radius_and_rep103_sign(bank_deg):
    """Eq. 3 with L cos(phi) = m g: dpsi/dt = -g tan(phi) / V; right wing down (+) turns clockwise."""
    phi, v = math.radians(bank_deg), 55.0
    model = PointMassParameters(airspeed=v, bank_lag=0.3, max_roll_rate=math.radians(90.0))
    s = fly_constant(phi, 30.0, model, InitialState(0.0, 0.0, 500.0, 0.0, v, bank=phi))
    rate = -STANDARD_GRAVITY * math.tan(phi) / v
    assert math.isclose(s.heading, rate * 30.0, rel_tol=1e-9)
    radius = v * v / (STANDARD_GRAVITY * math.tan(abs(phi)))
    centre = (0.0, radius if phi < 0 else -radius)  # left turn (phi < 0): centre to the left (+y)
    assert math.isclose(math.hypot(s.x - centre[0], s.y - centre[1]), radius, rel_tol=1e-8)
    assert s.z == 500.0


def test_glide_descends_at_the_glide_ratio():
    model = PointMassParameters(airspeed=50.0, glide_ratio=12.0)
    s = fly_constant(0.0, 60.0, model, InitialState(0.0, 0.0, 600.0, math.pi / 2, 50.0))
    assert math.isclose(math.hypot(s.x, s.y) / (600.0 - s.z), 12.0, rel_tol=1e-9)
    assert math.isclose(math.hypot(s.x, s.y, 600.0 - s.z), 50.0 * 60.0, rel_tol=1e-9)


def test_bank_lag_and_roll_rate_limit():
    fast = PointMassParameters(airspeed=55.0, bank_lag=0.5, max_roll_rate=math.radians(90.0))
    s = fly_constant(math.radians(10.0), 0.5, fast, InitialState(0.0, 0.0, 0.0, 0.0, 55.0))
    assert math.isclose(s.bank, math.radians(10.0) * (1.0 - math.exp(-1.0)), rel_tol=1e-6)
    limited = PointMassParameters(airspeed=55.0, bank_lag=0.3, max_roll_rate=math.radians(15.0))
    s = fly_constant(math.radians(30.0), 1.0, limited, InitialState(0.0, 0.0, 0.0, 0.0, 55.0))
    assert math.isclose(s.bank, math.radians(15.0), rel_tol=1e-9)


def test_point_mass_flies_in_the_air_mass():
    """Ground velocity = air velocity + wind; the reported heading is the ground track, held in a crosswind."""
    v, wind = 50.0, (0.0, 8.0)  # blowing north, the track east: the nose points south of east
    env = Environment(wind_east=wind[0], wind_north=wind[1])
    model = PointMassParameters(airspeed=v)
    start = InitialState(0.0, 0.0, 500.0, 0.0, v)
    s = fly_constant(0.0, 20.0, model, start, env)
    assert abs(s.y) < 1e-9 and s.heading == pytest.approx(0.0, abs=1e-12)
    assert s.x / 20.0 == pytest.approx(math.sqrt(v * v - wind[1] ** 2), rel=1e-12)  # crabbed into the wind
    assert (s.wind_east, s.wind_north, s.wind_up) == (*wind, 0.0)
    psi = air_heading(0.0, v, Wind(*wind))
    assert psi == pytest.approx(-math.asin(wind[1] / v)) and ground_track(psi, v, Wind(*wind)) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="no heading"):
        air_heading(0.0, v, Wind(0.0, 60.0))


def test_point_mass_touches_the_ground_at_its_position():
    model = PointMassParameters(airspeed=40.0, glide_ratio=10.0)
    ac = PointMass(model)
    s = ac.reset(InitialState(0.0, 0.0, 102.0, 0.0, 40.0), Environment(ground_elevation=100.0))
    assert s.lowest_height == pytest.approx(2.0) and not s.on_ground
    while not s.on_ground:
        s = ac.step(0.0, 0.0, sim.DT)
    assert -0.1 < s.lowest_height <= 0.0


# ------------------------------------------------------------------------------ the flight's end
def test_threshold_crossing_interpolates():
    threshold = RunwayFrame(100.0, 50.0, math.pi / 2)
    before = FlightState(1.0, 103.0, 40.0, 10.0, math.pi / 2 + 0.02, 50.0, 0.0, lowest_height=9.0)
    after = FlightState(1.2, 103.0, 60.0, 8.0, math.pi / 2 + 0.04, 52.0, 0.0, lowest_height=7.0)
    c = sim.threshold_crossing(threshold, before, after)
    assert c is not None
    assert math.isclose(c["t"], 1.1) and math.isclose(c["lateral"], -3.0) and math.isclose(c["along"], 0.0)
    assert math.isclose(c["track_error"], 0.03) and math.isclose(c["height"], 8.0)
    assert math.isclose(c["airspeed"], 51.0)
    assert sim.threshold_crossing(threshold, after, before) is None
    assert sim.flight_end(threshold, before, after)["kind"] == "crossing"
    abeam = [dataclasses.replace(s, x=s.x + sim.CROSSING_GATE + 10.0) for s in (before, after)]
    assert sim.threshold_crossing(threshold, *abeam) is None  # the line crossed abeam the runway: flying on


def test_touchdown_short_and_stall_end_the_flight():
    threshold = RunwayFrame()
    before = FlightState(5.0, -300.0, 2.0, 0.5, 0.0, 40.0, 0.0, lowest_height=0.5)
    after = FlightState(5.1, -296.0, 2.0, -0.5, 0.0, 40.0, 0.0, lowest_height=-0.5, on_ground=True)
    end = sim.flight_end(threshold, before, after)
    assert end["kind"] == "touchdown" and math.isclose(end["t"], 5.05) and math.isclose(end["along"], -298.0)
    assert math.isclose(end["height"], 0.0, abs_tol=1e-12) and math.isclose(end["lateral"], 2.0)
    stalled = FlightState(5.1, -296.0, 2.0, 40.0, 0.0, 20.0, 0.0, lowest_height=39.0, stalled=True)
    assert sim.flight_end(threshold, before, stalled)["kind"] == "stall"
    assert sim.flight_end(threshold, before, before) is None


def test_sensors_delay_and_noise_the_state_the_node_gets():
    s = [FlightState(0.05 * k, 10.0 * k, 0.0, 500.0, 0.1, 40.0, 0.02, wind_north=k) for k in range(6)]
    perfect = sim.SensorChannel(Sensors(), 0.05, "map")
    got, wind = perfect.measure(10.0, s[0])
    assert (got.stamp, got.x, got.z, got.airspeed, got.bank) == (10.0, 0.0, 500.0, 40.0, 0.02)
    assert got.heading == pytest.approx(0.1, abs=1e-15) and wind == WindSample(10.0, 0.0, 0.0, 0.0)
    late = sim.SensorChannel(Sensors(latency_s=0.1), 0.05, "map")
    out = [late.measure(10.0 + 0.05 * k, x) for k, x in enumerate(s)]
    assert out[:2] == [None, None] and out[2][0].x == 0.0 and out[2][0].stamp == 10.0 and out[5][0].x == 30.0
    assert out[5][1] == WindSample(10.15, 0.0, 3.0, 0.0)  # the wind of the same (late) state
    noisy = [sim.SensorChannel(Sensors(position_m=2.0, heading_deg=1.0, seed=3), 0.05, "map") for _ in range(2)]
    a, b = ([n.measure(10.0, x)[0] for x in s] for n in noisy)
    assert a == b and a[0].x != 0.0 and a[0].airspeed == 40.0  # seeded; no speed noise asked
    windy = sim.SensorChannel(Sensors(position_m=2.0, heading_deg=1.0, seed=3, wind_noise_ms=0.5), 0.05, "map")
    assert [windy.measure(10.0, x)[0] for x in s] == a  # the wind's noise is a stream of its own


def test_the_wind_the_node_gets_is_true_biased_noisy_or_lagged():
    s = [FlightState(0.05 * k, 0.0, 0.0, 500.0, 0.0, 40.0, 0.0, wind_east=-5.0, wind_north=2.0, wind_up=0.5)
         for k in range(4000)]
    given = sim.SensorChannel(Sensors(wind_bias_east=3.0, wind_bias_north=-1.0, wind_noise_ms=0.5, seed=8), 0.05, "m")
    w = np.array([[x.east, x.north, x.up, x.sigma] for x in (given.measure(0.05 * k, x)[1] for k, x in enumerate(s))])
    assert np.allclose(w.mean(axis=0), [-2.0, 1.0, 0.5, 0.5], atol=0.03) and np.allclose(w[:, :3].std(axis=0), 0.5,
                                                                                          rtol=0.05)
    again = sim.SensorChannel(Sensors(wind_bias_east=3.0, wind_bias_north=-1.0, wind_noise_ms=0.5, seed=8), 0.05, "m")
    assert again.measure(0.0, s[0])[1] == WindSample(0.0, *w[0, :3], 0.5)
    step = [FlightState(0.05 * k, 0.0, 0.0, 500.0, 0.0, 40.0, 0.0, wind_east=10.0 * (k > 0)) for k in range(41)]
    lagged = sim.SensorChannel(Sensors(wind_lag_s=2.0), 0.05, "m")
    east = [lagged.measure(0.05 * k, x)[1].east for k, x in enumerate(step)]
    assert east[0] == 0.0 and east[40] == pytest.approx(10.0 * (1.0 - math.exp(-2.0 / 2.0)), rel=1e-12)


def test_the_wind_message_is_mavros_wind_estimation_both_ways():
    """ENU m/s blowing toward in twist.linear, the noise's variance on the covariance's linear diagonal."""
    w = WindSample(12.25, -3.0, 4.0, 0.5, 0.2)
    msg = conversions.wind_message(w, "map")
    assert (msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec) == ("map", 12, 250_000_000)
    linear = msg.twist.twist.linear
    assert (linear.x, linear.y, linear.z) == (-3.0, 4.0, 0.5) and msg.twist.twist.angular.z == 0.0
    assert np.array_equal(np.reshape(msg.twist.covariance, (6, 6)), np.diag([0.2**2] * 3 + [0.0] * 3))
    assert conversions.wind_of_message(msg) == w
    vector = conversions.wind_vector(Wind(-3.0, 4.0))  # PlanApproach's request wind
    assert (vector.x, vector.y, vector.z) == (-3.0, 4.0, 0.0) and conversions.wind_of_vector(vector) == Wind(-3.0, 4.0)


# ------------------------------------------------------------------------------ gusts
def test_dryden_scales_are_mil_f_8785c_low_altitude():
    assert dryden_scales(1000.0 * FOOT) == pytest.approx((1000.0 * FOOT, 1000.0 * FOOT, 1.0))
    l_u, l_w, ratio = dryden_scales(100.0 * FOOT)
    assert l_u / FOOT == pytest.approx(100.0 / (0.177 + 0.0823) ** 1.2) and l_w / FOOT == pytest.approx(100.0)
    assert ratio == pytest.approx((0.177 + 0.0823) ** 0.4)
    assert dryden_scales(2000.0) == dryden_scales(1000.0 * FOOT) and dryden_scales(0.0) == dryden_scales(10.0 * FOOT)


def test_dryden_gusts_have_the_rms_and_correlations_of_their_spectra():
    """At 600 m and 50 m/s (L = 304.8 m): sigma_u = sigma_v = sigma_w = rms; the longitudinal correlation
    exp(-xi / L), the lateral (1 - xi / (2 L)) exp(-xi / L) (the Dryden forms), at xi = L flown."""
    g, dt, v = DrydenGusts(Gusts(rms=3.0, seed=2)), 0.5, 50.0
    rows = []
    for _ in range(40_000):
        g.advance(dt, v, 600.0)
        rows.append(g.gust(600.0, 0.0))  # heading east: u east, v to the right (south), w down
    e, n, u = np.array(rows).T
    assert np.allclose([e.std(), n.std(), u.std()], 3.0, rtol=0.08) and np.allclose([e.mean(), n.mean()], 0.0, atol=0.3)
    lag = round(1000.0 * FOOT / v / dt)
    corr = [float(np.mean(x[:-lag] * x[lag:]) / np.var(x)) for x in (e, n, u)]
    assert corr == pytest.approx([math.exp(-1.0), 0.5 * math.exp(-1.0), 0.5 * math.exp(-1.0)], abs=0.05)
    same, other = (DrydenGusts(Gusts(rms=3.0, seed=k)) for k in (2, 3))
    same.advance(dt, v, 600.0)
    other.advance(dt, v, 600.0)
    assert same.gust(600.0, 0.0) == rows[0] != other.gust(600.0, 0.0)
    assert DrydenGusts(Gusts()).gust(600.0, 1.0) == (0.0, 0.0, 0.0)


def test_the_point_mass_flies_through_seeded_gusts():
    model = PointMassParameters(airspeed=50.0, glide_ratio=10.0)
    start = InitialState(0.0, 0.0, 600.0, 0.5, 50.0)
    env = Environment(wind_east=4.0, wind_north=-2.0, gusts=Gusts(rms=3.0, seed=5))
    flights = []
    for e in (env, env, Environment(wind_east=4.0, wind_north=-2.0)):
        aircraft = PointMass(model)
        states = [aircraft.reset(start, e)]
        states += [aircraft.step(0.0, 0.0, sim.DT) for _ in range(3000)]
        flights.append(states)
    gusty, again, calm = flights
    assert gusty == again and gusty[-1].x != calm[-1].x and gusty[-1].z != calm[-1].z  # w moves it up or down
    assert gusty[0].heading == 0.5 and calm[-1].heading == pytest.approx(0.5, abs=1e-12)
    w = np.array([(s.wind_east, s.wind_north, s.wind_up) for s in gusty])
    assert np.ptp(w[:, 0]) > 1.0 and np.all(w[:, 2] == [s.wind_up for s in gusty])
    drift = np.array([gusty[-1].x - calm[-1].x, gusty[-1].y - calm[-1].y])
    assert np.hypot(*drift) < 60.0 * 4.0  # the gusts average out over ~60 s (L / V ~ 6 s)


def test_bundled_scenarios_are_valid():
    assert {"downwind_left", "downwind_right", "straight_in", "tight"} <= set(STILL_AIR)
    assert set(NAMES) - set(STILL_AIR) == WINDY
    for name in NAMES:
        sc = load_scenario(name)
        assert sc.description and sc.settings.invalid_reason() == "" and not sc.warning
        assert sc.point_mass().airspeed > 0 and sc.initial.airspeed > 0
        assert (sc.wind, sc.gusts) == ((0.0, 0.0), Gusts()) or name in WINDY
        assert {"c172p", "c182"} <= set(sc.jsbsim) and sc.sensors.perfect and sc.sensors.true_wind
        glide, changed = sc.in_glide(sc.jsbsim["c172p"].glide_ratio)
        mode, ratio = BY_FIELD["downrange_mode"].name, BY_FIELD["glide_ratio"].name
        assert changed == {mode: "glide", ratio: sc.jsbsim["c172p"].glide_ratio}
        assert glide.settings.guidance.downrange_mode == "glide" and glide.values[ratio] == 10.40


def test_scenario_sections_are_checked(tmp_path):
    text = (SCENARIO_DIR / "tight.yaml").read_text()
    for bad, words in ((text.replace("bank_lag", "bank_lagg"), "bank_lagg"),
                       (text.replace("c182: {airspeed: 43.0, glide_ratio: 10.51}", "c182: {airspeed: 43.0}"),
                        "missing glide_ratio"),
                       (text.replace("  expect:", "  wind: {east: 3.0, up: 1.0}\n  expect:"), "up")):
        path = tmp_path / "bad.yaml"
        path.write_text(bad)
        with pytest.raises(sim.ScenarioError, match=words):
            load_scenario(str(path))
    for bad, words in (("wind: {gust_rms: -1.0}", "gust_rms"), ("sensors: {wind_noise_ms: -0.5}", "wind_noise_ms")):
        path.write_text(text.replace("  expect:", f"  {bad}\n  expect:"))
        with pytest.raises(sim.ScenarioError, match=words):
            load_scenario(str(path))
    path.write_text(text.replace("  expect:", "  wind: {east: -4.0, gust_rms: 2.5, gust_seed: 3}\n"
                                 "  sensors: {position_m: 1.5, seed: 7, wind_bias_east: -3.0}\n  expect:"))
    sc = load_scenario(str(path))
    assert sc.wind == (-4.0, 0.0) and sc.gusts == Gusts(2.5, 3) and sc.windy
    assert sc.sensors == Sensors(position_m=1.5, seed=7, wind_bias_east=-3.0) and not sc.sensors.true_wind


# ------------------------------------------------------------------------------ closed loop
def check_bar(r: dict, name: str) -> None:
    sc = load_scenario(name)
    limit = math.degrees(sc.settings.guidance.max_bank)
    assert r["outcome"] == "crossing" and r["reached"], r
    assert abs(r["lateral_error_m"]) <= sim.LATERAL_BAR, r
    assert abs(r["track_error_deg"]) <= sim.HEADING_BAR_DEG, r
    assert r["height_at_threshold_m"] >= 0.0 and r["touchdown"] is None and r["stall"] is None
    assert r["max_bank_deg"] <= limit and r["max_bank_command_deg"] <= limit, r
    assert math.isclose(r["max_bank_limit_deg"], limit)
    roll_limit = math.degrees(sc.point_mass().max_roll_rate)
    assert 0.0 < r["max_roll_rate_deg_s"] <= roll_limit + 1e-6  # the aircraft's own roll-rate limit
    assert 0.0 < r["max_roll_rate_command_deg_s"] <= r["max_roll_rate_limit_deg_s"] + 1e-9
    assert r["meets_bar"] is True and r["guidance_set_by_sim"] == {}
    assert r["replans"] >= 2 and r["plan_statuses"].get("OK", 0) >= 1
    assert 0.0 < r["solve_time_median_s"] <= r["solve_time_max_s"] < 2.0
    assert r["engine_running"] is False and r["max_thrust_n"] == 0.0
    # lock-step: every command tick got its bank_command, each the mirror's
    assert r["bank_commands"] > 100 and r["missed_commands"] == 0 and r["lockstep_mismatches"] == 0, r
    if sc.expect.get("turn"):
        assert r["net_turn"] == sc.expect["turn"], r


def test_wind_scenarios_are_the_issue_s():
    """10 m/s across the final, 15 m/s behind the downwind leg, a headwind on final, 3 m/s rms gusts."""
    course = load_scenario("crosswind_final").settings.guidance.runway_course
    along = {name: Wind(*load_scenario(name).wind) for name in WINDY}
    assert abs(along["crosswind_final"].cross(course)) == 10.0 and along["crosswind_final"].along(course) == 0.0
    downwind = load_scenario("tailwind_downwind").initial.heading
    assert along["tailwind_downwind"].along(downwind) == pytest.approx(15.0)
    assert along["headwind_final"].along(course) == -10.0 and along["headwind_final"].cross(course) == 0.0
    assert load_scenario("gusts").gusts == Gusts(3.0, 1)


def test_the_wind_arrow_points_where_the_air_goes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    sc = replace(load_scenario("crosswind_final"), gusts=Gusts(3.0, 1))
    draw_wind(ax, sim.wind_arrow(sc))
    (arrow,) = ax.collections
    assert (float(arrow.U[0]), float(arrow.V[0])) == (0.0, -10.0)  # toward the south
    assert ax.texts[0].get_text() == "wind 10 m/s from 000 + gusts 3 rms"
    plt.close(fig)
    assert sim.wind_arrow(load_scenario("tight")) is None


@pytest.mark.parametrize("name", STILL_AIR)
def test_scenario_reaches_the_threshold_within_the_bar(name, ros_env):
    proc = run_sim("--scenario", name, "--json", env=ros_env)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    check_bar(json.loads(proc.stdout), name)


def test_custom_state_record_replay_and_report(tmp_path, ros_env):
    """Initial state from the command line (guidance of straight_in), recorded and replayed offline: the
    replay makes the flight's plans (one state per command tick, the sim's call sequence)."""
    bag, png = tmp_path / "flight", tmp_path / "sim.png"
    proc = run_sim("--scenario", "straight_in", "--x", "-5500", "--y", "-350", "--heading", "0.0",
                   "--airspeed", "55", "--altitude", "520", "--record", str(bag), "--report", str(png), env=ros_env)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    for words in ("reached the threshold", "lateral error", "track error", "at threshold", "max |bank|", "plans",
                  "turn", "solve time", "engine          not running", "bank commands", "differ from the mirror",
                  "meets the bar   yes"):
        assert words in proc.stdout
    assert proc.stderr.startswith(SIM_WORK), proc.stderr
    quiet = run_sim("--scenario", "tight", "--quiet", "--json", env=ros_env)
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
    states = bags.read_states(bag)
    assert len(states) > 1000 and states[0][1].x == -5500.0 and states[0][1].z == 520.0
    times = np.array([t for t, _ in states]) * 1e-9
    assert np.allclose(np.diff(times), 1.0 / load_scenario("straight_in").settings.command_rate)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert replay.main([str(bag), "--offline", "--quiet", "--params", str(SCENARIO_DIR / "straight_in.yaml")]) == 0


def test_touchdown_short_is_said_in_words_json_and_exit_code(ros_env):
    """Too low for the distance: every plan INFEASIBLE "short by", the best-effort path flown toward the
    runway into the ground before the threshold."""
    start = ("--scenario", "straight_in", "--x", "-3000", "--y", "500", "--heading", "0", "--airspeed", "35",
             "--altitude", "100")
    proc = run_sim(*start, "--quiet", env=ros_env)
    assert proc.returncode == 1, proc.stdout + proc.stderr[-4000:]
    assert "TOUCHDOWN SHORT after" in proc.stdout and "before the threshold line" in proc.stdout
    assert "meets the bar   NO" in proc.stdout and "reached the threshold" not in proc.stdout
    r = json.loads(run_sim(*start, "--quiet", "--json", env=ros_env).stdout)
    assert r["outcome"] == "touchdown" and not r["reached"] and not r["meets_bar"]
    # the glide's reach, less what the best-effort path's turn toward the centreline costs
    assert -3000.0 + 12.0 * 100.0 - 60.0 < r["touchdown"]["along_m"] < -3000.0 + 12.0 * 100.0
    assert r["time_s"] == pytest.approx(1200.0 / 35.0, rel=0.05) and set(r["plan_statuses"]) == {"INFEASIBLE"}


def test_two_runs_give_the_same_flight(ros_env):
    """Lock-step: the same scenario, with seeded sensor noise and latency, gusts and a noisy wind on the
    wind topic, gives the same result twice."""
    args = ("--scenario", "tight", "--noise", "3,0.5,0.5,0.5", "--latency", "0.1", "--gusts", "2", "--wind-noise",
            "0.5", "--seed", "4", "--json", "--quiet")
    first, second = (json.loads(run_sim(*args, env=ros_env).stdout) for _ in range(2))
    for r in (first, second):
        for timing in ("solve_time_median_s", "solve_time_max_s"):
            r.pop(timing)
    assert first == second
    assert first["sensors"] == {"position_m": 3.0, "heading_deg": 0.5, "speed_ms": 0.5, "bank_deg": 0.5,
                                "latency_s": 0.1, "seed": 4, "wind_bias_east": 0.0, "wind_bias_north": 0.0,
                                "wind_noise_ms": 0.5, "wind_lag_s": 0.0}
    assert first["gusts"] == {"rms_ms": 2.0, "seed": 4}
    assert first["lockstep_mismatches"] == 0 and first["missed_commands"] == 0 and first["reached"]


def test_a_wind_flight_publishes_and_records_the_wind_it_gives(tmp_path, ros_env):
    """crosswind_final with a 3 m/s error on the wind given: the node plans in the air mass of the wind it
    is given and flies the ground track onto the runway (the bar); the bag holds one wind per state,
    stamped as it, the wind plus the bias."""
    bag, png = tmp_path / "flight", tmp_path / "wind.png"
    proc = run_sim("--scenario", "crosswind_final", "--wind-bias=-3,0", "--json", "--quiet", "--record", str(bag),
                   "--report", str(png), env=ros_env)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    r = json.loads(proc.stdout)
    assert r["wind_ms"] == {"east": 0.0, "north": -10.0} and r["lockstep_mismatches"] == 0 and r["meets_bar"]
    assert abs(r["lateral_error_m"]) <= 10.0 and abs(r["track_error_deg"]) <= 2.0
    states, winds = bags.read_states(bag), bags.read_topic(bag, "wind")
    assert len(winds) == len(states) == r["bank_commands"] and [t for t, _ in winds] == [t for t, _ in states]
    first = conversions.wind_of_message(winds[0][1])
    assert first == WindSample(states[0][1].stamp, -3.0, -10.0, 0.0, 0.0)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_command_lines(ros_env):
    proc = run_sim("--scenario", "nowhere", env=ros_env, timeout=60)
    assert proc.returncode == 2 and "no scenario 'nowhere'" in proc.stderr and "downwind_left" in proc.stderr
    proc = run_sim("--x", "1.0", env=ros_env, timeout=60)
    assert proc.returncode == 2 and "go together" in proc.stderr
    for args, words in ((("--model", "jet"), "point_mass or jsbsim:NAME"), (("--noise", "1,2"), "4 comma"),
                        (("--wind", "a,b"), "EAST,NORTH"), (("--self-test",), "needs a JSBSim model"),
                        (("--jsbsim-root", "/tmp"), "--jsbsim-root needs")):
        proc = run_sim(*args, env=ros_env, timeout=60)
        assert proc.returncode == 2 and words in proc.stderr and SIM_WORK not in proc.stderr, (args, proc.stderr)
        assert len(proc.stderr.splitlines()) == 1, proc.stderr
    assert "ROS_DOMAIN_ID" in os.environ  # the test run is isolated too (conftest)
    assert Path(SCENARIO_DIR).is_dir()


def test_an_initial_state_without_a_scenario_glides_so_the_altitude_counts():
    """--x/--y/--heading/--airspeed/--altitude alone: straight_in's guidance (glide mode); nothing: downwind_right."""
    custom = sim.scenario_of(sim.parse_args(["--x", "-3500", "--y", "1800", "--heading", "0.4", "--airspeed", "55",
                                             "--altitude", "900"]))
    assert custom.settings.guidance.downrange_mode == "glide" and custom.initial.altitude == 900.0
    assert custom.settings == load_scenario(sim.CUSTOM_SCENARIO).settings
    assert sim.scenario_of(sim.parse_args([])).name == sim.DEFAULT_SCENARIO == "downwind_right"


def test_the_monte_carlo_tool_flies_seeded_glides_in_gusts_and_writes_its_document(tmp_path):
    """One gusty point-mass flight of ``jsbsim_mc`` (the real sim, the node in its own process): the document
    names the command, the gusts, the flight's outcome, and links its figure."""
    from homotopy_guidance import jsbsim_mc

    out = tmp_path / "gusts_point_mass.md"
    assert jsbsim_mc.main(["--flights", "1", "--jobs", "1", "--models", "point_mass", "--gusts", "3", "--out",
                           str(out), "--json", str(tmp_path / "rows.json")]) == 0
    text = out.read_text()
    assert text.startswith("# Point-mass Monte Carlo: engine-out glides over the envelope, in gusts of 3 m/s rms")
    assert "--models point_mass --gusts 3" in text and "--gusts 3 --seed 1" in text
    (row,) = json.loads((tmp_path / "rows.json").read_text())
    assert row["model"] == "point_mass" and row["outcome"] in ("crossing", "touchdown", "stall", "time_limit")
    assert "(jsbsim/gusts_point_mass.png)" in text and (tmp_path / "jsbsim" / "gusts_point_mass.png").stat().st_size
