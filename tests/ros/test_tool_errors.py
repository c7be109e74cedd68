"""homotopy_guidance_replay and homotopy_guidance_sim: bad parameters, bad output paths, a missing node.

Every error here is bad input (exit code 2 for both tools) and must be found before any work: the
tools run for real (the replay offline, the sim in this process for errors that must come before
its node starts) and the line each prints when its work begins must be missing. Output that fails
only after the work (the output's directory replaced by a file meanwhile) runs the console scripts
in child processes; so does the missing-node case, so that their DDS isolation does not touch
this process.
"""

import json
import os
import subprocess
from pathlib import Path

import pytest
import yaml
from ros_helpers import resolve_command

from homotopy_guidance import replay, sim
from homotopy_guidance.scenario import SCENARIO_DIR

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "tests" / "fixtures" / "bags"
BAG = FIXTURES / "tight"
TIGHT = SCENARIO_DIR / "tight.yaml"


def params_file(path: Path, **values) -> Path:
    """A ROS 2 params file with dotted names nested as the node reads them."""
    tree: dict = {}
    for name, value in values.items():
        *groups, leaf = name.split("__")
        node = tree
        for group in groups:
            node = node.setdefault(group, {})
        node[leaf] = value
    path.write_text(yaml.safe_dump({"homotopy_guidance": {"ros__parameters": tree}}))
    return path


REPLAY_WORK = "replay: compiling/loading the solver"
"""The replay's first line once its work starts."""
SIM_WORK = "sim: compiling/loading the solver"
"""The sim's first line once its node runs (its mirror of the node's guidance loads the solver)."""


def replay_offline(capsys, *args: str) -> tuple[int, str, str]:
    """The replay of BAG, offline, with progress (its first line shows whether the work started)."""
    rc = replay.main([str(BAG), "--offline", *args])
    out = capsys.readouterr()
    return rc, out.out, out.err


def check_usage_error(rc: int, stderr: str, prog: str, *words: str) -> None:
    """Exit 2, one error line naming ``words``, no traceback, and the work never started."""
    assert rc == 2, stderr
    assert REPLAY_WORK not in stderr and SIM_WORK not in stderr, stderr
    assert f"{prog}: error: " in stderr and "Traceback" not in stderr, stderr
    assert len([line for line in stderr.splitlines() if f"{prog}: error" in line]) == 1, stderr
    for word in words:
        assert word in stderr, stderr


# ------------------------------------------------------------------------------ parameter types
@pytest.mark.parametrize(("name", "value", "words"), [
    ("runway__x", "east", ("runway.x", "'east'", "number")),
    ("command_rate", "fast", ("command_rate", "'fast'", "number")),
    ("solver__nodes", 100.5, ("solver.nodes", "100.5", "integer")),
    ("turn", 3, ("turn", "string")),
    ("runway__course", [1.0, 2.0], ("runway.course", "number")),
])
def test_replay_wrongly_typed_parameter_is_a_usage_error(name, value, words, tmp_path, capsys):
    rc, stdout, stderr = replay_offline(capsys, "--params", str(params_file(tmp_path / "p.yaml", **{name: value})))
    check_usage_error(rc, stderr, "homotopy_guidance_replay", "invalid parameters", *words)
    assert stdout == ""


def test_replay_out_of_range_parameter_is_a_usage_error(tmp_path, capsys):
    """The node's descriptor ranges: the spawned node would refuse the file (and the replay say 'diverged')."""
    rc, _, stderr = replay_offline(capsys, "--params", str(params_file(tmp_path / "p.yaml", solver__nodes=3)))
    check_usage_error(rc, stderr, "homotopy_guidance_replay", "solver.nodes", "range")


def test_replay_int_for_a_double_is_fine_and_foreign_names_are_named(tmp_path, capsys):
    """An unknown name outside the node's prefixes (e.g. another node's in a shared file) is warned about."""
    path = params_file(tmp_path / "p.yaml", runway__x=0, other_node_gain=1.0, use_sim_time=True)
    rc, stdout, stderr = replay_offline(capsys, "--params", str(path), "--json")
    assert rc == 0, stderr
    assert json.loads(stdout)["messages"] > 300
    warnings = [line for line in stderr.splitlines() if "unknown parameter" in line]
    assert len(warnings) == 1 and "other_node_gain" in warnings[0], stderr
    assert "use_sim_time" not in stderr and "runway.x" not in stderr


def test_replay_typo_under_the_nodes_prefixes_is_a_usage_error(tmp_path, capsys):
    """runway.heading (meant: runway.course or runway.heading_deg) would leave the course at 0 without a word."""
    path = params_file(tmp_path / "p.yaml", runway__cource=1.0, runway__heading=1.0)
    rc, _, stderr = replay_offline(capsys, "--params", str(path))
    check_usage_error(rc, stderr, "homotopy_guidance_replay", "unknown parameter", "runway.cource",
                      "did you mean runway.course?", "runway.heading")


def test_sim_scenario_with_a_wrongly_typed_parameter_is_a_usage_error(tmp_path, capsys):
    data = yaml.safe_load(TIGHT.read_text())
    data["homotopy_guidance"]["ros__parameters"]["runway"]["x"] = "east"
    data["homotopy_guidance"]["ros__parameters"]["runway"]["cource"] = 0.0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    rc = sim.main(["--scenario", str(bad)])
    err = capsys.readouterr().err
    check_usage_error(rc, err, "homotopy_guidance_sim", "runway.x", "'east'")
    assert "runway.cource" in err


# ------------------------------------------------------------------------------ output paths
def test_replay_report_under_a_regular_file_fails_before_the_replay(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    rc, stdout, stderr = replay_offline(capsys, "--report", str(tmp_path / "file" / "sub" / "r.png"))
    check_usage_error(rc, stderr, "homotopy_guidance_replay", "--report", "not a directory")
    assert stdout == ""


def test_replay_out_under_a_regular_file_or_existing_fails_before_the_replay(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    rc, _, stderr = replay_offline(capsys, "--out", str(tmp_path / "file" / "out"))
    check_usage_error(rc, stderr, "homotopy_guidance_replay", "--out", "not a directory")
    rc, _, stderr = replay_offline(capsys, "--out", str(tmp_path / "file"))
    check_usage_error(rc, stderr, "homotopy_guidance_replay", "exists already")


def test_replay_report_with_an_unknown_format_fails_before_the_replay(tmp_path, capsys):
    rc, _, stderr = replay_offline(capsys, "--report", str(tmp_path / "r.notaformat"))
    check_usage_error(rc, stderr, "homotopy_guidance_replay", "--report", ".notaformat")


@pytest.mark.parametrize("option", ["--record", "--report"])
def test_sim_output_under_a_regular_file_fails_before_the_flight(option, tmp_path, capsys):
    (tmp_path / "file").write_text("")
    rc = sim.main(["--scenario", "tight", option, str(tmp_path / "file" / "out")])
    check_usage_error(rc, capsys.readouterr().err, "homotopy_guidance_sim", option, "not a directory")


def test_sim_existing_record_fails_before_the_flight(tmp_path, capsys):
    (tmp_path / "flight").mkdir()
    rc = sim.main(["--scenario", "tight", "--record", str(tmp_path / "flight")])
    check_usage_error(rc, capsys.readouterr().err, "homotopy_guidance_sim", "--record", "exists already")


def run_until_work_starts_then_block(cmd: list[str], env: dict, work: str, blocked: Path):
    """Run ``cmd``; once it prints ``work`` (its checks passed), make ``blocked`` a regular file,
    so that the outputs to be written under it fail at the end. Returns (rc, stdout, stderr)."""
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if line.startswith(work):
            blocked.write_text("")
            break
    stdout, rest = proc.communicate(timeout=300)
    return proc.returncode, stdout, "".join(seen) + rest


def test_replay_summary_is_printed_when_the_figure_fails_late(tmp_path, ros_env):
    blocked = tmp_path / "figures"
    png = blocked / "r.png"
    cmd = [*resolve_command("homotopy_guidance_replay", ros_env), str(BAG), "--offline", "--json", "--report", str(png)]
    rc, stdout, stderr = run_until_work_starts_then_block(cmd, ros_env, REPLAY_WORK, blocked)
    assert rc == 2, stderr
    summary = json.loads(stdout)
    assert summary["messages"] > 300 and "report" not in summary
    assert "cannot write" in stderr and str(png) in stderr and "Traceback" not in stderr, stderr


def test_sim_result_is_printed_when_the_report_and_record_fail_late(tmp_path, ros_env):
    blocked = tmp_path / "outputs"
    png, bag = blocked / "r.png", blocked / "bag"
    cmd = [*resolve_command("homotopy_guidance_sim", ros_env), "--scenario", "tight", "--json",
           "--report", str(png), "--record", str(bag)]
    rc, stdout, stderr = run_until_work_starts_then_block(cmd, ros_env, SIM_WORK, blocked)
    assert rc == 2, stderr
    r = json.loads(stdout)
    assert r["scenario"] == "tight" and r["reached"] and "report" not in r and "record" not in r
    errors = [line for line in stderr.splitlines() if line.startswith("homotopy_guidance_sim: error: cannot write")]
    assert len(errors) == 2 and str(png) in stderr and str(bag) in stderr, stderr
    assert "Traceback" not in stderr


# ------------------------------------------------------------------------------ the node executable
def path_without_the_node(env: dict) -> str:
    return os.pathsep.join(d for d in env["PATH"].split(os.pathsep)
                           if d and not (Path(d) / "homotopy_guidance_node").exists())


def test_live_replay_without_the_node_on_path(ros_env, tmp_path):
    """Before, exit 1 (meant for a node that failed or diverged) after the work had begun."""
    argv = [*resolve_command("homotopy_guidance_replay", ros_env), str(BAG), "--out", str(tmp_path / "out")]
    proc = subprocess.run(argv, env={**ros_env, "PATH": path_without_the_node(ros_env)}, capture_output=True, text=True,
                          timeout=60, check=False)
    check_usage_error(proc.returncode, proc.stderr, "homotopy_guidance_replay", "homotopy_guidance_node",
                      "not on PATH")
    assert proc.stdout == "" and not (tmp_path / "out").exists()


def test_sim_without_the_node_on_path(ros_env, tmp_path):
    argv = [*resolve_command("homotopy_guidance_sim", ros_env), "--scenario", "tight", "--record",
            str(tmp_path / "flight")]
    proc = subprocess.run(argv, env={**ros_env, "PATH": path_without_the_node(ros_env)}, capture_output=True, text=True,
                          timeout=60, check=False)
    check_usage_error(proc.returncode, proc.stderr, "homotopy_guidance_sim", "homotopy_guidance_node",
                      "not on PATH")
    assert proc.stdout == "" and not (tmp_path / "flight").exists()
