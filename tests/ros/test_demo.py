"""homotopy_guidance_demo (``make demo``): what it prints of the node's plan, and the whole run."""

import math
import re
import shutil
import subprocess

import numpy as np
import pytest

from homotopy_guidance import conversions, demo
from homotopy_guidance.config import settings_from
from homotopy_guidance.guidance import build_guidance


@pytest.fixture(scope="module")
def scenario_plan():
    """The demo's plan made offline by the node's own Guidance: (approach_path message, settings, attempt)."""
    settings = settings_from(demo.node_values())
    guidance = build_guidance(settings)
    assert guidance.accept(demo.scenario_sample(1.0), 1.0) == ""
    attempt = guidance.plan(guidance.due(1.0), 1.0)
    assert attempt.ok, attempt.message
    return conversions.approach_path(attempt, guidance.plan_in_force), settings.guidance, attempt


def test_report_gives_turn_bank_time_and_margin(scenario_plan):
    msg, cfg, attempt = scenario_plan
    lines = demo.report(msg, [], cfg, demo.SCENARIO["airspeed"]).splitlines()
    assert lines[0].startswith("plan: OK (") and "source: homotopy optimum" in lines[0]
    assert lines[1] == "  turn                 left, 180 deg (heading 270 -> 090)"
    max_bank = math.degrees(np.max(np.abs(attempt.bank_angle)))
    assert lines[2] == f"  max bank             {max_bank:.1f} deg, left wing down (limit 30 deg)"
    downrange = attempt.downrange
    assert 5000.0 < downrange <= 12.0 * 800.0  # at most the glide ratio times the height above the runway
    assert lines[3] == f"  time to threshold    {downrange / 65.0:.0f} s ({downrange:.0f} m of path at 65 m/s)"
    assert lines[4] == (f"  path margin          {attempt.path_margin:+.0f} m (downrange {downrange:.0f} m - shortest "
                        f"flyable path D {attempt.shortest:.0f} m)")
    assert 0.0 < attempt.path_margin == pytest.approx(downrange - attempt.shortest)
    text = "\n".join(lines)
    assert "1/m^3" not in text and "cost" not in text and "-180" not in text


def test_report_table_is_in_true_headings(scenario_plan):
    msg, cfg, attempt = scenario_plan
    lines = demo.report(msg, [], cfg, 65.0).splitlines()
    start = next(i for i, line in enumerate(lines) if "heading [deg]" in line)
    rows = [line.split() for line in lines[start + 1 :] if re.match(r"^\s+\d", line)]
    assert len(rows) == 9
    headings = [float(row[3]) for row in rows]
    assert headings[0] == 270.0 and headings[-1] == 90.0 and all(0.0 <= h < 360.0 for h in headings)
    assert np.all(np.diff(headings) <= 0.0)  # a left turn: the true heading decreases
    banks = [row[4] for row in rows]
    assert banks[0] == banks[-1] == "0.0"  # wings level at both ends, never "-0.0"
    assert min(map(float, banks)) == pytest.approx(-math.degrees(np.max(np.abs(attempt.bank_angle))), abs=0.05)


def test_degrees_text_drops_the_sign_of_zero():
    assert demo.degrees_text(-1e-9) == "0.0" and demo.degrees_text(-1e-9, ".2f") == "0.00"
    assert demo.degrees_text(math.radians(-0.06)) == "-0.1" and demo.degrees_text(math.radians(-14.6)) == "-14.6"


def test_demo_runs_the_node_and_prints_the_plan(ros_env, tmp_path):
    exe = shutil.which("homotopy_guidance_demo", path=ros_env.get("PATH"))
    assert exe, "homotopy_guidance_demo not on PATH (make setup; source ros2_ws/activate)"
    done = subprocess.run([exe, "--out", str(tmp_path)], env=ros_env, capture_output=True, text=True, timeout=180,
                          check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    out = done.stdout
    assert out.startswith("scenario: engine out 4000 m north of the threshold, 800 m above it, heading 270 ")
    for words in ("plan: OK", "turn                 left, 180 deg", "max bank", "time to threshold",
                  "m of path at 65 m/s", "path margin          +", "bank_command: ", "status OK"):
        assert words in out, out
    downrange = float(re.search(r"\((\d+) m of path at 65 m/s\)", out).group(1))
    assert f"time to threshold    {downrange / 65.0:.0f} s" in out
    assert "1/m^3" not in out and "-180" not in out and "-0.0 " not in out
    assert (tmp_path / "approach.png").stat().st_size > 20_000 and (tmp_path / "node.log").is_file()
