"""The QoS profiles of the guidance's topics, defined once (as py_trees_ros' ``utilities.py`` does).

The node offers them; the tools and the tests subscribe with the same ones (a subscriber may ask
for a deeper history so that nothing is dropped between two spins).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

COMMAND_DEPTH = 10
"""History depth of bank_command and /diagnostics."""


def qos_profile_latched(depth: int = 1) -> QoSProfile:
    """Reliable, transient local: approach_path and path (a late subscriber gets the latest plan)."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_profile_reliable(depth: int = COMMAND_DEPTH) -> QoSProfile:
    """Reliable, volatile: bank_command and /diagnostics."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def qos_profile_state() -> QoSProfile:
    """The inputs aircraft_state and odom: sensor data (best effort, newest 5 kept)."""
    return qos_profile_sensor_data
