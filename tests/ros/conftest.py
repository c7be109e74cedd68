"""Fixtures for tests that run ROS 2 processes and talk to them over real DDS.

DDS isolation happens here, at import, before any test module imports rclpy: each
pytest run gets its own ROS_DOMAIN_ID (1..101, from the pid) and discovers peers on
localhost only; spawned processes inherit it through ``ros_env``.

Fixtures:
  ros_env        dict: the environment (activated workspace + isolation) for children
  spawn_ros      spawn_ros(command, *args) -> RosProcess; stopped at teardown
  rclpy_context  an initialised rclpy Context for the whole run
  ros_node       RosTestNode: .node, .spin_until(pred, timeout, what, processes),
                 .spin_for(s), .collect(type, topic), .call(client, request)
"""

import os
import sys
import uuid

import pytest

sys.path.insert(0, os.path.dirname(__file__))  # ros_helpers, whatever pytest's import mode
from ros_helpers import RosProcess, RosTestNode

from homotopy_guidance.processes import TEST_DOMAINS, isolate_dds

DDS_ISOLATION = isolate_dds(TEST_DOMAINS)


def pytest_report_header(config):
    return "ROS 2 DDS isolation: " + ", ".join(f"{k}={v}" for k, v in DDS_ISOLATION.items())


@pytest.fixture(scope="session")
def ros_env() -> dict:
    """Environment for ROS child processes: this (activated) one, DDS-isolated."""
    missing = [v for v in ("AMENT_PREFIX_PATH", "VIRTUAL_ENV") if not os.environ.get(v)]
    if missing:
        pytest.fail(f"{', '.join(missing)} unset: run the tests with `make test` or after "
                    "`source ros2_ws/activate`", pytrace=False)
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")  # child output reaches the log as it is printed
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


@pytest.fixture
def spawn_ros(ros_env, tmp_path):
    """Factory: ``spawn_ros("homotopy_guidance_node", "--ros-args", "-p", "x:=1")`` or
    ``spawn_ros(PEERS / "echo.py")``; extra ``env={...}`` entries override ros_env.
    Every process is stopped (SIGINT, then harder) when the test ends."""
    processes = []

    def spawn(command, *args, env=None) -> RosProcess:
        log = tmp_path / f"{len(processes)}-{os.path.basename(str(command))}.log"
        proc = RosProcess(command, args, {**ros_env, **(env or {})}, log)
        processes.append(proc)
        return proc

    yield spawn
    for proc in reversed(processes):
        proc.stop()


@pytest.fixture(scope="session")
def rclpy_context(ros_env):
    import rclpy  # an ImportError here fails the test: no silent skip without ROS

    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.shutdown(context=context)


@pytest.fixture
def ros_node(rclpy_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    node = Node(f"test_{uuid.uuid4().hex[:8]}", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    helper = RosTestNode(node, executor)
    yield helper
    executor.shutdown()
    node.destroy_node()
