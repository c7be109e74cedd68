"""Test peer: echoes every homotopy_guidance_msgs message and serves PlanApproach.

Run as a separate process by tests/ros/test_interfaces.py so that every message
crosses real DDS twice. For each type T in (aircraft_state, approach_path,
bank_command) it republishes what arrives on /hg_test/<T>/in to /hg_test/<T>/out,
unchanged. The service /hg_test/plan_approach answers with a path derived from the
request (see plan()), so the test can check both directions of a service call.
Stops on SIGINT/SIGTERM.
"""

import signal

import rclpy
from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
from homotopy_guidance_msgs.srv import PlanApproach
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

TOPICS = {"aircraft_state": AircraftState, "approach_path": ApproachPath,
          "bank_command": BankCommand}
SERVICE = "/hg_test/plan_approach"


def plan(request: PlanApproach.Request) -> ApproachPath:
    """Deterministic stand-in for a planner: every field comes from the request."""
    state = request.state
    path = ApproachPath()
    path.header = state.header
    path.status = ApproachPath.STATUS_OK
    path.message = f"echo turn={request.turn}"
    path.downrange = request.downrange
    path.turn_direction = request.turn
    path.linear_solves = 3
    path.arc_length = [0.0, request.downrange]
    path.x = [state.position.x, state.position.x + 1.0]
    path.y = [state.position.y, state.position.y - 1.0]
    path.heading = [state.heading, -state.heading]
    path.curvature = [0.0, 1.0 / state.airspeed]
    path.curvature_rate = [state.position.z, 0.0]
    path.bank_angle = [state.bank_angle, 0.0]
    return path


class Echo(Node):
    def __init__(self):
        super().__init__("hg_interface_echo")
        for name, msg_type in TOPICS.items():
            pub = self.create_publisher(msg_type, f"/hg_test/{name}/out", 10)
            self.create_subscription(msg_type, f"/hg_test/{name}/in", pub.publish, 10)
        self.create_service(PlanApproach, SERVICE, self.serve)

    def serve(self, request, response):
        response.path = plan(request)
        return response


def main() -> None:
    # SIGTERM like SIGINT: clean shutdown of the DDS participant.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    rclpy.init()
    node = Echo()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
