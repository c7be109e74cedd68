"""The homotopy guidance ROS 2 lifecycle node: aircraft state in, approach path and bank commands out.

A thin shell around :class:`homotopy_guidance.planner.Guidance`: it declares and validates
the parameters, converts messages (:mod:`homotopy_guidance.conversions`), runs the planning
on its own thread and publishes the results. Run it with::

    source ros2_ws/activate
    homotopy_guidance_node --ros-args --params-file homotopy_guidance/config/guidance.yaml

Threads: a SingleThreadedExecutor runs the input subscriptions, the command and diagnostics
timers, the lifecycle and parameter services and the ``plan_approach`` service (callback
groups as for a multi-threaded executor: the default one, mutually exclusive, and another for
the service); planning runs on a dedicated thread, which plans only the latest sample
(``Guidance.due``), so a slow solve never queues stale work and never delays the command timer.
It is woken by each accepted sample, by the command timer when a plan has become due by time
alone (``replan_period`` over, the timer being the one callback that runs on every tick of the
clock, sim time too), and otherwise every ``PlanningWorker`` idle period (0.5 s real time):
before the command timer woke it, every time-triggered replan under a fast sim clock waited for
that idle wake-up, up to 0.5 s of real time each. (rclpy's MultiThreadedExecutor busy-waits on ready callbacks of a
busy mutually exclusive group: at 100 Hz of input its main thread took most of a core and
the GIL, the node dropped up to half of its input and bank_command stalled for up to 2.5 s;
tests/ros/test_reliability.py, docs/soak.md.)
"""

from __future__ import annotations

import math
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistWithCovarianceStamped
from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
from homotopy_guidance_msgs.srv import PlanApproach
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecyclePublisher, Node, State, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.timer import Timer

from . import conversions
from .config import Settings
from .guidance import Guidance, build_guidance, wind_sample_reason
from .params import BY_NAME, NODE_NAME, PARAMS, Param, help_text, unknown_problem
from .planner import Plan, Planner, StateSample
from .qos import qos_profile_latched, qos_profile_reliable, qos_profile_state
from .wind import WindSample

DIAGNOSTICS_PERIOD = 1.0  # s, besides one message per plan and per rejected sample
REQUEST_TURNS = {PlanApproach.Request.TURN_AUTO: "", PlanApproach.Request.TURN_LEFT: "left",
                 PlanApproach.Request.TURN_RIGHT: "right"}


def descriptor(p: Param) -> ParameterDescriptor:
    """ParameterDescriptor of a schema parameter: description (with unit and choices), range, read-only."""
    unit = f" ({p.unit})" if p.unit and p.unit != "-" else ""
    choices = f"; one of {', '.join(p.choices)}" if p.choices else ""
    d = ParameterDescriptor(description=f"{p.description}{unit}{choices}", read_only=p.read_only)
    if not p.live:
        d.additional_constraints = "changeable only while unconfigured"
    if p.type_name == "integer" and p.low is not None:
        d.integer_range = [IntegerRange(from_value=int(p.low), to_value=int(p.high), step=1)]
    elif p.type_name == "double" and p.low is not None and not p.optional:
        d.floating_point_range = [FloatingPointRange(from_value=p.low, to_value=p.high, step=0.0)]
    return d


class PlanningWorker:
    """A thread that plans the latest due sample whenever it is woken (and at least every idle period):
    by an accepted sample or by the command timer (module docstring)."""

    def __init__(self, guidance: Guidance, now: Callable[[], float], on_plan: Callable[[Plan], None],
                 on_error: Callable[[str], None], idle_period: float = 0.5) -> None:
        self._guidance, self._now, self._on_plan, self._on_error = guidance, now, on_plan, on_error
        self._idle_period = idle_period
        self._wake, self._stop = threading.Event(), threading.Event()
        self._thread = threading.Thread(target=self._run, name="homotopy_planning", daemon=True)
        self._thread.start()

    def wake(self) -> None:
        """A sample was accepted or a plan became due: look as soon as the current solve (if any) ends."""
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
            except Exception as exc:
                self._on_error(f"planning cycle failed: {exc!r}")


class GuidanceNode(Node):
    """Managed node ``homotopy_guidance``: see the module docstring and docs/node.md.

    Everything ``on_configure`` creates is a typed attribute (None while unconfigured) and is
    destroyed by ``on_cleanup``, as in ros2/demos' ``lifecycle_py`` talker.
    """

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
        self._command_status: int | None = None
        """Status of the last bank_command: a change is reported on /diagnostics at once."""
        self._approach_path_pub: LifecyclePublisher | None = None
        self._path_pub: LifecyclePublisher | None = None
        self._bank_command_pub: LifecyclePublisher | None = None
        self._diagnostics_pub: LifecyclePublisher | None = None
        self._state_sub: Subscription | None = None
        self._odom_sub: Subscription | None = None
        self._wind_sub: Subscription | None = None
        self._command_timer: Timer | None = None
        self._diagnostics_timer: Timer | None = None
        self._plan_service: Service | None = None

    def startup_overrides(self) -> list[str]:
        """Names given at start-up (params files, ``-p``): rclpy keeps them in its protected
        ``_parameter_overrides``, which a Node subclass may read."""
        return list(self._parameter_overrides)

    # --- parameters -------------------------------------------------------------------------

    def _values(self, overrides: Sequence[Parameter] = ()) -> dict[str, object]:
        """Current parameter values, with ``overrides`` applied."""
        values = {p.name: self.get_parameter(p.name).value for p in PARAMS}
        values.update({p.name: p.value for p in overrides})
        return values

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Accept a set only if the whole resulting configuration is valid (rclpy already checked types/ranges)."""
        if self._guidance is not None:
            frozen = [p.name for p in params if p.name in BY_NAME and not BY_NAME[p.name].live]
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
        self._settings = settings
        self._guidance = build_guidance(settings)
        self._create_interfaces(settings)
        planner = self._guidance.planner
        self.get_logger().info(f"configured: {settings.guidance}; a plan takes at most "
                               f"{planner.solve_bound(warm=False)} linear solves ({planner.solve_bound()} replanning)")
        return super().on_configure(state)

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        """Enable the publishers, start planning and the timers."""
        result = super().on_activate(state)
        self._worker = PlanningWorker(self._guidance, self._now, self._publish_plan,
                                      lambda m: self.get_logger().error(m))
        self._command_timer.reset()
        self._diagnostics_timer.reset()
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
        for timer in (self._command_timer, self._diagnostics_timer):
            if timer is not None:
                timer.cancel()

    def _create_interfaces(self, settings: Settings) -> None:
        group = self._io_group
        self._approach_path_pub = self.create_lifecycle_publisher(ApproachPath, "approach_path",
                                                                  qos_profile_latched())
        self._path_pub = self.create_lifecycle_publisher(Path, "path", qos_profile_latched())
        self._bank_command_pub = self.create_lifecycle_publisher(BankCommand, "bank_command", qos_profile_reliable())
        self._diagnostics_pub = self.create_lifecycle_publisher(DiagnosticArray, "/diagnostics",
                                                                qos_profile_reliable())
        self._state_sub = self.create_subscription(AircraftState, "aircraft_state", self._on_state,
                                                   qos_profile_state(), callback_group=group)
        self._odom_sub = self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_state(),
                                                  callback_group=group)
        self._wind_sub = self.create_subscription(TwistWithCovarianceStamped, "wind", self._on_wind,
                                                  qos_profile_reliable(), callback_group=group)
        self._command_timer = self.create_timer(1.0 / settings.command_rate, self._on_command_timer,
                                                callback_group=group, autostart=False)
        self._diagnostics_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics,
                                                    callback_group=group, autostart=False)
        self._plan_service = self.create_service(PlanApproach, "plan_approach", self._on_plan_approach,
                                                 callback_group=self._service_group)

    def _teardown(self) -> None:
        self.pause()
        for pub in (self._approach_path_pub, self._path_pub, self._bank_command_pub, self._diagnostics_pub):
            if pub is not None:
                self.destroy_lifecycle_publisher(pub)
        for sub in (self._state_sub, self._odom_sub, self._wind_sub):
            if sub is not None:
                self.destroy_subscription(sub)
        for timer in (self._command_timer, self._diagnostics_timer):
            if timer is not None:
                self.destroy_timer(timer)
        if self._plan_service is not None:
            self.destroy_service(self._plan_service)
        self._approach_path_pub = self._path_pub = self._bank_command_pub = self._diagnostics_pub = None
        self._state_sub = self._odom_sub = self._wind_sub = self._command_timer = self._diagnostics_timer = None
        self._plan_service = None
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

    def _on_wind(self, msg: TwistWithCovarianceStamped) -> None:
        if not self._active:
            return
        t = self._now()
        reason = self._guidance.accept_wind(conversions.wind_of_message(msg), t)
        if reason:  # a change beyond wind.replan_change is planned for at the next state or clock tick
            self.get_logger().warning(f"wind rejected: {reason}", throttle_duration_sec=1.0)
            self._publish_diagnostics()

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
        t = now.nanoseconds * 1e-9
        cmd = self._guidance.command(t)
        self._bank_command_pub.publish(
            conversions.bank_command(cmd, now.to_msg(), self._settings.guidance.frame_id))
        if self._guidance.due(t) is not None:  # replan_period over: plan now, not at the idle wake-up
            self._worker.wake()
        if cmd.status != self._command_status:  # e.g. STALE: not up to a DIAGNOSTICS_PERIOD later
            self._command_status = cmd.status
            self._publish_diagnostics()

    def _publish_plan(self, attempt: Plan) -> None:
        """Worker thread: publish the outcome of a planning attempt."""
        in_force = self._guidance.plan_in_force
        self._approach_path_pub.publish(conversions.approach_path(attempt, in_force))
        if attempt.flyable:
            stamp = self.get_clock().now().to_msg()
            elevation = self._settings.guidance.runway_elevation
            self._path_pub.publish(conversions.nav_path(attempt, stamp, elevation))
        else:
            self.get_logger().warning(f"planning: {attempt.status.name}: {attempt.message}", throttle_duration_sec=1.0)
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        g, now = self._guidance, self.get_clock().now()
        if g is None:
            return
        t = now.nanoseconds * 1e-9
        msg = conversions.diagnostics(self.get_fully_qualified_name(), now.to_msg(), g.command(t, commit=False),
                                      g.last_attempt, g.input_age(t), g.rejections, g.last_rejection,
                                      *g.diagnostic_values(t))
        self._diagnostics_pub.publish(msg)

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
        elif request.use_wind and (reason := _request_wind_reason(request)):
            path.status, path.message = ApproachPath.STATUS_INVALID_INPUT, f"invalid request: {reason}"
        else:
            wind = conversions.wind_of_vector(request.wind) if request.use_wind else g.wind_now(self._now())[0]
            plan = g.planner.in_wind(wind).plan(conversions.state_to_sample(request.state), previous=g.plan_in_force,
                                                downrange=request.downrange, turn=turn)
            response.path = conversions.approach_path(plan, plan if len(plan.x) else None)
            response.path.header = request.state.header
        return response


def _request_wind_reason(request: PlanApproach.Request) -> str:
    """Why the request's wind cannot be planned in (non-finite, beyond 100 m/s), or ''."""
    wind = conversions.wind_of_vector(request.wind)
    return wind_sample_reason(WindSample(0.0, wind.east, wind.north, 0.0))


USAGE = """usage: homotopy_guidance_node [-h] [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] [-r ...]]

The homotopy emergency-approach guidance node (a managed lifecycle node named homotopy_guidance):
aircraft_state or odom in; approach_path, path, bank_command and /diagnostics out; the
plan_approach service. Method: the homotopy (continuation) method of Seiya Ueno,
"Numerical Methods for Trajectory Optimization of Aircraft", fixed-step RK4 on the necessary
conditions. Doubles need a decimal point (1200.0). A wrong type, a value out of range or an
unknown name under the node's own prefixes stops the node with exit code 2; other unknown names
get a warning.

parameters (name (type, default, range) [unit]):
"""


def main(args: list[str] | None = None) -> int:
    """Console script ``homotopy_guidance_node``: spin the node (autostart: configure and activate)."""
    argv = sys.argv if args is None else args
    if {"-h", "--help"} & set(rclpy.utilities.remove_ros_args(argv)[1:]):
        sys.stdout.write(USAGE + help_text() + "\n")
        return 0
    rclpy.init(args=argv)
    try:
        node = GuidanceNode()
    except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(f"invalid parameter at start-up: {exc}")
        rclpy.try_shutdown()
        return 2
    error, warning = unknown_problem(node.startup_overrides(), "start-up parameters")
    if warning:
        node.get_logger().warning(warning)
    if error:
        node.get_logger().fatal(error)
        node.destroy_node()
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
