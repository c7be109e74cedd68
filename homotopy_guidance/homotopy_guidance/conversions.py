"""Conversions between ROS messages and the ROS-free planner types (the only place they meet).

Each conversion stands next to its inverse (as in py_trees_ros' ``conversions.py``). Frames and
signs follow REP-103/105 and :mod:`homotopy_guidance.planner`: positions and headings in an
ENU frame, yaw counter-clockwise from east, curvature > 0 for a left turn, bank angle =
REP-103 roll (right wing down positive). The readers take rclpy messages or rosbags' message
objects alike (same attribute names).
"""

from __future__ import annotations

import array
import math
from collections.abc import Mapping

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Quaternion, TwistWithCovarianceStamped, Vector3
from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
from nav_msgs.msg import Odometry, Path
from rosgraph_msgs.msg import Clock

from .planner import Command, Plan, StateSample, Status
from .wind import Wind, WindSample

NANOSECONDS = 1_000_000_000
PATH_ARRAYS = ("arc_length", "x", "y", "heading", "curvature", "curvature_rate", "bank_angle", "height", "air_x",
               "air_y")
"""The per-sample arrays of ApproachPath (same names in :class:`~homotopy_guidance.planner.Plan`)."""
SOURCES = {"homotopy": ApproachPath.SOURCE_HOMOTOPY, "geometric": ApproachPath.SOURCE_GEOMETRIC}
"""Plan.source -> ApproachPath.source (SOURCE_NAMES is the inverse)."""
SOURCE_NAMES = {value: name for name, value in SOURCES.items()}

# Diagnostic level for each guidance status (docs/node.md, "Safe behaviours").
DIAGNOSTIC_LEVELS = {
    Status.OK: DiagnosticStatus.OK,
    Status.NOT_CONVERGED: DiagnosticStatus.WARN,
    Status.INFEASIBLE: DiagnosticStatus.WARN,
    Status.INVALID_INPUT: DiagnosticStatus.WARN,
    Status.NO_PLAN: DiagnosticStatus.ERROR,
    Status.STALE: DiagnosticStatus.STALE,
}


def to_seconds(stamp: Time) -> float:
    """builtin_interfaces/Time -> float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def to_stamp(seconds: float) -> Time:
    """Float seconds (finite, >= 0) -> builtin_interfaces/Time (inverse of to_seconds)."""
    return ns_to_stamp(round(seconds * NANOSECONDS))


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds (>= 0) -> builtin_interfaces/Time (inverse of stamp_to_ns)."""
    return Time(sec=ns // NANOSECONDS, nanosec=ns % NANOSECONDS)


def clock(ns: int) -> Clock:
    """rosgraph_msgs/Clock at ``ns`` nanoseconds (the /clock a replay or a simulation publishes)."""
    return Clock(clock=ns_to_stamp(ns))


def state_to_sample(msg: AircraftState) -> StateSample:
    """AircraftState -> StateSample (validity is checked by the planner, not here)."""
    p = msg.position
    return StateSample(stamp=to_seconds(msg.header.stamp), frame_id=msg.header.frame_id, x=p.x, y=p.y, z=p.z,
                       heading=msg.heading, airspeed=msg.airspeed, bank=msg.bank_angle)


def sample_to_state(s: StateSample) -> AircraftState:
    """StateSample -> AircraftState (inverse of state_to_sample)."""
    msg = AircraftState(heading=float(s.heading), airspeed=float(s.airspeed), bank_angle=float(s.bank))
    msg.header.stamp, msg.header.frame_id = to_stamp(s.stamp), s.frame_id
    msg.position.x, msg.position.y, msg.position.z = float(s.x), float(s.y), float(s.z)
    return msg


def _unit(q: Quaternion) -> tuple[float, float, float, float]:
    """(w, x, y, z) of ``q`` normalised; ValueError if it is zero or not finite."""
    values = (q.w, q.x, q.y, q.z)
    if not all(math.isfinite(v) for v in values):
        raise ValueError("non-finite orientation quaternion")
    norm = math.sqrt(sum(v * v for v in values))
    if not norm > 1e-9 or not math.isfinite(norm):
        raise ValueError("zero orientation quaternion")
    w, x, y, z = (v / norm for v in values)
    return w, x, y, z


def yaw_and_roll(q: Quaternion) -> tuple[float, float]:
    """(yaw, roll) of a quaternion (normalised first); ValueError if it is zero or not finite."""
    w, x, y, z = _unit(q)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return yaw, roll


def rotate(q: Quaternion, v: Vector3) -> tuple[float, float, float]:
    """``v`` rotated by the (normalised) quaternion ``q``: body to parent frame."""
    w, qx, qy, qz = _unit(q)
    tx, ty, tz = 2.0 * (qy * v.z - qz * v.y), 2.0 * (qz * v.x - qx * v.z), 2.0 * (qx * v.y - qy * v.x)
    return (v.x + w * tx + qy * tz - qz * ty, v.y + w * ty + qz * tx - qx * tz, v.z + w * tz + qx * ty - qy * tx)


def odometry_to_sample(msg: Odometry) -> StateSample:
    """nav_msgs/Odometry -> StateSample; ValueError (with the reason) for a bad quaternion.

    REP-105: the pose is in ``header.frame_id`` (the ENU frame), the twist in
    ``child_frame_id`` (body), so the twist is rotated by the pose's orientation into ENU.
    Heading is the ground track of that velocity (not the body yaw: they differ by the
    crab angle in a crosswind), speed its horizontal part (the sink rate plays no part in
    the turn); with no horizontal velocity the heading is the yaw (and the speed 0 is
    rejected by the planner). Bank is the pose's roll. The speed is over the ground
    (``over_ground``): in a wind the planner takes the air velocity ``v_g - W``.
    """
    pose = msg.pose.pose
    yaw, roll = yaw_and_roll(pose.orientation)
    east, north, _ = rotate(pose.orientation, msg.twist.twist.linear)
    speed = math.hypot(east, north)
    heading = math.atan2(north, east) if speed > 0.0 else yaw
    p = pose.position
    return StateSample(stamp=to_seconds(msg.header.stamp), frame_id=msg.header.frame_id, x=p.x, y=p.y, z=p.z,
                       heading=heading, airspeed=speed, bank=roll, over_ground=True)


def yaw_quaternion(yaw: float) -> Quaternion:
    """Quaternion of a pure yaw rotation about +z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def approach_path(attempt: Plan, in_force: Plan | None) -> ApproachPath:
    """ApproachPath: the latest attempt's outcome around the geometry of the plan in force.

    ``header.stamp`` (stamp of the state the attempt planned from), ``status``, ``message``,
    ``solve_time``, ``residual_norm``, ``linear_solves``, ``linear_solve_bound``,
    ``shortest_downrange``, ``path_margin`` and ``height_margin`` describe the latest attempt;
    ``downrange``, ``cost``, ``turn_direction``, ``source``, ``final_length``, ``wind`` and the
    arrays are the plan in force (empty arrays, NaN downrange and cost when there is none).
    """
    msg = ApproachPath(status=int(attempt.status), message=attempt.message, solve_time=float(attempt.solve_time),
                       residual_norm=float(attempt.residual_norm), linear_solves=int(attempt.linear_solves),
                       linear_solve_bound=int(attempt.linear_solve_bound),
                       shortest_downrange=float(attempt.shortest), path_margin=float(attempt.path_margin),
                       height_margin=float(attempt.height_margin))
    msg.header.stamp = to_stamp(max(attempt.stamp, 0.0))
    msg.header.frame_id = attempt.frame_id
    msg.downrange, msg.cost = math.nan, math.nan
    if in_force is not None:
        msg.header.frame_id = in_force.frame_id
        msg.downrange, msg.cost = float(in_force.downrange), float(in_force.cost)
        msg.turn_direction = int(in_force.turn_direction)
        msg.source = SOURCES[in_force.source]
        msg.final_length = float(in_force.final_length)
        msg.wind.x, msg.wind.y = float(in_force.wind[0]), float(in_force.wind[1])
        for name in PATH_ARRAYS:
            setattr(msg, name, array.array("d", getattr(in_force, name).astype(float).tobytes()))
    return msg


def plan_of_message(msg: ApproachPath) -> Plan:
    """A Plan carrying what an approach_path message says (inverse of approach_path for a plan in force)."""
    arrays = {name: np.asarray(getattr(msg, name), float) for name in PATH_ARRAYS}
    return Plan(status=Status(msg.status), message=msg.message, frame_id=msg.header.frame_id,
                stamp=to_seconds(msg.header.stamp), downrange=msg.downrange, cost=msg.cost,
                residual_norm=msg.residual_norm, linear_solves=msg.linear_solves, solve_time=msg.solve_time,
                turn_direction=msg.turn_direction, source=SOURCE_NAMES[msg.source],
                linear_solve_bound=msg.linear_solve_bound, shortest=msg.shortest_downrange,
                height_margin=msg.height_margin, final_length=msg.final_length, wind=(msg.wind.x, msg.wind.y),
                **arrays)


def nav_path(plan: Plan, stamp: Time, z: float = 0.0) -> Path:
    """nav_msgs/Path of a plan: poses at the planned height (``z`` for a plan without one), orientation =
    path heading."""
    msg = Path()
    msg.header.stamp, msg.header.frame_id = stamp, plan.frame_id
    heights = plan.height.tolist() if len(plan.height) == len(plan.x) else [z] * len(plan.x)
    for x, y, heading, z in zip(plan.x.tolist(), plan.y.tolist(), plan.heading.tolist(), heights, strict=True):
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
        pose.pose.orientation = yaw_quaternion(heading)
        msg.poses.append(pose)
    return msg


def bank_command(cmd: Command, stamp: Time, frame_id: str) -> BankCommand:
    """BankCommand; a NaN remaining downrange (no plan) is sent as 0."""
    msg = BankCommand(status=int(cmd.status), bank_angle=float(cmd.bank_angle), bank_rate=float(cmd.bank_rate),
                      remaining_downrange=float(cmd.remaining_downrange) if math.isfinite(cmd.remaining_downrange)
                      else 0.0, height_margin=float(cmd.height_margin))
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    return msg


def command_of_message(msg: BankCommand) -> Command:
    """A Command carrying what a bank_command message says (inverse of bank_command; no cross track)."""
    return Command(Status(msg.status), msg.bank_angle, msg.bank_rate, msg.remaining_downrange,
                   height_margin=msg.height_margin)


def _number(value: float, fmt: str) -> str:
    return format(value, fmt) if math.isfinite(value) else "nan"


def diagnostics(name: str, stamp: Time, cmd: Command, attempt: Plan | None, input_age: float,
                rejections: int, last_rejection: str, more: Mapping[str, str] | None = None,
                warning: str = "") -> DiagnosticArray:
    """DiagnosticArray with one status: level from the command status (at least WARN with a ``warning``,
    which the message then carries), planner details as values, then ``more`` (the guidance's path
    following, glide estimate and wind)."""
    status = DiagnosticStatus(level=DIAGNOSTIC_LEVELS[cmd.status], name=f"{name}: guidance", hardware_id=name)
    status.message = cmd.status.name if cmd.status is not Status.INVALID_INPUT else f"INVALID_INPUT: {last_rejection}"
    if warning:
        status.level = max(status.level, DiagnosticStatus.WARN)
        status.message += f"; {warning}"
    values = {
        "command status": cmd.status.name,
        "solver status": attempt.status.name if attempt else "none",
        "solver message": attempt.message if attempt else "",
        "solve time [s]": _number(attempt.solve_time, ".6f") if attempt else "nan",
        "residual norm": _number(attempt.residual_norm, ".3e") if attempt else "nan",
        "linear solves": str(attempt.linear_solves) if attempt else "0",
        "linear solve bound": str(attempt.linear_solve_bound) if attempt else "0",
        "shortest downrange [m]": _number(attempt.shortest, ".1f") if attempt else "nan",
        "path margin [m]": _number(attempt.path_margin, ".1f") if attempt else "nan",
        "height margin [m]": _number(attempt.height_margin, ".1f") if attempt else "nan",
        "plan source": attempt.source if attempt and attempt.flyable else "",
        "turn": str(attempt.turn_direction) if attempt else "0",
        "downrange [m]": _number(attempt.downrange, ".1f") if attempt else "nan",
        "cross track [m]": _number(cmd.cross_track, ".1f"),
        "correction [deg]": _number(math.degrees(cmd.correction), ".2f"),
        "input age [s]": _number(input_age, ".3f"),
        "rejections": str(rejections),
        "last rejection": last_rejection,
    }
    values.update(more or {})
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    msg = DiagnosticArray(status=[status])
    msg.header.stamp = stamp
    return msg


def wind_message(w: WindSample, frame_id: str) -> TwistWithCovarianceStamped:
    """geometry_msgs/TwistWithCovarianceStamped of a wind sample, as MAVROS's ``/mavros/wind_estimation``:
    linear = the velocity (ENU, blowing toward), the covariance's linear diagonal sigma**2, the rest 0."""
    msg = TwistWithCovarianceStamped()
    msg.header.stamp, msg.header.frame_id = to_stamp(w.stamp), frame_id
    linear = msg.twist.twist.linear
    linear.x, linear.y, linear.z = float(w.east), float(w.north), float(w.up)
    covariance = np.zeros((6, 6))
    covariance[0, 0] = covariance[1, 1] = covariance[2, 2] = w.sigma**2
    msg.twist.covariance = covariance.ravel()
    return msg


def wind_of_message(msg: TwistWithCovarianceStamped) -> WindSample:
    """The wind sample of a ``wind`` message (inverse of wind_message)."""
    linear = msg.twist.twist.linear
    return WindSample(to_seconds(msg.header.stamp), linear.x, linear.y, linear.z,
                      math.sqrt(msg.twist.covariance[0]))


def wind_vector(w: Wind) -> Vector3:
    """geometry_msgs/Vector3 of a wind (m/s, ENU, blowing toward; z 0): ``PlanApproach``'s request wind."""
    return Vector3(x=float(w.east), y=float(w.north), z=0.0)


def wind_of_vector(v: Vector3) -> Wind:
    """The wind of a geometry_msgs/Vector3 (its horizontal part; inverse of wind_vector)."""
    return Wind(v.x, v.y)
