"""Child processes of the tools and the tests: a DDS domain of their own, and stopping a child
started in a session of its own (a node and whatever it spawned)."""

from __future__ import annotations

import os
import signal
import subprocess

TEST_DOMAINS = range(1, 102)
"""ROS_DOMAIN_IDs of a test run (tests/ros): 0, the default of every stray ROS process, is avoided."""
TOOL_DOMAINS = range(102, 202)
"""ROS_DOMAIN_IDs of a tool that spawns its node (replay, sim, demo, bench): apart from the tests'."""


def isolate_dds(domains: range, keep_domain: bool = False) -> dict[str, str]:
    """A DDS domain of this process's own, discovered on localhost only, set in ``os.environ``.

    The domain is picked from ``domains`` by the pid (unless ``keep_domain`` and the caller set
    one), so two runs on one machine do not see each other. Must run before rclpy creates its
    first context; children inherit it. Returns the variables set.
    """
    if not (keep_domain and "ROS_DOMAIN_ID" in os.environ):
        os.environ["ROS_DOMAIN_ID"] = str(domains[os.getpid() % len(domains)])
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_STATIC_PEERS", None)
    os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; conflicts with the above
    return {k: os.environ[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)
"""In order: a clean rclpy shutdown, then harder."""


def stop_process_group(proc: subprocess.Popen, timeout: float = 5.0) -> int:
    """Send STOP_SIGNALS to ``proc``'s process group, ``timeout`` seconds apart, until it exits.

    ``proc`` must have been started with ``start_new_session=True`` (its pid is its group).
    Returns its exit code.
    """
    for sig in STOP_SIGNALS:
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            continue
    return proc.wait()
