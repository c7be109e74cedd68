"""homotopy_guidance_msgs over real DDS, between this process and a peer process.

Every message type is published here, echoed by tests/ros/peers/interface_echo.py in
a child process and received back; PlanApproach is called across the same boundary.
Field values (scalars, strings, arrays, nested headers) must survive the round trip.
"""

import math
from pathlib import Path

import pytest
from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
from homotopy_guidance_msgs.srv import PlanApproach

from homotopy_guidance.planner import Status

PEER = Path(__file__).parent / "peers" / "interface_echo.py"


def header(frame="map_enu", sec=1_700_000_000, nanosec=123_456_789):
    from std_msgs.msg import Header

    h = Header(frame_id=frame)
    h.stamp.sec, h.stamp.nanosec = sec, nanosec
    return h


def aircraft_state() -> AircraftState:
    msg = AircraftState(header=header(), heading=3 * math.pi / 4, airspeed=62.5,
                        bank_angle=-0.35)
    msg.position.x, msg.position.y, msg.position.z = -1000.0, -500.0, 1219.2
    return msg


def approach_path() -> ApproachPath:
    n = 5
    return ApproachPath(
        header=header(), status=ApproachPath.STATUS_NOT_CONVERGED,
        message="max iterations (50) reached", downrange=2000.0, cost=1.25e-9,
        residual_norm=3.5e-7, linear_solves=2**32 - 1, solve_time=0.0123,
        turn_direction=ApproachPath.TURN_RIGHT,
        arc_length=[500.0 * i for i in range(n)], x=[-1000.0 + i for i in range(n)],
        y=[-500.0 - 2.5 * i for i in range(n)], heading=[math.pi - 0.1 * i for i in range(n)],
        curvature=[-1e-3 * i for i in range(n)], curvature_rate=[-1e-6] * n,
        bank_angle=[math.atan(1e-3 * i * 62.5**2 / 9.80665) for i in range(n)])


def bank_command() -> BankCommand:
    return BankCommand(header=header(), bank_angle=-0.4, bank_rate=0.05,
                       remaining_downrange=1234.5, status=BankCommand.STATUS_STALE)


def fields(msg) -> dict:
    """A message as plain Python values (arrays as lists, nested messages as dicts)."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            value = fields(value)
        elif not isinstance(value, (str, bytes, int, float)):
            value = list(value)
        out[name] = value
    return out


def status_constants(msg_type) -> dict[str, int]:
    """The STATUS_* constants of a message class, by name without the prefix."""
    return {name.removeprefix("STATUS_"): getattr(msg_type, name) for name in dir(msg_type)
            if name.startswith("STATUS_")}


def test_status_constants_of_both_messages_and_the_planner_agree():
    """BankCommand copies ApproachPath's STATUS block and planner.Status mirrors both: names and values."""
    planner = {s.name: s.value for s in Status}
    assert status_constants(ApproachPath) == status_constants(BankCommand) == planner
    assert len(planner) == 6


def test_turn_constants():
    assert (ApproachPath.TURN_RIGHT, ApproachPath.TURN_STRAIGHT, ApproachPath.TURN_LEFT) == (-1, 0, 1)
    req = PlanApproach.Request
    assert (req.TURN_AUTO, req.TURN_LEFT, req.TURN_RIGHT) == (0, 1, -1)


@pytest.mark.parametrize("topic, make", [
    ("aircraft_state", aircraft_state),
    ("approach_path", approach_path),
    ("bank_command", bank_command),
])
def test_message_round_trip_over_dds(ros_node, spawn_ros, topic, make):
    peer = spawn_ros(PEER)
    sent = make()
    pub = ros_node.node.create_publisher(type(sent), f"/hg_test/{topic}/in", 10)
    received = ros_node.collect(type(sent), f"/hg_test/{topic}/out")
    # Discovery both ways first; then publish every 0.5 s until the echo comes back (the
    # peer's own publisher/subscriber matching may lag ours by a few ms).
    ros_node.spin_until(lambda: pub.get_subscription_count() and
                        ros_node.node.count_publishers(f"/hg_test/{topic}/out"),
                        what=f"the peer on /hg_test/{topic}", processes=[peer])
    timer = ros_node.node.create_timer(0.5, lambda: pub.publish(sent))
    pub.publish(sent)
    ros_node.spin_until(lambda: received, what=f"the echo of {type(sent).__name__}",
                        processes=[peer])
    timer.cancel()
    assert fields(received[0]) == fields(sent)
    assert received[0] == sent


def test_plan_approach_service_over_dds(ros_node, spawn_ros):
    peer = spawn_ros(PEER)
    client = ros_node.node.create_client(PlanApproach, "/hg_test/plan_approach")
    request = PlanApproach.Request(state=aircraft_state(), downrange=2000.0,
                                   turn=PlanApproach.Request.TURN_LEFT)
    response = ros_node.call(client, request, processes=[peer])
    path = response.path
    s = request.state
    assert path.status == ApproachPath.STATUS_OK
    assert path.message == "echo turn=1"
    assert path.header == s.header
    assert path.downrange == 2000.0
    assert path.turn_direction == ApproachPath.TURN_LEFT
    assert path.linear_solves == 3
    assert list(path.arc_length) == [0.0, 2000.0]
    assert list(path.x) == [s.position.x, s.position.x + 1.0]
    assert list(path.y) == [s.position.y, s.position.y - 1.0]
    assert list(path.heading) == [s.heading, -s.heading]
    assert list(path.curvature) == [0.0, 1.0 / s.airspeed]
    assert list(path.curvature_rate) == [s.position.z, 0.0]
    assert list(path.bank_angle) == [s.bank_angle, 0.0]
