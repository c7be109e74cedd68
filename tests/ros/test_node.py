"""homotopy_guidance_node in its own process, driven over real DDS from this test process.

One node process (module scope, glide downrange, runway off the origin and turned by
RUNWAY_COURSE) serves the topic, parameter and service tests; the lifecycle and timing tests
start their own, in a namespace. Every bank_command the shared node sends during the module
is checked to be finite and within the limits when the module's fixture tears down, whichever
tests ran and in whatever order (``assert_every_output_was_finite_and_limited``).
"""

from __future__ import annotations

import math
import time
import uuid
from collections.abc import Callable

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
from homotopy_guidance_msgs.srv import PlanApproach
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_helpers import GuidanceProbe, RosProcess, RosTestNode, parameter, seconds

from homotopy_guidance import conversions
from homotopy_guidance.config import settings_from
from homotopy_guidance.frames import RunwayFrame
from homotopy_guidance.qos import qos_profile_latched
from homotopy_guidance.wind import Wind

LATCHED = qos_profile_latched()
RUNWAY_X, RUNWAY_Y, RUNWAY_COURSE, ELEVATION = 1000.0, -500.0, 0.5, 100.0
GLIDE_RATIO = 10.0
MAX_BANK, MAX_ROLL_RATE = math.radians(30.0), math.radians(10.0)
INPUT_TIMEOUT = 1.0
NODE_ARGS = {
    "frame_id": "map", "runway.x": RUNWAY_X, "runway.y": RUNWAY_Y, "runway.course": RUNWAY_COURSE,
    "runway.elevation": ELEVATION, "downrange.mode": "glide", "glide_ratio": GLIDE_RATIO,
    "limits.max_bank": MAX_BANK, "limits.max_roll_rate": MAX_ROLL_RATE, "envelope.radius": 20000.0,
    "input_timeout": INPUT_TIMEOUT, "replan_period": 0.3, "command_rate": 20.0,
    # the energy rules off, so that a height gives the downrange GLIDE_RATIO x height exactly
    # (tests/ros/test_energy.py and the sim tests have them on)
    "runway.arrival_height": 0.0, "glide.reserve": 0.0, "glide.induced_share": 0.0, "final.length": 0.0,
    "final.min_height": 0.0, "limits.planning_margin": 0.0,
    # plans at glide_ratio, not at the estimate from the tests' teleported states (the estimate is still made
    # and shown: test_the_glide_estimate_is_on_diagnostics)
    "glide.estimate_weight": 0.0,
}
STATUSES = (BankCommand.STATUS_OK, BankCommand.STATUS_NOT_CONVERGED, BankCommand.STATUS_INFEASIBLE,
            BankCommand.STATUS_INVALID_INPUT, BankCommand.STATUS_STALE, BankCommand.STATUS_NO_PLAN)
OK, NOT_CONVERGED, INFEASIBLE, INVALID_INPUT, STALE, NO_PLAN = STATUSES


def ros_args(params: dict, *extra: str) -> list[str]:
    """``--ros-args -p name:=value ...`` (floats always with a decimal point)."""
    args = ["--ros-args", *extra]
    for name, value in params.items():
        text = repr(float(value)) if isinstance(value, float) else str(value).lower() if isinstance(value, bool) \
            else str(value)
        args += ["-p", f"{name}:={text}"]
    return args


RUNWAY = RunwayFrame(RUNWAY_X, RUNWAY_Y, RUNWAY_COURSE)


def to_enu(xr: float, yr: float, psi_r: float) -> tuple[float, float, float]:
    """Runway frame (threshold at the origin, landing along +x) -> ENU (x, y, heading; not wrapped)."""
    x, y = RUNWAY.to_enu(xr, yr)
    return float(x), float(y), psi_r + RUNWAY_COURSE


# Scenarios in the runway frame: (x, y, heading, downrange); height = downrange / GLIDE_RATIO.
LEFT_BASE = (0.0, 4000.0, math.pi, 9000.0)  # abeam on the left of the runway, downwind: left turns
RIGHT_BASE = (0.0, -4000.0, math.pi, 9000.0)  # mirrored: right turns
LONG_RIGHT_BASE = (0.0, -4000.0, math.pi, 12000.0)  # long enough for a left turn within the bank limit
TOO_SHORT = (0.0, 4000.0, math.pi, 3000.0)  # downrange below the 4 km distance
# 9 m above D (4726 m at 60 m/s): no room to roll in and out of the turn at 10 deg/s, so no verified path.
NO_ROOM = (0.0, 4000.0, math.pi, 4735.0)


def state_msg(stamp: float, scenario: tuple = LEFT_BASE, **fields: object) -> AircraftState:
    """AircraftState for a runway-frame scenario at time ``stamp``; ``fields`` override (frame_id too)."""
    x, y, heading = to_enu(*scenario[:3])
    msg = AircraftState(heading=heading, airspeed=60.0, bank_angle=0.0)
    msg.position.x, msg.position.y, msg.position.z = x, y, ELEVATION + scenario[3] / GLIDE_RATIO
    msg.header.frame_id = str(fields.pop("frame_id", "map"))
    sec = math.floor(stamp)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, min(round((stamp - sec) * 1e9), 999_999_999)
    for name, value in fields.items():
        target = msg.position if name in ("x", "y", "z") else msg
        setattr(target, name, value)
    return msg


def odom_msg(stamp: float, scenario: tuple, quaternion_scale: float = 1.0,
             quaternion: tuple | None = None, speed: float = 60.0) -> Odometry:
    """Odometry (REP-105: pose in map, twist in base_link) for a scenario."""
    x, y, heading = to_enu(*scenario[:3])
    msg = Odometry(child_frame_id="base_link")
    msg.header = state_msg(stamp, scenario).header
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = x, y, ELEVATION + scenario[3] / GLIDE_RATIO
    w, z = quaternion or (math.cos(heading / 2), math.sin(heading / 2))
    p.orientation.w, p.orientation.z = w * quaternion_scale, z * quaternion_scale
    # Body frame (child_frame_id): forward and sinking; the planner takes the horizontal part.
    msg.twist.twist.linear.x, msg.twist.twist.linear.z = speed * 0.8, -speed * 0.6
    return msg


class Probe(GuidanceProbe):
    """The shared node's probe: its outputs (also nav_msgs/Path and the raw /diagnostics statuses) and inputs."""

    def __init__(self, helper: RosTestNode, process: RosProcess, ns: str = "") -> None:
        super().__init__(helper, process, ns)
        self.nav_paths: list[Path] = helper.collect(Path, f"{ns}/path", LATCHED)
        self.diagnostics: list[DiagnosticStatus] = []

    def on_status(self, status: DiagnosticStatus, stamp: float) -> None:
        self.diagnostics.append(status)

    def call(self, client, request, timeout: float = 10.0, attempts: int = 3) -> object:
        """Call a service of the node. Fast DDS may drop a response when the server has not yet
        matched this client's response reader (the server logs "failed to send response"): the
        request is sent again, so only idempotent requests may use ``attempts`` > 1."""
        self.wait(client.service_is_ready, f"service {client.srv_name}")
        for attempt in range(attempts):
            future = client.call_async(request)
            try:
                return self.wait(future.done, f"a response from {client.srv_name}", timeout) and future.result()
            except AssertionError:
                client.remove_pending_request(future)
                if attempt == attempts - 1:
                    raise
        raise AssertionError("attempts must be >= 1")

    def settle(self, scenario: tuple = LEFT_BASE) -> ApproachPath:
        """Drive a valid scenario until it is planned OK and commanded with status OK."""
        return super().settle(lambda t: state_msg(t, scenario), f"an OK plan of {scenario}", OK)

    def diag_after(self, index: int, predicate: Callable[[dict], bool]) -> dict | None:
        for status in self.diagnostics[index:]:
            values = {kv.key: kv.value for kv in status.values}
            values["level"], values["message"] = status.level, status.message
            if predicate(values):
                return values
        return None


@pytest.fixture(scope="module")
def module_node(ros_env, tmp_path_factory, rclpy_context):
    """The shared guidance node process and a probe attached to it."""
    log = tmp_path_factory.mktemp("guidance") / "homotopy_guidance_node.log"
    process = RosProcess("homotopy_guidance_node", ros_args(NODE_ARGS), ros_env, log)
    node = Node(f"test_node_{uuid.uuid4().hex[:8]}", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    probe = Probe(RosTestNode(node, executor), process)
    probe.wait(lambda: probe.commands, "the first bank_command of the node", timeout=30.0)
    yield probe
    executor.shutdown()
    node.destroy_node()
    assert process.stop() == 0, process.output()
    assert_every_output_was_finite_and_limited(probe)


def assert_every_output_was_finite_and_limited(probe: Probe) -> None:
    """After the module's tests (any of them, in any order): every bank_command and OK approach_path the
    shared node sent was finite and within the limits (each test asserts the statuses it is about)."""
    assert probe.commands
    for c in probe.commands:
        assert math.isfinite(c.bank_angle) and math.isfinite(c.bank_rate) and math.isfinite(c.remaining_downrange)
        assert abs(c.bank_angle) <= MAX_BANK + 1e-12 and abs(c.bank_rate) <= MAX_ROLL_RATE + 1e-12
        assert c.status in STATUSES
    for p in probe.paths:
        if p.status == OK:
            assert np.all(np.isfinite(p.x)) and np.all(np.isfinite(p.bank_angle))
            assert np.max(np.abs(p.bank_angle)) <= MAX_BANK


def assert_ends_at_threshold(path: ApproachPath) -> None:
    assert len(path.x) == len(path.y) == len(path.heading) == len(path.arc_length) > 10
    assert math.hypot(path.x[-1] - RUNWAY_X, path.y[-1] - RUNWAY_Y) < 1.0
    assert abs(math.remainder(path.heading[-1] - RUNWAY_COURSE, 2 * math.pi)) < 1e-3
    assert path.arc_length[-1] == pytest.approx(path.downrange, rel=1e-9)


def test_plan_ends_at_threshold_along_the_course(module_node):
    probe = module_node
    plan = probe.settle(LEFT_BASE)
    assert plan.status == OK and plan.message == "ok"
    assert plan.header.frame_id == "map"
    assert plan.downrange == pytest.approx(LEFT_BASE[3])
    assert_ends_at_threshold(plan)
    x0, y0, heading0 = to_enu(*LEFT_BASE[:3])
    assert (plan.x[0], plan.y[0]) == (pytest.approx(x0, abs=1e-6), pytest.approx(y0, abs=1e-6))
    assert abs(math.remainder(plan.heading[0] - heading0, 2 * math.pi)) < 1e-9
    assert max(abs(b) for b in plan.bank_angle) <= MAX_BANK
    assert 0.0 < plan.solve_time < 0.5 and plan.linear_solves > 0 and plan.residual_norm < 1e-6
    nav = probe.wait(lambda: probe.nav_paths and len(probe.nav_paths[-1].poses) == len(plan.x) and
                     probe.nav_paths[-1].poses[-1].pose.position.x == plan.x[-1] and probe.nav_paths[-1],
                     "the nav_msgs/Path of the plan")
    assert nav.header.frame_id == "map"
    q = nav.poses[-1].pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(plan.heading[-1], abs=1e-9)
    # The planned height: the state's height at the start, the threshold's at the end (no arrival height here).
    start_height = ELEVATION + LEFT_BASE[3] / GLIDE_RATIO
    assert nav.poses[0].pose.position.z == pytest.approx(start_height) == plan.height[0]
    assert nav.poses[-1].pose.position.z == pytest.approx(ELEVATION, abs=0.5) == pytest.approx(plan.height[-1])
    assert plan.height_margin == pytest.approx(0.0, abs=0.5) and list(plan.air_x) == list(plan.x)


@pytest.mark.parametrize("scenario, turn, bank_sign", [(LEFT_BASE, 1, -1.0), (RIGHT_BASE, -1, 1.0)],
                         ids=["left-hand", "right-hand"])
def test_turn_direction_sets_the_signs_of_curvature_and_bank(module_node, scenario, turn, bank_sign):
    probe = module_node
    plan = probe.settle(scenario)
    assert plan.turn_direction == turn
    assert_ends_at_threshold(plan)
    curvature, bank = np.array(plan.curvature), np.array(plan.bank_angle)
    peak = int(np.argmax(np.abs(curvature)))
    assert np.sign(curvature[peak]) == turn  # left = counter-clockwise = positive curvature
    assert np.sign(bank[peak]) == bank_sign  # REP-103 roll: right wing down positive
    assert np.all(curvature * turn >= -1e-12) and np.all(bank * bank_sign >= -1e-12)
    # Fly along: commands from a state a third of the way down the path bank the same way.
    i = len(plan.x) // 3
    third = (plan.x[i], plan.y[i], plan.heading[i])

    def along(t: float) -> AircraftState:  # banked as the plan there (the command rolls at the roll-rate limit)
        msg = state_msg(t, scenario, heading=third[2])
        msg.position.x, msg.position.y, msg.bank_angle = third[0], third[1], plan.bank_angle[i]
        return msg

    n = len(probe.commands)
    cmd = probe.drive(along, lambda: next((c for c in probe.commands[n:] if c.status == OK and
                                           abs(c.bank_angle) > math.radians(2)), None), "a banked command")
    assert np.sign(cmd.bank_angle) == bank_sign
    assert abs(cmd.bank_angle) <= MAX_BANK
    assert 0.0 < cmd.remaining_downrange <= plan.downrange  # this plan, or the replan from the third (same height)


def test_odometry_drives_the_planner(module_node):
    probe = module_node
    t0 = probe.now()
    # A non-unit quaternion (x3) must be normalised; the twist is rotated into ENU.
    plan = probe.drive(lambda t: odom_msg(t, RIGHT_BASE, quaternion_scale=3.0),
                       lambda: probe.plan_after(t0, OK), "a plan from odometry")
    assert plan.turn_direction == -1
    assert_ends_at_threshold(plan)
    x0, y0, heading0 = to_enu(*RIGHT_BASE[:3])
    assert (plan.x[0], plan.y[0]) == (pytest.approx(x0, abs=1e-6), pytest.approx(y0, abs=1e-6))
    assert abs(math.remainder(plan.heading[0] - heading0, 2 * math.pi)) < 1e-9


BAD_INPUTS = {
    "nan position": (lambda t: state_msg(t, x=math.nan), "non-finite"),
    "inf airspeed": (lambda t: state_msg(t, airspeed=math.inf), "non-finite"),
    "nan heading": (lambda t: state_msg(t, heading=math.nan), "non-finite"),
    "-inf bank": (lambda t: state_msg(t, bank_angle=-math.inf), "non-finite"),
    "zero airspeed": (lambda t: state_msg(t, airspeed=0.0), "not positive"),
    "negative airspeed": (lambda t: state_msg(t, airspeed=-5.0), "not positive"),
    "unknown frame_id": (lambda t: state_msg(t, frame_id="odom_ned"), "unknown frame_id"),
    "empty frame_id": (lambda t: state_msg(t, frame_id=""), "unknown frame_id"),
    "stamp backwards": (lambda t: state_msg(t - 30.0), "went backwards"),
    "stamp in the future": (lambda t: state_msg(t + 3600.0), "in the future"),
    "beyond the envelope": (lambda t: state_msg(t, x=RUNWAY_X + 25000.0), "beyond the envelope"),
    "odom zero quaternion": (lambda t: odom_msg(t, LEFT_BASE, quaternion=(0.0, 0.0)), "zero orientation"),
    "odom nan quaternion": (lambda t: odom_msg(t, LEFT_BASE, quaternion=(math.nan, 1.0)), "non-finite orientation"),
    "odom zero twist": (lambda t: odom_msg(t, LEFT_BASE, speed=0.0), "not positive"),
}


@pytest.mark.parametrize("kind", list(BAD_INPUTS))
def test_bad_input_is_rejected_with_a_reason(module_node, kind):
    probe = module_node
    make, reason = BAD_INPUTS[kind]
    probe.settle(LEFT_BASE)
    rejections = int(probe.diag_after(len(probe.diagnostics) - 1, lambda v: True)["rejections"])
    n_diag, n_cmd, n_paths = len(probe.diagnostics), len(probe.commands), len(probe.paths)
    bad_stamps = set()

    def make_and_note(t: float):
        msg = make(t)
        bad_stamps.add(seconds(msg.header.stamp))
        return msg

    diag = probe.drive(make_and_note, lambda: probe.diag_after(n_diag, lambda v: v["level"] == DiagnosticStatus.WARN
                                                                and v["message"].startswith("INVALID_INPUT")),
                       "a WARN diagnostic of the rejection")
    assert reason in diag["last rejection"] and reason in diag["message"]
    assert int(diag["rejections"]) > rejections
    cmd = probe.wait(lambda: probe.command_after(n_cmd, INVALID_INPUT), "an INVALID_INPUT bank_command")
    assert math.isfinite(cmd.bank_angle) and abs(cmd.bank_angle) <= MAX_BANK
    # Rejected input is never planned from: no approach_path carries a rejected sample's stamp.
    assert bad_stamps and not bad_stamps & {seconds(p.header.stamp) for p in probe.paths[n_paths:]}
    probe.process.check_alive()
    probe.settle(LEFT_BASE)  # and a valid state afterwards is planned again


def test_a_planning_failure_keeps_the_plan_in_force(module_node):
    """NO_ROOM: a verified path exists for no turn; the plan in force stays, the commands say why."""
    probe = module_node
    in_force = probe.settle(LEFT_BASE)
    t0, n_cmd, n_diag = probe.now(), len(probe.commands), len(probe.diagnostics)
    failed = probe.drive(lambda t: state_msg(t, NO_ROOM), lambda: probe.plan_after(t0, NOT_CONVERGED),
                         "a NOT_CONVERGED approach_path")
    reason = "no verified path within the limits"
    assert reason in failed.message
    assert (failed.x, failed.y, failed.bank_angle) == (in_force.x, in_force.y, in_force.bank_angle)
    assert failed.downrange == in_force.downrange and failed.turn_direction == in_force.turn_direction
    assert all(p.status == NOT_CONVERGED for p in probe.paths if seconds(p.header.stamp) >= t0 - 1e-6)
    cmd = probe.wait(lambda: probe.command_after(n_cmd, NOT_CONVERGED), "a bank_command with the failure status")
    assert math.isfinite(cmd.bank_angle) and abs(cmd.bank_angle) <= MAX_BANK
    probe.wait(lambda: probe.diag_after(n_diag, lambda v: v["solver status"] == "NOT_CONVERGED" and reason in
                                        v["solver message"]), "the failure on /diagnostics")
    probe.process.check_alive()


def test_short_of_energy_flies_the_best_effort_path(module_node):
    """TOO_SHORT (3 km of glide, D = 4726 m): INFEASIBLE "short by" from the first plan on, with the
    shortest flyable path toward the threshold in force; the bank commands follow it (INFEASIBLE)."""
    probe = module_node
    probe.settle(LEFT_BASE)
    t0, n_cmd, n_diag = probe.now(), len(probe.commands), len(probe.diagnostics)
    short = probe.drive(lambda t: state_msg(t, TOO_SHORT), lambda: probe.plan_after(t0, INFEASIBLE),
                        "an INFEASIBLE approach_path")
    assert short.message.startswith("short by ") and "m of height" in short.message
    # the shortest flyable path (clothoid turns: a few % longer than D), toward the runway
    assert 4726.0 <= short.downrange <= 1.05 * 4726.0
    assert short.height_margin == pytest.approx(-(short.downrange - TOO_SHORT[3]) / GLIDE_RATIO, abs=1.0)
    assert f"short by {-short.height_margin:.0f} m" in short.message
    x0, y0, _ = to_enu(*TOO_SHORT[:3])
    assert (short.x[0], short.y[0]) == (pytest.approx(x0, abs=1e-6), pytest.approx(y0, abs=1e-6))
    assert math.hypot(short.x[-1] - RUNWAY_X, short.y[-1] - RUNWAY_Y) < 1.0
    assert max(abs(b) for b in short.bank_angle) <= MAX_BANK
    cmd = probe.wait(lambda: probe.command_after(n_cmd, INFEASIBLE), "a bank_command following it")
    assert abs(cmd.bank_angle) <= MAX_BANK and cmd.height_margin == pytest.approx(short.height_margin, abs=1.0)
    assert cmd.remaining_downrange == pytest.approx(short.downrange, abs=100.0)
    probe.wait(lambda: probe.diag_after(n_diag, lambda v: v["solver status"] == "INFEASIBLE" and
                                        float(v["height margin [m]"]) < 0.0), "the height margin on /diagnostics")
    probe.process.check_alive()


def test_the_glide_estimate_is_on_diagnostics(module_node):
    """A glide at 8 (the parameter says 10), flown away from the runway: /diagnostics shows the estimate."""
    probe = module_node
    probe.settle(LEFT_BASE)
    t0, n_diag, speed = probe.now(), len(probe.diagnostics), 60.0
    x0, y0, heading = to_enu(*LEFT_BASE[:3])
    z0 = ELEVATION + LEFT_BASE[3] / GLIDE_RATIO

    def gliding(t: float) -> AircraftState:
        msg = state_msg(t, LEFT_BASE)
        run = speed * (t - t0) / math.sqrt(1.0 + 1.0 / 64.0)
        msg.position.x, msg.position.y = x0 + run * math.cos(heading), y0 + run * math.sin(heading)
        msg.position.z = z0 - run / 8.0
        return msg

    values = probe.drive(gliding, lambda: probe.diag_after(n_diag, lambda v: v["glide estimate ready"] == "true"
                                                           and abs(float(v["glide estimate"]) - 8.0) < 0.4),
                         "a glide estimate near 8 on /diagnostics", timeout=40.0)
    assert float(values["glide ratio planned with"]) == GLIDE_RATIO  # glide.estimate_weight 0
    assert 0.0 <= float(values["glide estimate 1-sigma"]) < 2.0


def test_stale_input_levels_the_wings_and_recovers(module_node):
    probe = module_node
    probe.settle(LEFT_BASE)
    stopped, n_cmd, n_diag = time.monotonic(), len(probe.commands), len(probe.diagnostics)
    cmd = probe.wait(lambda: probe.command_after(n_cmd, STALE), "a STALE bank_command", timeout=2 * INPUT_TIMEOUT + 1)
    assert time.monotonic() - stopped < 2 * INPUT_TIMEOUT
    assert (cmd.bank_angle, cmd.bank_rate) == (0.0, 0.0)
    after = len(probe.commands)
    probe.wait(lambda: len(probe.commands) > after + 3, "more commands")
    assert all(c.status == STALE and c.bank_angle == 0.0 for c in probe.commands[after:])
    probe.wait(lambda: probe.diag_after(n_diag, lambda v: v["level"] == DiagnosticStatus.STALE and
                                        float(v["input age [s]"]) > INPUT_TIMEOUT), "STALE on /diagnostics")
    probe.settle(LEFT_BASE)


def test_late_subscriber_gets_the_latched_plan(module_node):
    probe = module_node
    plan = probe.settle(RIGHT_BASE)
    probe.wait(lambda: probe.nav_paths and probe.nav_paths[-1].poses[0].pose.position.x == plan.x[0],
               "the nav path of the plan")
    late = probe.helper.collect(ApproachPath, "/approach_path", LATCHED)
    late_nav = probe.helper.collect(Path, "/path", LATCHED)
    probe.wait(lambda: late and late_nav, "the latched approach_path and path")
    assert late[-1] == probe.paths[-1]
    assert late[-1].x == plan.x and late[-1].turn_direction == -1
    assert late_nav[-1].poses[-1].pose.position.x == plan.x[-1]


def latched_now(probe: Probe) -> ApproachPath:
    """What a new subscriber to approach_path receives now."""
    got = probe.helper.collect(ApproachPath, "/approach_path", LATCHED)
    return probe.wait(lambda: got and got[-1], "the latched approach_path")


def test_plan_approach_service_leaves_the_plan_in_force(module_node):
    probe = module_node
    in_force = probe.settle(LEFT_BASE)
    client = probe.helper.node.create_client(PlanApproach, "/plan_approach")
    n_paths = len(probe.paths)
    request = PlanApproach.Request(state=state_msg(probe.now(), RIGHT_BASE), downrange=12000.0,
                                   turn=PlanApproach.Request.TURN_LEFT)
    response = probe.call(client, request)
    path = response.path
    assert path.status == OK, path.message
    assert path.turn_direction == 1 and path.downrange == pytest.approx(12000.0)
    assert_ends_at_threshold(path)
    assert path.header == request.state.header
    auto = probe.call(client, PlanApproach.Request(state=state_msg(probe.now(), RIGHT_BASE))).path
    assert auto.status == OK and auto.turn_direction == -1 and auto.downrange == pytest.approx(RIGHT_BASE[3])
    bad = probe.call(client, PlanApproach.Request(state=state_msg(probe.now(), RIGHT_BASE), turn=7)).path
    assert bad.status == INVALID_INPUT and "turn" in bad.message
    short = probe.call(client, PlanApproach.Request(state=state_msg(probe.now(), TOO_SHORT))).path
    assert short.status == INFEASIBLE and short.message.startswith("short by ") and len(short.x) > 0
    windy = probe.call(client, PlanApproach.Request(state=state_msg(probe.now(), RIGHT_BASE), downrange=12000.0,
                                                    use_wind=True, wind=conversions.wind_vector(Wind(0.0, 10.0)))).path
    assert windy.status == OK, windy.message
    assert (windy.wind.x, windy.wind.y) == (0.0, 10.0) and (path.wind.x, path.wind.y) == (0.0, 0.0)  # not the node's
    assert_ends_at_threshold(windy)
    assert max(abs(a - b) for a, b in zip(windy.air_y, windy.y, strict=True)) > 100.0  # drifted 10 m/s north
    bad_wind = PlanApproach.Request(state=state_msg(probe.now(), RIGHT_BASE), use_wind=True,
                                    wind=conversions.wind_vector(Wind(math.nan, 0.0)))
    bad_wind = probe.call(client, bad_wind).path
    assert bad_wind.status == INVALID_INPUT and "non-finite wind" in bad_wind.message
    served = {seconds(p.header.stamp) for p in (path, auto, bad, short, windy, bad_wind)}
    # The service published nothing (the topic may carry a periodic replan of the last state meanwhile).
    assert not served & {seconds(p.header.stamp) for p in probe.paths[n_paths:]}
    latched = latched_now(probe)
    assert latched.x == in_force.x and latched.turn_direction == in_force.turn_direction == 1


def get_parameters(probe: Probe, names: list[str]) -> list[object]:
    """The node's values of ``names`` (Python values, by each one's type)."""
    fields = {ParameterType.PARAMETER_BOOL: "bool_value", ParameterType.PARAMETER_INTEGER: "integer_value",
              ParameterType.PARAMETER_DOUBLE: "double_value", ParameterType.PARAMETER_STRING: "string_value"}
    return [getattr(v, fields[v.type]) for v in probe.get_parameters(names)]


REJECTED_SETS = {
    "out of range": ([("limits.max_bank", 2.0)], "out of range"),
    "out of range (int)": ([("solver.steps", 0)], "out of range"),
    "nan": ([("runway.x", math.nan)], "out of range"),
    "wrong type (string for double)": ([("runway.x", "far")], "Wrong parameter type"),
    "wrong type (double for integer)": ([("solver.steps", 2.5)], "Wrong parameter type"),
    "unknown turn": ([("turn", "sideways")], "turn = 'sideways' is not one of"),
    "unknown downrange mode": ([("downrange.mode", "ballistic")], "downrange.mode = 'ballistic' is not one of"),
    "empty frame": ([("frame_id", "")], "frame_id"),
    "inconsistent timeout and rate": ([("input_timeout", 0.05)], "two command periods"),
    "configure-time only while active": ([("solver.nodes", 200)], "only be changed while unconfigured"),
    "atomic: one bad value spoils the set": ([("turn", "right"), ("limits.max_bank", 5.0)], "out of range"),
}


@pytest.mark.parametrize("kind", list(REJECTED_SETS))
def test_invalid_parameter_set_is_rejected_and_changes_nothing(module_node, kind):
    probe = module_node
    changes, reason = REJECTED_SETS[kind]
    names = [p.name for p in (parameter(n, v) for n, v in changes)] + ["turn", "limits.max_bank"]
    before = get_parameters(probe, names)
    in_force = probe.settle(LEFT_BASE)
    probe.wait(lambda: latched_now(probe).header == in_force.header, "the plan in force latched")
    client = probe.helper.node.create_client(SetParametersAtomically, f"{probe.node_name}/set_parameters_atomically")
    request = SetParametersAtomically.Request(parameters=[parameter(n, v) for n, v in changes])
    result = probe.call(client, request).result
    assert not result.successful
    assert reason in result.reason
    assert get_parameters(probe, names) == before
    latched = latched_now(probe)
    assert latched.header == in_force.header and latched.x == in_force.x
    probe.settle(LEFT_BASE)


def test_valid_parameter_set_takes_effect(module_node):
    probe = module_node
    client = probe.helper.node.create_client(SetParameters, f"{probe.node_name}/set_parameters")
    try:
        result = probe.call(client, SetParameters.Request(parameters=[parameter("turn", "left")])).results[0]
        assert result.successful, result.reason
        t0 = probe.now()
        plan = probe.drive(lambda t: state_msg(t, LONG_RIGHT_BASE), lambda: probe.plan_after(t0, OK),
                           "a forced left-hand plan")
        assert plan.turn_direction == 1  # right would be natural (and cheaper) here
    finally:
        probe.call(client, SetParameters.Request(parameters=[parameter("turn", "auto")]))
    assert probe.settle(LONG_RIGHT_BASE).turn_direction == -1


class Lifecycle:
    """Clients of a node's ~/change_state and ~/get_state."""

    def __init__(self, probe: Probe) -> None:
        node = probe.helper.node
        self.probe = probe
        self.change = node.create_client(ChangeState, f"{probe.node_name}/change_state")
        self.get = node.create_client(GetState, f"{probe.node_name}/get_state")

    GOALS = {Transition.TRANSITION_CONFIGURE: "inactive", Transition.TRANSITION_ACTIVATE: "active",
             Transition.TRANSITION_DEACTIVATE: "inactive", Transition.TRANSITION_CLEANUP: "unconfigured",
             Transition.TRANSITION_ACTIVE_SHUTDOWN: "finalized"}

    def state(self) -> str:
        return self.probe.call(self.get, GetState.Request()).current_state.label

    def trigger(self, transition: int) -> bool:
        """Request a transition; whether it succeeded (from the state, should the response be lost)."""
        request = ChangeState.Request(transition=Transition(id=transition))
        try:
            return self.probe.call(self.change, request, timeout=30.0, attempts=1).success
        except AssertionError:
            self.probe.process.check_alive()
            return self.state() == self.GOALS[transition]


def publish_for(probe: Probe, seconds_: float) -> None:
    """Publish valid states for a while (to show that nothing comes of them)."""
    end = time.monotonic() + seconds_
    probe.drive(lambda t: state_msg(t, LEFT_BASE), lambda: time.monotonic() > end, "the end of the window")


def outputs(probe: Probe) -> tuple[int, int, int, int]:
    return len(probe.paths), len(probe.nav_paths), len(probe.commands), len(probe.diagnostics)


def test_runway_by_latitude_and_longitude(spawn_ros, ros_node):
    """The threshold as WGS-84 latitude/longitude and a true heading, in frame_id's tangent plane."""
    geodetic = {"runway.latitude": 47.46, "runway.longitude": 8.55, "runway.heading_deg": 280.0,
                "frame_origin.latitude": 47.45, "frame_origin.longitude": 8.50}
    local = ("runway.x", "runway.y", "runway.course")
    params = {**{k: v for k, v in NODE_ARGS.items() if k not in local}, **geodetic}
    runway = settings_from(params).guidance.threshold
    process = spawn_ros("homotopy_guidance_node", *ros_args(params, "-r", "__ns:=/geo"))
    probe = Probe(ros_node, process, ns="/geo")
    x, y = runway.to_enu(0.0, 4000.0)
    heading = float(runway.heading_to_enu(math.pi))
    t0 = probe.now()
    plan = probe.drive(lambda t: state_msg(t, LEFT_BASE, x=float(x), y=float(y), heading=heading),
                       lambda: probe.plan_after(t0, OK), "an OK plan to the geodetic runway")
    assert math.hypot(plan.x[-1] - runway.x, plan.y[-1] - runway.y) < 1.0
    assert abs(math.remainder(plan.heading[-1] - runway.course, 2 * math.pi)) < 1e-3
    assert 3700.0 < runway.x < 3800.0 and 1100.0 < runway.y < 1120.0  # 3.8 km east, 1.1 km north of the origin


def publisher_count(probe: Probe, topic: str) -> int:
    return probe.helper.node.count_publishers(f"{probe.ns}/{topic}")


def test_lifecycle_transitions_through_the_services(spawn_ros, ros_node):
    params = {**NODE_ARGS, "autostart": False, "turn": "sideways"}  # inconsistent: configure must fail
    process = spawn_ros("homotopy_guidance_node", *ros_args(params, "-r", "__ns:=/lc"))
    probe = Probe(ros_node, process, ns="/lc")
    lc = Lifecycle(probe)
    assert lc.state() == "unconfigured"
    assert not lc.trigger(Transition.TRANSITION_CONFIGURE)
    assert lc.state() == "unconfigured"
    assert "configure failed: turn = 'sideways' is not one of auto, left, right" in process.output()
    assert publisher_count(probe, "bank_command") == 0
    client = probe.helper.node.create_client(SetParameters, f"{probe.node_name}/set_parameters")
    result = probe.call(client, SetParameters.Request(parameters=[parameter("turn", "auto")])).results[0]
    assert result.successful, result.reason
    assert lc.trigger(Transition.TRANSITION_CONFIGURE)
    assert lc.state() == "inactive"
    probe.wait(lambda: publisher_count(probe, "bank_command") and publisher_count(probe, "approach_path"),
               "the publishers of the configured node")
    publish_for(probe, 1.0)
    assert outputs(probe) == (0, 0, 0, 0)  # inactive: nothing published

    assert lc.trigger(Transition.TRANSITION_ACTIVATE)
    assert lc.state() == "active"
    plan = probe.settle(LEFT_BASE)
    assert_ends_at_threshold(plan)

    assert lc.trigger(Transition.TRANSITION_DEACTIVATE)
    assert lc.state() == "inactive"
    publish_for(probe, 0.3)  # messages sent before the transition may still be in flight
    before = outputs(probe)
    publish_for(probe, 1.0)
    assert outputs(probe) == before

    assert lc.trigger(Transition.TRANSITION_ACTIVATE)
    probe.settle(LEFT_BASE)  # planning resumes
    assert lc.trigger(Transition.TRANSITION_DEACTIVATE)
    assert lc.trigger(Transition.TRANSITION_CLEANUP)
    assert lc.state() == "unconfigured"
    probe.wait(lambda: publisher_count(probe, "bank_command") == 0, "the publishers destroyed by cleanup")

    # A configure-time parameter can be changed while unconfigured, and the next configure uses it.
    result = probe.call(client, SetParameters.Request(parameters=[parameter("solver.nodes", 60)])).results[0]
    assert result.successful, result.reason
    assert lc.trigger(Transition.TRANSITION_CONFIGURE) and lc.trigger(Transition.TRANSITION_ACTIVATE)
    plan = probe.settle(RIGHT_BASE)
    assert len(plan.x) == 61 and plan.turn_direction == -1
    assert_ends_at_threshold(plan)

    assert lc.trigger(Transition.TRANSITION_ACTIVE_SHUTDOWN)
    assert lc.state() == "finalized"
    process.check_alive()


def test_command_timer_keeps_its_rate_while_planning(spawn_ros, ros_node):
    """Plans at N = 800 back to back (states at 100 Hz, replan_period 0.01 s): bank_command
    still every 20 ms. (20 RK4 steps, the paper's, keep the planner busy: at the default 10 it idled
    below the 20 % the test needs to mean anything.)"""
    rate = 50.0
    params = {**NODE_ARGS, "solver.nodes": 800, "solver.steps": 20, "command_rate": rate, "replan_period": 0.01}
    process = spawn_ros("homotopy_guidance_node", *ros_args(params, "-r", "__ns:=/timing"))
    probe = Probe(ros_node, process, ns="/timing")
    probe.wait(lambda: probe.commands, "the first bank_command", timeout=30.0)
    probe.settle(LEFT_BASE)
    t0, n_cmd = probe.now(), len(probe.commands)
    end = time.monotonic() + 3.0
    scenarios = [LEFT_BASE, RIGHT_BASE]
    probe.drive(lambda t: state_msg(t, scenarios[int(t * 20) % 2]), lambda: time.monotonic() > end,
                "the end of the planning window", period=0.01)
    stamps = [seconds(c.header.stamp) for c in probe.commands[n_cmd:]]
    plans = [p for p in probe.paths if seconds(p.header.stamp) >= t0]
    window = stamps[-1] - stamps[0]
    busy = sum(p.solve_time for p in plans) / window
    gaps = np.diff(stamps)
    stats = f"{len(plans)} plans, busy {busy:.0%}, gaps p50/p95/max {np.percentile(gaps, [50, 95, 100])} s"
    print(f"\n{stats}")  # pytest -s shows it
    # The planner really was busy: solves alone took 31-33 % of the window (measured), the
    # conversion of each 801-pose plan to messages comes on top. (At N = 1600 that conversion,
    # which holds the GIL, pushed the p95 gap past 2.5 periods in a loaded CI run.)
    assert len(plans) >= 20 and busy > 0.2, stats
    # A timer blocked by the solves would lose a large part of its periods (rcl skips missed
    # periods, so the count shows it) and have gaps of a solve time. Bounds leave room for a
    # loaded 2-core machine (measured: 90-100 % of the periods, p95 gap 25-41 ms, the most on a loaded CI run); max
    # gaps depend on the load and are not asserted.
    assert len(stamps) >= 0.8 * rate * window, stats
    assert np.percentile(gaps, 50) == pytest.approx(1.0 / rate, rel=0.1), stats
    assert np.percentile(gaps, 95) < 2.5 / rate, stats
