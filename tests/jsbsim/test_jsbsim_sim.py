"""homotopy_guidance_sim --model jsbsim:NAME: the real JSBSim, engine out, flying the real node's commands.

The sim runs in a child process (it isolates its own DDS domain and namespace) on a short scenario,
a downwind_right scaled by 1/2 (400 m up, ~90 s of flight, ~15 s of wall time), twice with the same
seeded sensor noise and latency: the lock-step makes both flights the same. The recorded states
replay offline into the flight's plans, with the parameters the sim flew them with (glide mode at
the model's glide ratio).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import jsbsim
import pytest

from homotopy_guidance import bags, replay
from homotopy_guidance.params import BY_FIELD
from homotopy_guidance.scenario import load_scenario

SHORT = ("--scenario", "downwind_right", "--x", "-1000", "--y", "-500", "--heading", "2.356194490192345",
         "--airspeed", "40.5", "--altitude", "400", "--model", "jsbsim:c172p")
SENSORS = ("--noise", "1,0.3,0.3,0.3", "--latency", "0.1", "--seed", "2")
RUN_ONLY = ("solve_time_median_s", "solve_time_max_s", "record", "report", "params")
"""Real durations and the first run's output paths: the only part of a result that may differ between two runs."""


def run_sim(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    exe = shutil.which("homotopy_guidance_sim")
    assert exe, "homotopy_guidance_sim not on PATH (make setup; source ros2_ws/activate)"
    return subprocess.run([exe, *args], env=dict(os.environ), capture_output=True, text=True, timeout=timeout,
                          check=False)


@pytest.fixture(scope="module")
def flights(tmp_path_factory) -> tuple[dict, dict, Path]:
    """The short flight twice (the first recorded, reported, its parameters written); (first, second, folder)."""
    out = tmp_path_factory.mktemp("jsbsim_flight")
    first = run_sim(*SHORT, *SENSORS, "--json", "--quiet", "--record", str(out / "bag"), "--report",
                    str(out / "report.png"), "--write-params", str(out / "params.yaml"))
    assert first.returncode in (0, 1), first.stdout + first.stderr[-4000:]
    second = run_sim(*SHORT, *SENSORS, "--json", "--quiet")
    assert second.returncode == first.returncode, second.stdout + second.stderr[-4000:]
    return json.loads(first.stdout), json.loads(second.stdout), out


def test_the_flight_is_engine_out_in_glide_mode_and_reported(flights):
    r, _, _ = flights
    assert r["model"] == "jsbsim:c172p" and r["outcome"] in ("crossing", "touchdown")
    assert r["engine_running"] is False and r["max_thrust_n"] <= 0.0  # checked over every JSBSim step
    entry = load_scenario("downwind_right").jsbsim["c172p"]
    assert r["guidance_set_by_sim"] == {BY_FIELD["downrange_mode"].name: "glide",
                                        BY_FIELD["glide_ratio"].name: entry.glide_ratio}
    assert r["bank_commands"] > 1000 and r["missed_commands"] == 0 and r["lockstep_mismatches"] == 0
    assert r["replans"] > 50 and r["plan_statuses"].get("OK", 0) > 0
    assert 0.0 < r["max_bank_deg"] <= r["max_bank_limit_deg"] + 1.0  # the autopilot follows within a degree
    assert abs(r["max_bank_deg"] - r["max_bank_command_deg"]) < 1.0 and r["max_roll_rate_deg_s"] > 0.0
    assert r["net_turn"] == "right" and r["stall"] is None
    end = r["touchdown"] if r["outcome"] == "touchdown" else None
    if end is not None:  # on the gear, before the threshold: the touchdown point and the plan left
        assert end["along_m"] < 0.0 and end["height_m"] == pytest.approx(0.0, abs=0.05)
        assert r["meets_bar"] is False and r["time_s"] > 30.0
    else:
        assert r["height_at_threshold_m"] > 0.0


def test_two_runs_are_the_same_flight(flights):
    first, second, _ = flights
    for r in (first, second):
        for key in RUN_ONLY:
            r.pop(key, None)
    assert first == second
    assert first["sensors"]["latency_s"] == 0.1 and first["sensors"]["seed"] == 2


def test_the_recorded_flight_replays_offline_into_its_plans(flights, capsys):
    r, _, out = flights
    states = bags.read_states(out / "bag")
    assert len(states) >= r["bank_commands"] - 2 and math.isclose(states[1][0] - states[0][0], 5e7)
    assert (out / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rc = replay.main([str(out / "bag"), "--offline", "--quiet", "--json", "--params", str(out / "params.yaml")])
    s = json.loads(capsys.readouterr().out)
    assert rc == 0 and s["plans"] == r["replans"] and s["statuses"] == r["plan_statuses"]


def test_self_test_prints_the_roll_step_against_the_bar():
    proc = run_sim("--model", "jsbsim:c172p", "--self-test", "--quiet", timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "90 % within 2.5 s, overshoot <= 10 %, |sideslip| <= 2 deg" in proc.stdout
    assert proc.stdout.count("meets the bar") == 2 and "step +20 deg" in proc.stdout and "step -20 deg" in proc.stdout


def test_a_model_or_start_jsbsim_cannot_fly_is_refused_before_the_node_starts():
    proc = run_sim("--model", "jsbsim:no_such_plane", timeout=120)
    assert proc.returncode == 2 and "unknown JSBSim model 'no_such_plane'" in proc.stderr and "c182" in proc.stderr
    proc = run_sim(*SHORT[:-6], "--airspeed", "40.5", "--altitude", "1.0", "--model", "jsbsim:c172p", timeout=120)
    assert proc.returncode == 2 and "in the ground" in proc.stderr, proc.stderr
    assert "compiling/loading the solver" not in proc.stderr  # the node never started
    assert [line for line in proc.stderr.splitlines() if "error" in line] == proc.stderr.splitlines()[-1:]


def test_a_model_without_a_scenario_entry_has_its_glide_measured():
    """pa28: no aircraft.jsbsim entry in the bundled scenarios, so the sim measures its best glide and plans
    in glide mode at the measured ratio (the model's own: E ~6.9, docs/jsbsim.md); a user's root works too."""

    from homotopy_guidance import sim

    notes: list[str] = []
    sc = load_scenario("tight")
    model = sim.model_for(sc, "jsbsim:pa28", None, notes.append)
    speed, ratio = model.scenario.initial.airspeed, model.changed[BY_FIELD["glide_ratio"].name]
    assert "measuring pa28's best glide" in notes[0] and "glide mode" in notes[1]
    assert 30.0 < speed < 60.0 and 5.0 < ratio < 8.5 and model.scenario.settings.guidance.glide_ratio == ratio
    own = sim.model_for(sc, "jsbsim:c182", jsbsim.get_default_root_dir(), notes.append)
    assert own.aircraft.name == "jsbsim:c182" and own.scenario.initial.airspeed == sc.jsbsim["c182"].airspeed
    with pytest.raises(sim.ScenarioError, match="available models"):
        sim.model_for(sc, "jsbsim:c172p", str(Path(jsbsim.get_default_root_dir()) / "aircraft"), notes.append)
