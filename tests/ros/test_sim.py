"""homotopy_guidance_sim: the point-mass model, and closed-loop flights against the live node.

The closed-loop tests run the console script in a child process; it spawns its own DDS-isolated
guidance node with use_sim_time:=true and drives /clock itself at SPEED x real time (waiting at
each command tick for the node's command), so a ~120 s approach takes ~20 s. The bar (issue 5):
every bundled scenario reaches the threshold with |lateral error| <= 10 m, |heading error| <= 2 deg
and |bank| <= limits.max_bank all the way (flown and commanded).
"""

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from homotopy_core import STANDARD_GRAVITY
from homotopy_guidance import bags, replay, sim
from homotopy_guidance.aircraft import Environment, FlightState, InitialState, PointMass, PointMassParameters
from homotopy_guidance.frames import RunwayFrame
from homotopy_guidance.scenario import SCENARIO_DIR, load_scenario, scenario_names

SPEED = "8"
NAMES = scenario_names()


def run_sim(*args: str, env: dict, timeout: float = 300.0) -> subprocess.CompletedProcess:
    exe = shutil.which("homotopy_guidance_sim", path=env.get("PATH"))
    assert exe, "homotopy_guidance_sim not on PATH (make setup; source ros2_ws/activate)"
    return subprocess.run([exe, *args], env=env, capture_output=True, text=True, timeout=timeout, check=False)


# ------------------------------------------------------------------------------ the model
def fly_constant(bank: float, seconds: float, params: PointMassParameters, start: InitialState) -> FlightState:
    aircraft = PointMass(params)
    s = aircraft.reset(start, Environment())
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


def test_threshold_crossing_interpolates():
    threshold = RunwayFrame(100.0, 50.0, math.pi / 2)
    before = FlightState(1.0, 103.0, 40.0, 10.0, math.pi / 2 + 0.02, 50.0, 0.0)
    after = FlightState(1.2, 103.0, 60.0, 8.0, math.pi / 2 + 0.04, 50.0, 0.0)
    c = sim.threshold_crossing(threshold, before, after, before.t, after.t)
    assert c is not None
    assert math.isclose(c["t"], 1.1) and math.isclose(c["lateral_error"], -3.0)
    assert math.isclose(c["heading_error"], 0.03) and math.isclose(c["altitude"], 9.0)
    assert sim.threshold_crossing(threshold, after, before, after.t, before.t) is None


def test_bundled_scenarios_are_valid():
    assert {"downwind_left", "downwind_right", "straight_in", "tight"} <= set(NAMES)
    for name in NAMES:
        sc = load_scenario(name)
        assert sc.description and sc.settings.invalid_reason() == "" and not sc.warning
        assert sc.point_mass().airspeed > 0 and sc.initial.airspeed > 0


# ------------------------------------------------------------------------------ closed loop
def check_bar(r: dict, name: str) -> None:
    sc = load_scenario(name)
    limit = math.degrees(sc.settings.guidance.max_bank)
    assert r["reached"], r
    assert abs(r["lateral_error_m"]) <= sim.LATERAL_BAR, r
    assert abs(r["heading_error_deg"]) <= sim.HEADING_BAR_DEG, r
    assert r["max_bank_deg"] <= limit and r["max_bank_command_deg"] <= limit, r
    assert math.isclose(r["max_bank_limit_deg"], limit)
    roll_limit = math.degrees(sc.point_mass().max_roll_rate)
    assert 0.0 < r["max_roll_rate_deg_s"] <= roll_limit + 1e-6  # the aircraft's own roll-rate limit
    assert r["meets_bar"] is True
    assert r["replans"] >= 2 and r["plan_statuses"].get("OK", 0) >= 1
    assert 0.0 < r["solve_time_median_s"] <= r["solve_time_max_s"] < 2.0
    # every command tick waited for its bank_command; a late one holds the last (counted, rare)
    assert r["bank_commands"] > 100 and 0 <= r["missed_commands"] <= 0.05 * r["bank_commands"], r
    if sc.expect.get("turn"):
        assert r["first_turn"] == sc.expect["turn"], r


@pytest.mark.parametrize("name", NAMES)
def test_scenario_reaches_the_threshold_within_the_bar(name, ros_env):
    proc = run_sim("--scenario", name, "--speed", SPEED, "--json", env=ros_env)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    check_bar(json.loads(proc.stdout), name)


def test_custom_state_record_and_report(tmp_path, ros_env):
    """Initial state from the command line (guidance of straight_in), recorded and replayed."""
    bag, png = tmp_path / "flight", tmp_path / "sim.png"
    proc = run_sim("--scenario", "straight_in", "--x", "-5500", "--y", "-350", "--heading", "0.0",
                   "--airspeed", "55", "--altitude", "470", "--speed", SPEED, "--record", str(bag), "--report",
                   str(png), env=ros_env)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    for words in ("reached the threshold", "lateral error", "heading error", "max |bank|", "replans",
                  "solve time", "bank commands", "not in time", "meets the bar   yes"):
        assert words in proc.stdout
    assert proc.stderr.startswith("sim: waiting for the guidance node's first plan"), proc.stderr
    quiet = run_sim("--scenario", "tight", "--speed", SPEED, "--quiet", env=ros_env)
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
    states = bags.read_states(bag)
    assert len(states) > 300 and states[0][1].x == -5500.0 and states[0][1].z == 470.0
    times = np.array([t for t, _ in states]) * 1e-9
    assert np.allclose(np.diff(times), 1.0 / sim.STATE_RATE)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert replay.main([str(bag), "--offline", "--quiet", "--params", str(SCENARIO_DIR / "straight_in.yaml")]) == 0


def test_bad_command_lines(ros_env):
    proc = run_sim("--scenario", "nowhere", env=ros_env, timeout=60)
    assert proc.returncode == 2 and "no scenario 'nowhere'" in proc.stderr and "downwind_left" in proc.stderr
    proc = run_sim("--x", "1.0", env=ros_env, timeout=60)
    assert proc.returncode == 2 and "go together" in proc.stderr
    assert "ROS_DOMAIN_ID" in os.environ  # the test run is isolated too (conftest)
    assert Path(SCENARIO_DIR).is_dir()
