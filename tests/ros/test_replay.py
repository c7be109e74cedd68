"""homotopy_guidance_replay: the recorded fixture flights offline and through the live node, bad bags.

The fixtures (tests/fixtures/bags/<scenario>/, made by scenarios/make_fixtures.py) are replayed
with the parameters they were flown with (the scenario YAML is also a ROS params file). Live
replays run the console script in a child process, which spawns its own DDS-isolated node with
use_sim_time:=true; the plans of the live node must be those of the offline replay: same count,
same statuses, turns and stamps, the same arrays within 1e-9.
"""

import contextlib
import json
import math
import shutil
import sqlite3
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from homotopy_guidance import bags, lockstep, replay
from homotopy_guidance.config import settings_from
from homotopy_guidance.conversions import PATH_ARRAYS
from homotopy_guidance.params import load_params_file, write_params_file
from homotopy_guidance.planner import state_reason
from homotopy_guidance.processes import node_remaps, stop_process_group, unique_namespace
from homotopy_guidance.scenario import load_scenario, scenario_names

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "tests" / "fixtures" / "bags"
SCENARIOS = REPO / "homotopy_guidance" / "homotopy_guidance" / "scenarios"
NAMES = [name for name in scenario_names() if not load_scenario(name).windy]
"""The scenarios with recorded flights: the still-air ones (the wind scenarios show the still-air planner's
gap, and a flight the node plans no differently in a wind is not worth a bag)."""
TOPICS = ("approach_path", "bank_command", "/diagnostics")


def params(name: str) -> str:
    return str(SCENARIOS / f"{name}.yaml")


def offline(capsys, bag, *extra: str) -> tuple[int, str, str]:
    """main() in-process; (exit code, stdout, stderr)."""
    rc = replay.main([str(bag), "--offline", *extra])
    out = capsys.readouterr()
    return rc, out.out, out.err


def approach_paths(bag: Path) -> list:
    return [m for _, m in bags.read_topic(bag, "approach_path")]


# ------------------------------------------------------------------------------ fixtures
def test_every_scenario_has_a_small_fixture_bag():
    assert {"downwind_left", "downwind_right", "straight_in", "tight"} <= set(NAMES)
    for name in NAMES:
        bag = FIXTURES / name
        size = sum(p.stat().st_size for p in bag.iterdir())
        assert 0 < size < 1_000_000, f"{bag}: {size} bytes"
        with bags.StateSource(bag) as source:
            assert source.info.storage == "mcap"
            assert source.topic.msgtype == bags.AIRCRAFT_STATE and len(source) > 300


@pytest.mark.parametrize("name", NAMES)
def test_offline_replay_summary_output_and_report(name, tmp_path, capsys):
    out, png = tmp_path / "out", tmp_path / "report.png"
    rc, stdout, _ = offline(capsys, FIXTURES / name, "--params", params(name), "--json", "--out", str(out),
                            "--report", str(png))
    assert rc == 0
    s = json.loads(stdout)
    assert s["mode"] == "offline" and s["topic"] == "aircraft_state" and s["storage"] == "mcap"
    samples = bags.read_states(FIXTURES / name)
    cfg = settings_from(load_params_file(params(name))).guidance
    assert s["messages"] == len(samples)
    # the guidance's own rules (e.g. the last sample may be "at the threshold", within 1 m)
    assert s["rejected"] == sum(bool(state_reason(x, cfg)) for _, x in samples) <= 1
    assert s["plans"] >= 2 and sum(s["statuses"].values()) == s["plans"] and s["statuses"].get("OK", 0) >= 1
    assert set(s["first_failures"]) == set(s["statuses"]) - {"OK"}
    assert all(f["message"] and samples[0][1].stamp <= f["stamp"] for f in s["first_failures"].values())
    assert 0.0 < s["solve_time_median_s"] <= s["solve_time_max_s"] < 1.0
    assert 0.0 < s["max_abs_bank_rad"] <= 0.5235987755982988 + 1e-12
    assert math.isclose(s["max_abs_bank_deg"], math.degrees(s["max_abs_bank_rad"]))
    counts = {t: len(bags.read_topic(out, t)) for t in TOPICS}
    assert counts == s["output"]["counts"] and counts["approach_path"] == s["plans"]
    assert counts["bank_command"] == s["commands"] > 0 and counts["/diagnostics"] >= s["plans"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_text_summary_and_progress(capsys):
    rc, stdout, stderr = offline(capsys, FIXTURES / "straight_in", "--params", params("straight_in"))
    assert rc == 0
    for word in ("messages read", "plans", "solve time", "median", "max |bank|"):
        assert word in stdout
    lines = stderr.splitlines()
    assert len(lines) == 5 and lines[-1].startswith("replay: ") and lines[-1].endswith("messages (100%)")
    assert lines[0].startswith("replay: compiling/loading the solver"), lines  # up to 20 s on a cold cache
    rc, _, stderr = offline(capsys, FIXTURES / "straight_in", "--params", params("straight_in"), "--quiet")
    assert rc == 0 and stderr == ""


def test_summary_says_why_plans_failed(capsys):
    """Without the flight's params file (default runway and limits) most plans fail: the
    summary gives the first failure of each status, with the planner's reason."""
    rc, stdout, stderr = offline(capsys, FIXTURES / "downwind_right", "--quiet")
    assert rc == 0
    assert stderr.startswith("homotopy_guidance_replay: no --params: default parameters"), stderr
    lines = stdout.splitlines()
    statuses = [w.split()[0] for w in lines[2].split("(", 1)[1].rstrip(")").split(", ")]
    failed = [name for name in statuses if name != "OK"]
    assert lines[2].startswith("  plans") and failed, stdout
    for name in failed:  # one line each, with the planner's reason
        first = [line for line in lines if line.startswith(f"  first {name} at ")]
        assert len(first) == 1 and first[0].split(": ", 1)[1], stdout
    refused = [line for line in lines if line.startswith("  first NOT_CONVERGED")]
    assert len(refused) == 1 and "no verified path within the limits" in refused[0], stdout


@pytest.fixture(scope="module")
def live_runs(ros_env, tmp_path_factory):
    """Every fixture replayed live at once (child processes, each with its own node and DDS domain).

    The lock-step mostly waits for DDS round trips and the node's solves, so running the four side
    by side costs little more than the slowest one.
    """
    exe = shutil.which("homotopy_guidance_replay", path=ros_env.get("PATH"))
    assert exe, "homotopy_guidance_replay not on PATH (make setup; source ros2_ws/activate)"
    root = tmp_path_factory.mktemp("live")
    runs = {}
    for name in NAMES:
        out = root / name
        log = open(root / f"{name}.log", "w+")  # noqa: SIM115 -- closed below
        proc = subprocess.Popen([exe, str(FIXTURES / name), "--params", params(name), "--rate", "0", "--json",
                                 "--quiet", "--out", str(out)], env=ros_env, stdout=subprocess.PIPE, stderr=log,
                                text=True, start_new_session=True)
        runs[name] = (proc, out, log)
    yield runs
    for proc, _, log in runs.values():
        stop_process_group(proc, timeout=10.0)  # SIGINT first: a replay still running stops its node
        log.close()


@pytest.mark.parametrize("name", NAMES)
def test_live_plans_are_the_offline_plans(name, live_runs, tmp_path, capsys):
    off_out = tmp_path / "offline"
    rc, _, _ = offline(capsys, FIXTURES / name, "--params", params(name), "--out", str(off_out))
    assert rc == 0
    proc, live_out, log = live_runs[name]
    stdout, _ = proc.communicate(timeout=300)
    log.seek(0)
    assert proc.returncode == 0, log.read()[-4000:]
    summary = json.loads(stdout)
    assert summary["mode"] == "live"
    live, off = approach_paths(live_out), approach_paths(off_out)
    assert len(live) == len(off) == summary["plans"]
    assert lockstep.plans_equal(live, off, tol=1e-9) == ""
    for a, b in zip(live, off, strict=True):
        for field in PATH_ARRAYS:
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0, atol=1e-9)
    counts = {t: len(bags.read_topic(live_out, t)) for t in TOPICS}
    assert counts["bank_command"] > 0 and counts["/diagnostics"] >= len(live)


# ------------------------------------------------------------------------------ output bag layout
@pytest.mark.parametrize(("storage", "suffix"), [("mcap", ".mcap"), ("sqlite3", ".db3")])
def test_output_bag_has_the_rosbag2_layout(tmp_path, capsys, storage, suffix):
    """--out NAME is a bag directory as ``ros2 bag record -o NAME`` makes it: NAME/NAME_0.<ext> and
    NAME/metadata.yaml, and both metadata copies (the YAML, the one inside the storage) name that file
    (rosbags' own writer would write NAME/NAME.<ext>)."""
    out, name = tmp_path / "run1", f"run1_0{suffix}"
    rc, stdout, _ = offline(capsys, FIXTURES / "tight", "--params", params("tight"), "--storage", storage, "--json",
                            "--out", str(out))
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == ["metadata.yaml", name]
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == storage
    assert meta["relative_file_paths"] == [name] and [f["path"] for f in meta["files"]] == [name]
    if storage == "mcap":
        data = (out / name).read_bytes()
        assert b"relative_file_paths" in data and name.encode() in data and b"run1.mcap" not in data
    else:
        with contextlib.closing(sqlite3.connect(out / name)) as db:
            (inner,) = db.execute("SELECT metadata FROM metadata").fetchone()
        assert f"- {name}" in inner and "run1.db3" not in inner
    s = json.loads(stdout)
    assert s["output"]["path"] == str(out) and s["output"]["storage_file"] == str(out / name)
    counts = {t: len(bags.read_topic(out, t)) for t in TOPICS}
    assert counts == s["output"]["counts"] and counts["approach_path"] == s["plans"] > 0


def test_out_named_like_a_file_is_a_bag_directory_of_that_name(tmp_path, capsys):
    """``--out /tmp/out.mcap`` (what a user may type) is still the bag directory, as with ``ros2 bag record
    -o out.mcap``: out.mcap/out.mcap_0.mcap (it was out.mcap/out.mcap.mcap); the summary says where."""
    out = tmp_path / "out.mcap"
    rc, stdout, _ = offline(capsys, FIXTURES / "tight", "--params", params("tight"), "--quiet", "--out", str(out))
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == ["metadata.yaml", "out.mcap_0.mcap"]
    (line,) = [line for line in stdout.splitlines() if line.startswith("  output bag")]
    assert line.startswith(f"  output bag      {out} (out.mcap_0.mcap, metadata.yaml): approach_path "), line


def test_replay_help_documents_the_output_layout(capsys):
    with pytest.raises(SystemExit) as done:
        replay.parse_args(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert done.value.code == 0
    assert "ros2 bag record -o" in text and "/tmp/run1/run1_0.mcap" in text and "metadata.yaml" in text


# ------------------------------------------------------------------------------ other inputs
def test_sqlite3_bag_is_detected_and_gives_the_same_plans(tmp_path, capsys):
    src = FIXTURES / "tight"
    db = tmp_path / "tight_db3"
    with bags.OutputBag(db, storage="sqlite3") as out:
        out.add_topic("aircraft_state", bags.AIRCRAFT_STATE)
        for t_ns, msg in bags.read_topic(src, "aircraft_state"):
            out.write("aircraft_state", t_ns, msg)
    for bag, target in ((src, tmp_path / "a"), (db, tmp_path / "b")):
        rc, stdout, _ = offline(capsys, bag, "--params", params("tight"), "--json", "--out", str(target))
        assert rc == 0
        assert json.loads(stdout)["storage"] == ("sqlite3" if bag == db else "mcap")
    assert lockstep.plans_equal(approach_paths(tmp_path / "a"), approach_paths(tmp_path / "b")) == ""


def test_bare_storage_file_is_read(tmp_path, capsys):
    mcap = next((FIXTURES / "straight_in").glob("*.mcap"))
    rc, stdout, _ = offline(capsys, mcap, "--params", params("straight_in"), "--json")
    assert rc == 0 and json.loads(stdout)["messages"] > 300


def odometry_bag(src: Path, dst: Path) -> None:
    """The fixture's states as nav_msgs/Odometry (pose yaw = heading, roll = bank, twist = airspeed along body x)."""
    types = bags.typestore().types
    with bags.OutputBag(dst) as out:
        out.add_topic("odom", bags.ODOMETRY)
        for t_ns, m in bags.read_topic(src, "aircraft_state"):
            sr, cr = math.sin(m.bank_angle / 2), math.cos(m.bank_angle / 2)
            sy, cy = math.sin(m.heading / 2), math.cos(m.heading / 2)
            q = types["geometry_msgs/msg/Quaternion"](sr * cy, sr * sy, cr * sy, cr * cy)  # yaw after roll
            pose = types["geometry_msgs/msg/Pose"](m.position, q)
            cov = np.zeros(36)
            lin = types["geometry_msgs/msg/Vector3"](m.airspeed, 0.0, 0.0)
            twist = types["geometry_msgs/msg/Twist"](lin, types["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0))
            msg = types[bags.ODOMETRY](m.header, "base_link", types["geometry_msgs/msg/PoseWithCovariance"](pose, cov),
                                       types["geometry_msgs/msg/TwistWithCovariance"](twist, cov))
            out.write("odom", t_ns, msg)


def test_odometry_bag_replays_like_the_aircraft_states(tmp_path, capsys):
    odom = tmp_path / "odom"
    odometry_bag(FIXTURES / "downwind_left", odom)
    rc, stdout, _ = offline(capsys, odom, "--params", params("downwind_left"), "--json", "--out",
                            str(tmp_path / "o"))
    assert rc == 0
    s = json.loads(stdout)
    assert s["topic"] == "odom" and s["rejected"] <= 1 and s["statuses"].get("OK", 0) >= 1
    rc, stdout, _ = offline(capsys, FIXTURES / "downwind_left", "--params", params("downwind_left"), "--json")
    assert json.loads(stdout)["plans"] == s["plans"]


# ------------------------------------------------------------------------------ bad bags
def expect_error(capsys, bag, words: tuple[str, ...], *extra: str) -> str:
    rc, stdout, stderr = offline(capsys, bag, *extra)
    assert rc == 2, (stdout, stderr)
    assert "homotopy_guidance_replay: error: " in stderr and "Traceback" not in stderr
    for word in words:
        assert word in stderr, stderr
    return stderr


def test_missing_bag(tmp_path, capsys):
    expect_error(capsys, tmp_path / "nope", ("no such bag",))


def test_random_file_is_an_unknown_storage(tmp_path, capsys):
    junk = tmp_path / "flight.mcap"
    junk.write_bytes(np.random.default_rng(1).bytes(4096))
    expect_error(capsys, junk, ("unknown storage",))
    expect_error(capsys, tmp_path, ("unknown storage",))
    (tmp_path / "empty").mkdir()
    expect_error(capsys, tmp_path / "empty", ("not a rosbag2 directory",))


def test_unknown_storage_plugin_in_metadata(tmp_path, capsys):
    bag = tmp_path / "bag"
    shutil.copytree(FIXTURES / "tight", bag)
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("storage_identifier: mcap", "storage_identifier: rosbag_v3"))
    next(bag.glob("*.mcap")).unlink()
    expect_error(capsys, bag, ("unknown storage", "rosbag_v3"))


def test_bag_without_a_usable_topic(tmp_path, capsys):
    bag = tmp_path / "strings"
    types = bags.typestore().types
    with bags.OutputBag(bag) as out:
        out.add_topic("/chatter", "std_msgs/msg/String")
        out.write("/chatter", 1, types["std_msgs/msg/String"]("hello"))
    expect_error(capsys, bag, ("no usable topic", "/chatter [std_msgs/msg/String]"))
    expect_error(capsys, bag, ("cannot use",), "--topic", "/chatter")


def test_truncated_mcap(tmp_path, capsys):
    bag = tmp_path / "cut"
    shutil.copytree(FIXTURES / "downwind_right", bag)
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    expect_error(capsys, bag, ("truncated",))


def test_undecodable_message_keeps_what_was_written(tmp_path, capsys):
    """Garbage in the middle of the state topic: a clear error there, and the output bag opens
    with the plans, commands and diagnostics of every message before it."""
    bag, out = tmp_path / "garbled", tmp_path / "out"
    msgs = bags.read_topic(FIXTURES / "downwind_left", "aircraft_state")
    with bags.OutputBag(bag) as w:
        w.add_topic("aircraft_state", bags.AIRCRAFT_STATE)
        for i, (t_ns, msg) in enumerate(msgs[:600]):
            data = b"\x00\x01\x00\x00\xff" if i == 400 else bags.typestore().serialize_cdr(msg, bags.AIRCRAFT_STATE)
            w.write_raw("aircraft_state", t_ns, data)
    err = expect_error(capsys, bag, ("cannot decode message 401", "aircraft_state", "closed with what was written"),
                       "--params", params("downwind_left"), "--out", str(out))
    assert "approach_path" in err
    counts = {t: len(bags.read_topic(out, t)) for t in TOPICS}
    # a bank_command per state before the garbage (states and commands at 20 Hz)
    assert counts["approach_path"] >= 2 and counts["bank_command"] >= 380 and counts["/diagnostics"] >= 2
    last = bags.read_topic(out, "bank_command")[-1][0]
    assert last <= msgs[400][0]


def test_output_bag_is_never_overwritten(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    expect_error(capsys, FIXTURES / "tight", ("exists already",), "--out", str(out))


def test_invalid_params_file(tmp_path, capsys):
    bad = tmp_path / "p.yaml"
    bad.write_text("homotopy_guidance:\n  ros__parameters:\n    limits:\n      max_bank: 2.0\n")
    expect_error(capsys, FIXTURES / "tight", ("invalid parameters", "max_bank"), "--params", str(bad))


def test_running_node_and_odometry_input(tmp_path, capsys, spawn_ros, ros_env):
    """--no-spawn: a node started here (sim time, the scenario's parameters), fed nav_msgs/Odometry
    on ``odom``; its plans are again those of the offline replay of the same bag."""
    odom, live_out, off_out = tmp_path / "odom", tmp_path / "live", tmp_path / "offline"
    odometry_bag(FIXTURES / "tight", odom)
    node_params = write_params_file(load_params_file(params("tight")), tmp_path / "node.yaml")
    namespace = unique_namespace("test_replay")  # other test runs may share this DDS domain
    node = spawn_ros("homotopy_guidance_node", "--ros-args", "-p", "use_sim_time:=true", "--params-file",
                     str(node_params), *node_remaps(namespace))
    exe = shutil.which("homotopy_guidance_replay", path=ros_env.get("PATH"))
    proc = subprocess.run([exe, str(odom), "--no-spawn", "--namespace", namespace, "--params", params("tight"),
                           "--rate", "0", "--json", "--quiet", "--out", str(live_out)], env=ros_env,
                          capture_output=True, text=True, timeout=300, check=False)
    node.check_alive()
    assert proc.returncode == 0, proc.stderr[-4000:] + node.output()[-3000:]
    assert json.loads(proc.stdout)["topic"] == "odom"
    rc, _, _ = offline(capsys, odom, "--params", params("tight"), "--out", str(off_out))
    assert rc == 0
    live, off = approach_paths(live_out), approach_paths(off_out)
    assert len(live) == len(off) >= 2 and lockstep.plans_equal(live, off, tol=1e-9) == ""


def test_a_node_activated_after_the_first_clock_is_still_replayed(tmp_path, spawn_ros, ros_env, ros_node):
    """The pre-roll race: a node that sees the replay's first /clock while still inactive
    starts its command timer one grid point later (timer reset on activation). The pre-roll
    must step its clock along the grid, not wait at the first point (which once deadlocked
    a loaded CI run for the 30 s timeout)."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from rosgraph_msgs.msg import Clock

    node_params = write_params_file(load_params_file(params("tight")), tmp_path / "node.yaml")
    namespace = unique_namespace("test_replay")
    node = spawn_ros("homotopy_guidance_node", "--ros-args", "-p", "use_sim_time:=true", "-p", "autostart:=false",
                     "--params-file", str(node_params), *node_remaps(namespace))
    change = ros_node.node.create_client(ChangeState, f"{namespace}/homotopy_guidance/change_state")

    def transition(t: int) -> None:
        assert ros_node.call(change, ChangeState.Request(transition=Transition(id=t)), 60.0, [node]).success

    transition(Transition.TRANSITION_CONFIGURE)  # subscribed, timers created but not started
    clocks = ros_node.collect(Clock, f"{namespace}/clock", qos=10)
    exe = shutil.which("homotopy_guidance_replay", path=ros_env.get("PATH"))
    proc = subprocess.Popen([exe, str(FIXTURES / "tight"), "--no-spawn", "--namespace", namespace, "--params",
                             params("tight"), "--rate", "0", "--quiet", "--timeout", "10", "--out",
                             str(tmp_path / "live")], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        ros_node.spin_until(lambda: clocks, 60.0, "the replay's pre-roll /clock", [node])
        ros_node.spin_for(0.5)  # the node has seen that clock too
        transition(Transition.TRANSITION_ACTIVATE)
        out, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    node.check_alive()
    assert proc.returncode == 0, err[-4000:] + node.output()[-3000:]
    assert len(bags.read_topic(tmp_path / "live", "approach_path")) >= 2


def test_a_node_that_plans_differently_is_reported(tmp_path, spawn_ros, ros_env):
    """A running node with another replan period than --params: the lock-step notices (exit 1),
    and the output bag keeps what was recorded."""
    values = {**load_params_file(params("tight")), "replan_period": 2.0}
    node_params = write_params_file(values, tmp_path / "node.yaml")
    namespace = unique_namespace("test_replay")
    spawn_ros("homotopy_guidance_node", "--ros-args", "-p", "use_sim_time:=true", "--params-file",
              str(node_params), *node_remaps(namespace))
    exe = shutil.which("homotopy_guidance_replay", path=ros_env.get("PATH"))
    out = tmp_path / "live"
    proc = subprocess.run([exe, str(FIXTURES / "tight"), "--no-spawn", "--namespace", namespace, "--params",
                           params("tight"), "--rate", "0", "--quiet", "--timeout", "5", "--out", str(out)],
                          env=ros_env, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "live replay failed" in proc.stderr and "mirror" in proc.stderr
    assert len(bags.read_topic(out, "approach_path")) >= 1


# ------------------------------------------------------------------------------ JSBSim flights
JSBSIM_FLIGHTS = sorted(FIXTURES.glob("jsbsim_*/*.json"))
"""Flights recorded by make_fixtures.py --model jsbsim:NAME: bag, params as flown, the flight's result."""


@pytest.mark.parametrize("result", JSBSIM_FLIGHTS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_jsbsim_flight_replays_offline_with_the_params_it_was_flown_with(result, tmp_path, capsys):
    """One state per command tick, glide mode at the model's glide ratio. (That the offline replay makes
    the flight's plans again is tests/jsbsim/test_jsbsim_sim.py's, on a fresh flight: these bags were
    recorded with the planner of their day.)"""
    flight = json.loads(result.read_text())
    assert flight["model"].startswith("jsbsim:") and flight["guidance_set_by_sim"]["downrange.mode"] == "glide"
    assert flight["engine_running"] is False and flight["max_thrust_n"] <= 0.0
    params = load_params_file(result.with_suffix(".yaml"))
    assert params["downrange.mode"] == "glide" and params["glide_ratio"] == flight["guidance_set_by_sim"]["glide_ratio"]
    rc, stdout, _ = offline(capsys, result.with_suffix(""), "--params", str(result.with_suffix(".yaml")), "--json",
                            "--quiet", "--report", str(tmp_path / "r.png"))
    assert rc == 0
    s = json.loads(stdout)
    assert abs(s["messages"] - flight["bank_commands"]) <= 1 and s["rejected"] <= 1
    assert s["plans"] >= 1 and sum(s["statuses"].values()) == s["plans"]


def test_every_scenario_has_a_jsbsim_flight():
    assert {p.stem for p in JSBSIM_FLIGHTS if p.parent.name == "jsbsim_c172p"} == set(NAMES)
