"""The homotopy guidance ROS 2 lifecycle node: aircraft state in, approach path and bank commands out.

A thin shell around :class:`homotopy_guidance.planner.Guidance`: it declares and validates
the parameters, converts messages (:mod:`homotopy_guidance.conversions`), runs the planning
on its own thread and publishes the results. Run it with::

    source ros2_ws/activate
    homotopy_guidance_node --ros-args --params-file homotopy_guidance/config/guidance.yaml

Threads: a SingleThreadedExecutor runs the input subscriptions, the command and diagnostics
timers, the lifecycle and parameter services and the ``plan_approach`` service (callback
groups as for a multi-threaded executor: the default one, mutually exclusive, and another for
the service); planning runs on a dedicated thread woken by each accepted sample, which plans
only the latest sample (``Guidance.due``), so a slow solve never queues stale work and never
delays the command timer. (rclpy's MultiThreadedExecutor busy-waits on ready callbacks of a
busy mutually exclusive group: at 100 Hz of input its main thread took most of a core and
the GIL, the node dropped up to half of its input and bank_command stalled for up to 2.5 s;
tests/ros/test_reliability.py, docs/soak.md.)
"""

from __future__ import annotations

import math
import sys
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
from homotopy_guidance_msgs.srv import PlanApproach
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import Node, State, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from . import conversions
from .planner import Guidance, GuidanceConfig, Plan, Planner, StateSample

NODE_NAME = "homotopy_guidance"
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_PERIOD = 1.0  # s, besides one message per plan and per rejected sample
REQUEST_TURNS = {PlanApproach.Request.TURN_AUTO: "", PlanApproach.Request.TURN_LEFT: "left",
                 PlanApproach.Request.TURN_RIGHT: "right"}


@dataclass(frozen=True)
class Param:
    """One node parameter: ROS name, default (its type is the parameter's), range and meaning."""

    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    field: str = ""
    """GuidanceConfig field it fills ('' for node-level settings)."""
    live: bool = True
    """False: can only be changed while the node is unconfigured (cleanup, set, configure)."""


PARAMS = (
    Param("frame_id", "map", "ENU frame of the inputs and outputs", field="frame_id", live=False),
    Param("runway.x", 0.0, "threshold east coordinate (m, ENU)", -1e7, 1e7, "runway_x"),
    Param("runway.y", 0.0, "threshold north coordinate (m, ENU)", -1e7, 1e7, "runway_y"),
    Param("runway.course", 0.0, "landing direction (rad, ENU yaw, counter-clockwise from east)",
          -2 * math.pi, 2 * math.pi, "runway_course"),
    Param("runway.elevation", 0.0, "threshold elevation (m, same datum as position z)", -1000.0, 10000.0,
          "runway_elevation"),
    Param("downrange.mode", "fixed", "fixed: downrange.length, then what remains of the plan; "
          "glide: glide_ratio x height above the runway", field="downrange_mode"),
    Param("downrange.length", 6000.0, "path length of the first plan in fixed mode (m)", 1.0, 500000.0,
          "downrange_length"),
    Param("glide_ratio", 12.0, "downrange per height above the runway in glide mode (-)", 1.0, 100.0, "glide_ratio"),
    Param("limits.max_bank", math.radians(30.0), "largest bank angle of a plan and a command (rad)", 0.01, 1.39,
          "max_bank"),
    Param("limits.max_roll_rate", math.radians(10.0), "largest roll rate of a plan and a command (rad/s)",
          0.001, 3.0, "max_roll_rate"),
    Param("turn", "auto", "auto (lower cost of both), left or right", field="turn"),
    Param("solver.nodes", 100, "discretisation nodes N of the solver", 4, 2000, "nodes", live=False),
    Param("solver.steps", 20, "homotopy steps per solve (fixed work)", 1, 1000, "steps"),
    Param("command_rate", 20.0, "bank_command rate (Hz)", 1.0, 500.0, live=False),
    Param("replan_period", 1.0, "replan from the latest state this long after the last plan (s)", 0.01, 600.0),
    Param("input_timeout", 1.0, "input older than this is STALE: wings level (s)", 0.01, 600.0),
    Param("airspeed", 0.0, "airspeed override (m/s); 0: use the measured speed", 0.0, 400.0, "airspeed"),
    Param("envelope.radius", 50000.0, "largest accepted distance from the threshold (m)", 10.0, 1e7,
          "envelope_radius"),
    Param("replan_deviation", 30.0, "distance from the plan that triggers a replan (m)", 0.1, 1e5,
          "replan_deviation"),
    Param("autostart", True, "configure and activate at start-up (read only)"),
)
PARAM_BY_NAME = {p.name: p for p in PARAMS}


@dataclass(frozen=True)
class Settings:
    """Every parameter, validated together."""

    guidance: GuidanceConfig
    command_rate: float
    replan_period: float
    input_timeout: float

    @classmethod
    def from_values(cls, values: Mapping[str, object]) -> Settings:
        fields = {p.field: values[p.name] for p in PARAMS if p.field}
        return cls(GuidanceConfig(**fields), float(values["command_rate"]), float(values["replan_period"]),
                   float(values["input_timeout"]))

    def invalid_reason(self) -> str:
        """Why these settings cannot be used, or ''."""
        reason = self.guidance.invalid_reason()
        if reason:
            return reason
        if not self.input_timeout >= 2.0 / self.command_rate:
            return (f"input_timeout {self.input_timeout:g} s must span at least two command periods "
                    f"(2 / command_rate = {2.0 / self.command_rate:g} s)")
        return ""


def descriptor(p: Param) -> ParameterDescriptor:
    """ParameterDescriptor with the description and range of a parameter."""
    d = ParameterDescriptor(description=p.description, read_only=p.name == "autostart")
    if not p.live:
        d.additional_constraints = "changeable only while unconfigured"
    if isinstance(p.default, int) and p.low is not None:
        d.integer_range = [IntegerRange(from_value=int(p.low), to_value=int(p.high), step=1)]
    elif isinstance(p.default, float) and p.low is not None:
        d.floating_point_range = [FloatingPointRange(from_value=p.low, to_value=p.high, step=0.0)]
    return d


class PlanningWorker:
    """A thread that plans the latest due sample whenever it is woken (and at least every idle period)."""

    def __init__(self, guidance: Guidance, now: Callable[[], float], on_plan: Callable[[Plan], None],
                 on_error: Callable[[str], None], idle_period: float = 0.5) -> None:
        self._guidance, self._now, self._on_plan, self._on_error = guidance, now, on_plan, on_error
        self._idle_period = idle_period
        self._wake, self._stop = threading.Event(), threading.Event()
        self._thread = threading.Thread(target=self._run, name="homotopy_planning", daemon=True)
        self._thread.start()

    def wake(self) -> None:
        """A new sample was accepted: look at it as soon as the current solve (if any) ends."""
        self._wake.set()

    def stop(self) -> None:
        """Stop and join (waits for a solve in progress)."""
        self._stop.set()
        self._wake.set()
        self._thread.join()

    def _run(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(self._idle_period)
            self._wake.clear()
            if self._stop.is_set():
                break
            try:
                now = self._now()
                sample = self._guidance.due(now)
                if sample is not None:
                    self._on_plan(self._guidance.plan(sample, now))
            except Exception as exc:  # noqa: BLE001 -- the planning thread must outlive one failed cycle; reported
                self._on_error(f"planning cycle failed: {exc!r}")


class GuidanceNode(Node):
    """Managed node ``homotopy_guidance``: see the module docstring and the README."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)
        # The default group (mutually exclusive) also serves the lifecycle and parameter
        # services, so transitions and parameter changes never race the input or timer callbacks.
        self._io_group = self.default_callback_group
        self._service_group = MutuallyExclusiveCallbackGroup()
        for p in PARAMS:
            self.declare_parameter(p.name, p.default, descriptor(p))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._guidance: Guidance | None = None
        self._settings: Settings | None = None
        self._worker: PlanningWorker | None = None
        self._active = False
        self._entities: dict[str, object] = {}
        self._command_status: int | None = None
        """Status of the last bank_command: a change is reported on /diagnostics at once."""

    # --- parameters -------------------------------------------------------------------------

    def _values(self, overrides: Sequence[Parameter] = ()) -> dict[str, object]:
        """Current parameter values, with ``overrides`` applied."""
        values = {p.name: self.get_parameter(p.name).value for p in PARAMS}
        values.update({p.name: p.value for p in overrides})
        return values

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Accept a set only if the whole resulting configuration is valid (rclpy already checked types/ranges)."""
        if self._guidance is not None:
            frozen = [p.name for p in params if p.name in PARAM_BY_NAME and not PARAM_BY_NAME[p.name].live]
            if frozen:
                return SetParametersResult(successful=False, reason=(
                    f"{', '.join(frozen)} can only be changed while unconfigured (cleanup, set, configure)"))
        try:
            reason = Settings.from_values(self._values(params)).invalid_reason()
        except (TypeError, ValueError) as exc:
            reason = str(exc)
        if reason:
            self.get_logger().warning(f"rejected parameter set: {reason}")
        return SetParametersResult(successful=not reason, reason=reason)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        """Put an accepted set in force at once (the next plan uses it; see Guidance.reconfigure)."""
        guidance = self._guidance
        if guidance is None:
            return
        settings = Settings.from_values(self._values())
        guidance.reconfigure(Planner(settings.guidance), settings.replan_period, settings.input_timeout)
        self._settings = settings
        self.get_logger().info(f"parameters changed: {', '.join(p.name for p in params)}")

    # --- lifecycle --------------------------------------------------------------------------

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        """Validate the parameters, build and warm up the planner, create the ROS interfaces."""
        settings = Settings.from_values(self._values())
        reason = settings.invalid_reason()
        if reason:
            self.get_logger().error(f"configure failed: {reason}")
            return TransitionCallbackReturn.FAILURE
        planner = Planner(settings.guidance)
        planner.warm_up()
        self._settings = settings
        self._guidance = Guidance(planner, settings.replan_period, settings.input_timeout)
        self._create_interfaces(settings)
        self.get_logger().info(f"configured: {settings.guidance}")
        return super().on_configure(state)

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        """Enable the publishers, start planning and the timers."""
        result = super().on_activate(state)
        self._worker = PlanningWorker(self._guidance, self._now, self._publish_plan,
                                      lambda m: self.get_logger().error(m))
        for name in ("command_timer", "diagnostics_timer"):
            self._entities[name].reset()
        self._active = True
        self.get_logger().info("active")
        return result

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        """Stop planning and output; inputs are ignored until activated again."""
        self.pause()
        self.get_logger().info("inactive")
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        """Destroy everything configure created."""
        self._teardown()
        return super().on_cleanup(state)

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        """Stop and destroy everything, from any state."""
        self._teardown()
        return super().on_shutdown(state)

    def on_error(self, state: State) -> TransitionCallbackReturn:
        """A transition raised: drop everything and go back to unconfigured."""
        self.get_logger().error(f"error in a transition from {state.label}; cleaning up")
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def pause(self) -> None:
        """Stop planning and the timers (deactivate, cleanup, shutdown and process exit)."""
        self._active = False
        if self._worker is not None:
            self._worker.stop()
            self._worker = None
        for name in ("command_timer", "diagnostics_timer"):
            if name in self._entities:
                self._entities[name].cancel()

    def _create_interfaces(self, settings: Settings) -> None:
        group, e = self._io_group, self._entities
        e["approach_path"] = self.create_lifecycle_publisher(ApproachPath, "approach_path", LATCHED)
        e["path"] = self.create_lifecycle_publisher(Path, "path", LATCHED)
        e["bank_command"] = self.create_lifecycle_publisher(BankCommand, "bank_command", 10)
        e["diagnostics"] = self.create_lifecycle_publisher(DiagnosticArray, "/diagnostics", 10)
        e["state_sub"] = self.create_subscription(AircraftState, "aircraft_state", self._on_state,
                                                  qos_profile_sensor_data, callback_group=group)
        e["odom_sub"] = self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data,
                                                 callback_group=group)
        e["command_timer"] = self.create_timer(1.0 / settings.command_rate, self._on_command_timer,
                                               callback_group=group, autostart=False)
        e["diagnostics_timer"] = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics,
                                                   callback_group=group, autostart=False)
        e["plan_service"] = self.create_service(PlanApproach, "plan_approach", self._on_plan_approach,
                                                callback_group=self._service_group)

    def _teardown(self) -> None:
        self.pause()
        destroy = {"approach_path": self.destroy_lifecycle_publisher, "path": self.destroy_lifecycle_publisher,
                   "bank_command": self.destroy_lifecycle_publisher, "diagnostics": self.destroy_lifecycle_publisher,
                   "state_sub": self.destroy_subscription, "odom_sub": self.destroy_subscription,
                   "command_timer": self.destroy_timer, "diagnostics_timer": self.destroy_timer,
                   "plan_service": self.destroy_service}
        for name, entity in self._entities.items():
            destroy[name](entity)
        self._entities.clear()
        self._guidance, self._settings = None, None

    # --- callbacks --------------------------------------------------------------------------

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_state(self, msg: AircraftState) -> None:
        if self._active:
            self._take(conversions.state_to_sample(msg))

    def _on_odom(self, msg: Odometry) -> None:
        if not self._active:
            return
        try:
            sample = conversions.odometry_to_sample(msg)
        except ValueError as exc:
            self._rejected(self._guidance.reject(str(exc)))
            return
        self._take(sample)

    def _take(self, sample: StateSample) -> None:
        reason = self._guidance.accept(sample, self._now())
        if reason:
            self._rejected(reason)
        else:
            self._worker.wake()

    def _rejected(self, reason: str) -> None:
        self.get_logger().warning(f"input rejected: {reason}", throttle_duration_sec=1.0)
        self._publish_diagnostics()

    def _on_command_timer(self) -> None:
        if not self._active:  # a tick already taken by the executor when deactivate ran
            return
        now = self.get_clock().now()
        cmd = self._guidance.command(now.nanoseconds * 1e-9)
        self._entities["bank_command"].publish(
            conversions.bank_command(cmd, now.to_msg(), self._settings.guidance.frame_id))
        if cmd.status != self._command_status:  # e.g. STALE: not up to a DIAGNOSTICS_PERIOD later
            self._command_status = cmd.status
            self._publish_diagnostics()

    def _publish_plan(self, attempt: Plan) -> None:
        """Worker thread: publish the outcome of a planning attempt."""
        in_force = self._guidance.plan_in_force
        self._entities["approach_path"].publish(conversions.approach_path(attempt, in_force))
        if attempt.ok:
            stamp = self.get_clock().now().to_msg()
            elevation = self._settings.guidance.runway_elevation
            self._entities["path"].publish(conversions.nav_path(attempt, stamp, elevation))
        else:
            self.get_logger().warning(f"planning: {attempt.status.name}: {attempt.message}", throttle_duration_sec=1.0)
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        g, now = self._guidance, self.get_clock().now()
        if g is None:
            return
        t = now.nanoseconds * 1e-9
        msg = conversions.diagnostics(self.get_fully_qualified_name(), now.to_msg(), g.command(t), g.last_attempt,
                                      g.input_age(t), g.rejections, g.last_rejection)
        self._entities["diagnostics"].publish(msg)

    def _on_plan_approach(self, request: PlanApproach.Request,
                          response: PlanApproach.Response) -> PlanApproach.Response:
        """What-if planning from the request's state; the plan in force is not changed."""
        g, turn = self._guidance, REQUEST_TURNS.get(request.turn)
        path = response.path
        path.header = request.state.header
        if g is None or not self._active:
            path.status, path.message = ApproachPath.STATUS_NO_PLAN, "node is not active"
        elif turn is None or not (math.isfinite(request.downrange) and request.downrange >= 0.0):
            path.status = ApproachPath.STATUS_INVALID_INPUT
            path.message = f"invalid request: turn {request.turn}, downrange {request.downrange}"
        else:
            plan = g.planner.plan(conversions.state_to_sample(request.state), previous=g.plan_in_force,
                                  downrange=request.downrange, turn=turn)
            response.path = conversions.approach_path(plan, plan if len(plan.x) else None)
            response.path.header = request.state.header
        return response


def main(args: list[str] | None = None) -> int:
    """Console script ``homotopy_guidance_node``: spin the node (autostart: configure and activate)."""
    rclpy.init(args=args)
    try:
        node = GuidanceNode()
    except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(f"invalid parameter at start-up: {exc}")
        rclpy.try_shutdown()
        return 2
    if node.get_parameter("autostart").value and \
            node.trigger_configure() == TransitionCallbackReturn.SUCCESS:
        node.trigger_activate()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.pause()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
