"""Odometry at the ROS boundary (homotopy_guidance.conversions, messages only, no DDS): the
twist is in the body frame (REP-105), the planner wants the ENU ground track and speed."""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import Quaternion, Vector3
from nav_msgs.msg import Odometry

from homotopy_guidance.conversions import odometry_to_sample, rotate


def odometry(yaw: float, roll: float, body_velocity: tuple[float, float, float]) -> Odometry:
    """Pose (yaw after roll, REP-103) at the origin of map; twist in base_link."""
    sr, cr, sy, cy = math.sin(roll / 2), math.cos(roll / 2), math.sin(yaw / 2), math.cos(yaw / 2)
    msg = Odometry(child_frame_id="base_link")
    msg.header.frame_id = "map"
    msg.pose.pose.orientation = Quaternion(w=cr * cy, x=sr * cy, y=sr * sy, z=cr * sy)
    msg.twist.twist.linear = Vector3(x=body_velocity[0], y=body_velocity[1], z=body_velocity[2])
    return msg


def test_rotate_by_a_quarter_turn_of_yaw():
    q = Quaternion(w=math.cos(math.pi / 4), z=math.sin(math.pi / 4))
    assert rotate(q, Vector3(x=1.0)) == pytest.approx((0.0, 1.0, 0.0), abs=1e-15)
    assert rotate(q, Vector3(y=1.0)) == pytest.approx((-1.0, 0.0, 0.0), abs=1e-15)


def test_a_crabbing_aircraft_plans_from_its_ground_track_not_its_yaw():
    """Nose east, drifting south at 10 m/s (wind from the north): the track is 9.5 deg right
    of the nose. Before, the heading was the yaw and the plan started 9.5 deg off."""
    s = odometry(0.0, 0.0, (60.0, -10.0, 0.0))
    sample = odometry_to_sample(s)
    assert sample.heading == pytest.approx(math.atan2(-10.0, 60.0), abs=1e-12)
    assert sample.airspeed == pytest.approx(math.hypot(60.0, 10.0), abs=1e-12)


def test_the_sink_rate_is_not_part_of_the_speed_and_a_banked_body_is_rotated_back():
    """Heading north-west, banked 20 deg right, flying along the body x axis and sinking
    5 m/s (in ENU): track and horizontal speed as flown, bank = the roll."""
    yaw, roll = 3 * math.pi / 4, math.radians(20.0)
    # Body velocity of 55 m/s forward and 5 m/s down in ENU, expressed in the rolled body frame.
    down_body = (0.0, -5.0 * math.sin(roll), -5.0 * math.cos(roll))
    sample = odometry_to_sample(odometry(yaw, roll, (55.0, *down_body[1:])))
    assert sample.heading == pytest.approx(yaw, abs=1e-12)
    assert sample.airspeed == pytest.approx(55.0, abs=1e-12)
    assert sample.bank == pytest.approx(roll, abs=1e-12)


def test_no_horizontal_velocity_keeps_the_yaw_and_a_zero_speed():
    sample = odometry_to_sample(odometry(1.0, 0.0, (0.0, 0.0, -3.0)))
    assert sample.heading == pytest.approx(1.0) and sample.airspeed == 0.0
