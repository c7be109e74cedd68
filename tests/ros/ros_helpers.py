"""Helpers for tests that talk to other ROS 2 processes over real DDS.

conftest.py wraps these in fixtures (``ros_env``, ``spawn_ros``, ``ros_node``); import
them directly (``from ros_helpers import ...``) only for what the fixtures don't cover.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from homotopy_guidance.processes import stop_process_group

DEFAULT_TIMEOUT = 20.0  # s; DDS discovery on localhost takes well under a second


def resolve_command(command: str | os.PathLike, env: Mapping[str, str]) -> list[str]:
    """argv for a console script found on env's PATH, or for a Python file (run with
    this interpreter)."""
    path = Path(command)
    if path.suffix == ".py":
        if not path.is_file():
            raise FileNotFoundError(f"no such script: {path}")
        return [sys.executable, str(path)]
    found = shutil.which(str(command), path=env.get("PATH"))
    if found is None:
        raise FileNotFoundError(
            f"console script {command!r} is not on PATH; was the workspace built "
            "(make setup) and ros2_ws/activate sourced?")
    return [found]


class RosProcess:
    """A ROS program in a child process, with its output in a log file."""

    def __init__(self, command, args: Iterable[str], env: Mapping[str, str], log_path: Path):
        self.argv = resolve_command(command, env) + [str(a) for a in args]
        self.log_path = Path(log_path)
        self._log = open(self.log_path, "wb")  # noqa: SIM115 -- open while the child runs; closed in stop()
        # A new session, so stop() can signal the whole process group.
        self.popen = subprocess.Popen(self.argv, env=dict(env), stdin=subprocess.DEVNULL,
                                      stdout=self._log, stderr=subprocess.STDOUT,
                                      start_new_session=True)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def check_alive(self) -> None:
        """Raise AssertionError (with the process output) if the process has exited."""
        if not self.alive():
            raise AssertionError(f"{' '.join(self.argv)} exited with code "
                                 f"{self.popen.returncode}; output:\n{self.output()}")

    def stop(self, timeout: float = 5.0) -> int:
        """SIGINT (clean rclpy shutdown), then SIGTERM, then SIGKILL; returns the exit code."""
        code = stop_process_group(self.popen, timeout)
        self._log.close()
        return code


def spin_until(executor, predicate: Callable[[], object], timeout: float = DEFAULT_TIMEOUT,
               what: str = "the condition", processes: Iterable[RosProcess] = ()) -> object:
    """Spin ``executor`` until ``predicate()`` is truthy; return its value.

    Fails (AssertionError) after ``timeout`` seconds, or as soon as one of
    ``processes`` dies, with the processes' output in the message.
    """
    processes = list(processes)
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        for proc in processes:
            proc.check_alive()
        if time.monotonic() > deadline:
            logs = "".join(f"\n--- {' '.join(p.argv)}:\n{p.output()}" for p in processes)
            raise AssertionError(f"timed out after {timeout} s waiting for {what}{logs}")
        executor.spin_once(timeout_sec=0.05)


class RosTestNode:
    """An rclpy node of the test process plus its executor, with waiting helpers."""

    def __init__(self, node, executor):
        self.node = node
        self.executor = executor
        executor.add_node(node)

    def spin_until(self, predicate, timeout=DEFAULT_TIMEOUT, what="the condition", processes=()):
        return spin_until(self.executor, predicate, timeout, what, processes)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0)))

    def collect(self, msg_type, topic: str, qos=10) -> list:
        """Subscribe to ``topic``; returns the list that received messages are appended to."""
        received: list = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def call(self, client, request, timeout=DEFAULT_TIMEOUT, processes=()):
        """Wait for the service, call it, spin until the response; returns the response."""
        self.spin_until(client.service_is_ready, timeout, f"service {client.srv_name}", processes)
        future = client.call_async(request)
        self.spin_until(future.done, timeout, f"a response from {client.srv_name}", processes)
        return future.result()


# --- the guidance node's side of a test --------------------------------------------------------------


def seconds(stamp) -> float:
    """builtin_interfaces/Time -> s."""
    return stamp.sec + stamp.nanosec * 1e-9


def parameter(name: str, value: object):
    """rcl_interfaces/Parameter of a Python value (its type is the parameter's: bool, int, float, str, list of
    floats)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

    kinds = {bool: ("bool_value", ParameterType.PARAMETER_BOOL),
             int: ("integer_value", ParameterType.PARAMETER_INTEGER),
             float: ("double_value", ParameterType.PARAMETER_DOUBLE),
             str: ("string_value", ParameterType.PARAMETER_STRING),
             list: ("double_array_value", ParameterType.PARAMETER_DOUBLE_ARRAY)}
    attr, kind = kinds[type(value)]
    return Parameter(name=name, value=ParameterValue(type=kind, **{attr: value}))


class GuidanceProbe:
    """One guidance node seen from the test process: what it publishes (approach_path, bank_command, its
    /diagnostics statuses) collected, and publishers of its inputs (aircraft_state, odom)."""

    def __init__(self, helper: RosTestNode, process: RosProcess, ns: str = "", command_depth: int = 10) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
        from nav_msgs.msg import Odometry

        from homotopy_guidance.qos import qos_profile_latched

        self.helper, self.process, self.ns, node = helper, process, ns, helper.node
        self.node_name = f"{ns}/homotopy_guidance"
        self.paths: list = helper.collect(ApproachPath, f"{ns}/approach_path", qos_profile_latched())
        self.commands: list = helper.collect(BankCommand, f"{ns}/bank_command", command_depth)
        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: [
            self.on_status(s, seconds(m.header.stamp)) for s in m.status if s.hardware_id == self.node_name], 1000)
        self.state_pub = node.create_publisher(AircraftState, f"{ns}/aircraft_state", 10)
        self.odom_pub = node.create_publisher(Odometry, f"{ns}/odom", 10)
        self._odometry = Odometry

    def on_status(self, status, stamp: float) -> None:
        """One DiagnosticStatus of this node (stamped ``stamp``, s): subclasses keep what they need."""

    @staticmethod
    def now() -> float:
        """Stamp for published states (s): system time, as the node's clock."""
        return time.time()

    def publish(self, msg) -> None:
        """To aircraft_state or odom, by type."""
        (self.odom_pub if isinstance(msg, self._odometry) else self.state_pub).publish(msg)

    def wait(self, predicate: Callable[[], object], what: str, timeout: float = 15.0) -> object:
        """Spin until ``predicate()``; fails after ``timeout`` or if the node dies."""
        return self.helper.spin_until(predicate, timeout, what, [self.process])

    def drive(self, make: Callable[[float], object], until: Callable[[], object], what: str,
              timeout: float = 15.0, period: float = 0.1) -> object:
        """Publish ``make(now)`` every ``period`` (AircraftState or Odometry) until ``until()``."""
        timer = self.helper.node.create_timer(period, lambda: self.publish(make(self.now())))
        try:
            self.publish(make(self.now()))
            return self.wait(until, what, timeout)
        finally:
            self.helper.node.destroy_timer(timer)

    def plan_after(self, t0: float, status: int | None = None):
        """The newest approach_path planned from a state stamped at or after t0 (and with ``status``)."""
        for msg in reversed(self.paths):
            if seconds(msg.header.stamp) >= t0 - 1e-6 and (status is None or msg.status == status):
                return msg
        return None

    def command_after(self, index: int, status: int):
        """The first bank_command from ``index`` on with ``status``, or None."""
        return next((c for c in self.commands[index:] if c.status == status), None)

    def settle(self, state: Callable[[float], object], what: str, ok: int = 0):
        """Drive the states ``state(t)`` until they are planned OK and commanded OK; the plan."""
        t0, n = self.now(), len(self.commands)
        return self.drive(state, lambda: self.plan_after(t0, ok) and self.command_after(n, ok) and
                          self.plan_after(t0, ok), what)

    def get_parameters(self, names: list[str]) -> list:
        """The node's ``names`` through ~/get_parameters (rcl_interfaces/ParameterValue each)."""
        from rcl_interfaces.srv import GetParameters

        client = self.helper.node.create_client(GetParameters, f"{self.node_name}/get_parameters")
        try:
            return self.helper.call(client, GetParameters.Request(names=names), processes=[self.process]).values
        finally:
            self.helper.node.destroy_client(client)
