"""Lock-step on /clock with the guidance node: the protocol the live replay and the sim share.

A tool that owns the clock (``homotopy_guidance_replay`` live, ``homotopy_guidance_sim``) drives
a mirror :class:`~homotopy_guidance.guidance.Guidance` (built as the node builds its own,
:func:`~homotopy_guidance.guidance.build_guidance`) through one and the same call sequence as the
node's (:class:`Schedule`), and paces the node so that its planning worker only ever sees the
(clock, latest sample) pairs the mirror saw. Then the node plans exactly the samples the mirror
plans, at the same clock, and the flight or the replay does not depend on how fast the machine
is. One step of the protocol (:class:`LockStep`), at time ``t_k``:

1. ``clock(t_k)``: if the latest sample becomes due by time alone at ``t_k``, first give the node
   ``settle`` real seconds to take the samples still in flight (its sensor-data subscription gives
   no acknowledgement) and its worker to finish looking at the last one (woken by it, the worker
   may get the GIL only milliseconds later: had the clock moved by then, it would plan before the
   command timer's command of ``t_k`` instead of after it). Publish ``/clock`` = ``t_k`` (re-sent: the node's
   clock subscription is best effort) until a ``bank_command`` stamped ``t_k`` shows the node's
   clock is there, whenever a command tick falls in the step (the command timer fires on the
   jump). If the mirror plans at ``t_k`` (``replan_period`` over), wait for the node's
   ``approach_path`` of that sample: the node's command timer wakes its worker when a plan is due
   (:mod:`homotopy_guidance.node`), so it comes as fast as the solve.
2. ``sample(t_k, message, sample)``: publish the state; if the mirror plans from it, wait for
   that ``approach_path``. A sample the mirror does not plan from needs no wait: ``due`` only
   becomes true with more time, and the next clock step is covered by 1.

No plan is skipped or made from another sample because a solve was slow; a divergence is not
hidden either: a plan the mirror made that the node does not publish within ``timeout`` raises
:class:`LiveError`, and :meth:`LockStep.verify` checks at the end that the node's plans are the
mirror's (count, statuses, stamps, arrays within 1e-9). Limitation: a gap in the input longer
than ``input_timeout`` (staleness decided on the node's receive time) is not covered.
"""

from __future__ import annotations

import contextlib
import math
import subprocess
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from homotopy_guidance import conversions
from homotopy_guidance.config import Settings
from homotopy_guidance.guidance import Guidance, build_guidance
from homotopy_guidance.params import write_params_file
from homotopy_guidance.planner import Plan, StateSample
from homotopy_guidance.processes import TOOL_DOMAINS, absolute, isolate_dds, spawn_node, stop_node, unique_namespace
from homotopy_guidance.wind import WindSample

NS = conversions.NANOSECONDS
SETTLE = 0.03
"""Real seconds given to the node to take the samples in flight before a time-triggered replan."""
PREROLL_STEP_WAIT = 0.5
"""Real seconds without a command before the pre-roll clock moves to the next grid point."""
TICK_WAIT = 0.25
"""Real seconds a clock step that crosses a command tick waits for the node's command of it."""
RECORD_DEPTH = 1000
"""History depth of the tool's subscriptions (nothing dropped between two spins)."""


class LiveError(Exception):
    """The live node did not answer as the lock-step needs (it died, or planned otherwise than the mirror)."""


# ------------------------------------------------------------------------------ the schedule
class Schedule:
    """The call sequence of the node's Guidance, made on a mirror; ``on_plan`` sees each attempt.

    The clock takes the times ``t_k`` of the samples (and, in the sim, of every command tick), in
    order. When the clock has moved to ``t_k`` the planner looks at the latest sample (``clock``:
    it may have become due because ``replan_period`` elapsed); then sample ``k`` is accepted at
    ``t_k`` (``accept``, or ``reject`` for an Odometry the node's conversion refuses) and looked
    at again (``sample``).
    """

    def __init__(self, guidance: Guidance, command_rate: float, on_plan: Callable[[Plan, float], None]) -> None:
        self.guidance = guidance
        self.period_ns = round(NS / command_rate)
        self.on_plan = on_plan
        self.next_tick_ns: int | None = None

    def clock(self, t_ns: int) -> Plan | None:
        """The clock moved to ``t_ns``: plan from the latest sample if it became due."""
        return self._plan_if_due(t_ns * 1e-9)

    def sample(self, t_ns: int, sample: StateSample | str) -> tuple[str, Plan | None]:
        """Sample received at ``t_ns``: (rejection reason or '', the plan it caused or None)."""
        now = t_ns * 1e-9
        reason = self.guidance.reject(sample) if isinstance(sample, str) else self.guidance.accept(sample, now)
        return reason, (None if reason else self._plan_if_due(now))

    def wind(self, t_ns: int, w: WindSample) -> str:
        """Wind estimate received at ``t_ns``: the rejection reason or '' (a change it makes is planned for at
        the next clock step or sample, as the node does)."""
        return self.guidance.accept_wind(w, t_ns * 1e-9)

    def ticks(self, until_ns: int) -> list[int]:
        """Command times (ns) on the command-rate grid up to ``until_ns``."""
        if self.next_tick_ns is None:
            self.next_tick_ns = -(-until_ns // self.period_ns) * self.period_ns
        due = []
        while self.next_tick_ns <= until_ns:
            due.append(self.next_tick_ns)
            self.next_tick_ns += self.period_ns
        return due

    def _plan_if_due(self, now: float) -> Plan | None:
        s = self.guidance.due(now)
        if s is None:
            return None
        p = self.guidance.plan(s, now)
        self.on_plan(p, now)
        return p


def plans_equal(a: Iterable[Any], b: Iterable[Any], tol: float = 1e-9) -> str:
    """'' if two sequences of approach_path messages carry the same plans, else the first difference."""
    a, b = list(a), list(b)
    if len(a) != len(b):
        return f"{len(a)} vs {len(b)} plans"
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        if (x.status, x.turn_direction, x.header.stamp.sec, x.header.stamp.nanosec) != \
                (y.status, y.turn_direction, y.header.stamp.sec, y.header.stamp.nanosec):
            return f"plan {i}: status/turn/stamp differ"
        for name in conversions.PATH_ARRAYS:
            u, v = np.asarray(getattr(x, name), float), np.asarray(getattr(y, name), float)
            if u.shape != v.shape or (u.size and float(np.max(np.abs(u - v))) > tol):
                return f"plan {i}: {name} differs"
    return ""


# ------------------------------------------------------------------------------ the link
class Link:
    """The tool's rclpy node: publishes /clock and the states, takes the node's outputs.

    ``recorder(topic, clock_ns, raw)``, if given, gets every approach_path, bank_command and
    /diagnostics message as received (CDR bytes), with the clock time it arrived at.
    """

    def __init__(self, context: Any, state_type: str, namespace: str = "",
                 recorder: Callable[[str, int, bytes], None] | None = None) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistWithCovarianceStamped
        from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock

        from homotopy_guidance.qos import qos_profile_latched, qos_profile_reliable

        self.node = Node("homotopy_guidance_lockstep", namespace=namespace or "/", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.recorder, self.clock_ns = recorder, 0
        self.last_command_ns = -1
        self.commands: list[Any] = []
        """bank_command messages in order."""
        self.paths: list[Any] = []
        """approach_path messages in order."""
        self.path_stamps: list[int] = []
        """Stamps (ns) of the approach_path messages not yet waited for."""
        reliable, latched = qos_profile_reliable(RECORD_DEPTH), qos_profile_latched(RECORD_DEPTH)
        self.clock_pub = self.node.create_publisher(Clock, absolute(namespace, "/clock"), 10)
        is_state = state_type.endswith("AircraftState")
        self.state_pub = self.node.create_publisher(AircraftState if is_state else Odometry,
                                                    "aircraft_state" if is_state else "odom", reliable)
        self.wind_pub = self.node.create_publisher(TwistWithCovarianceStamped, "wind", reliable)
        self._types = {"approach_path": ApproachPath, "bank_command": BankCommand}
        self.node.create_subscription(ApproachPath, "approach_path", lambda m: self._on("approach_path", m), latched,
                                      raw=True)
        self.node.create_subscription(BankCommand, "bank_command", lambda m: self._on("bank_command", m), reliable,
                                      raw=True)
        self.node.create_subscription(DiagnosticArray, absolute(namespace, "/diagnostics"),
                                      lambda m: self._on("/diagnostics", m), reliable, raw=True)

    def _on(self, topic: str, raw: bytes) -> None:
        from rclpy.serialization import deserialize_message

        if self.recorder is not None:
            self.recorder(topic, self.clock_ns, raw)
        if topic == "/diagnostics":
            return
        msg = deserialize_message(raw, self._types[topic])
        stamp = conversions.stamp_to_ns(msg.header.stamp)
        if topic == "bank_command":
            self.last_command_ns = max(self.last_command_ns, stamp)
            self.commands.append(msg)
        else:
            self.path_stamps.append(stamp)
            self.paths.append(msg)

    def publish_clock(self, t_ns: int) -> None:
        """/clock = t_ns (and the clock time of what is received from now on)."""
        self.clock_ns = t_ns
        self.clock_pub.publish(conversions.clock(t_ns))

    def spin_until(self, predicate: Callable[[], bool], timeout: float, proc: Any = None) -> bool:
        """Spin until ``predicate()``; False on timeout; LiveError if the spawned node died."""
        end = time.monotonic() + timeout
        while not predicate():
            if proc is not None and proc.poll() is not None:
                raise LiveError(f"homotopy_guidance_node exited with code {proc.returncode}")
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.002)
        return True

    def close(self) -> None:
        """Destroy the tool's node."""
        self.executor.shutdown()
        self.node.destroy_node()


@contextlib.contextmanager
def live_link(state_type: str, *, spawn: bool, namespace: str, prefix: str, values: Mapping[str, Any] | None,
              recorder: Callable[[str, int, bytes], None] | None = None,
              error: type[Exception] = LiveError) -> Iterator[tuple[Link, subprocess.Popen | None]]:
    """A tool's :class:`Link` to the guidance node, and the node it spawned: ``(link, proc)``.

    With ``spawn``: a DDS domain of the tool's own (``TOOL_DOMAINS``), and the node spawned in
    ``namespace`` (a unique one after ``prefix`` if empty) with parameter ``values`` (None: its
    defaults); else proc is None and the node is the caller's. A LiveError in the block stops the
    node and is raised again as ``error``, with the node's output; at the end the link is closed,
    rclpy shut down and the node stopped. SpawnError if the node cannot be started.
    """
    import tempfile

    import rclpy

    proc = None
    if spawn:
        isolate_dds(TOOL_DOMAINS)
        namespace = namespace or unique_namespace(prefix)
        params = None if values is None else write_params_file(values, Path(tempfile.mkdtemp()) / "params.yaml")
        proc = spawn_node(None if params is None else str(params), namespace)
    context = rclpy.Context()
    rclpy.init(context=context)
    link = Link(context, state_type, namespace, recorder)
    try:
        yield link, proc
    except LiveError as err:
        log = stop_node(proc) if proc is not None else ""
        proc = None
        raise error(f"{err}\nnode output:\n{log[-3000:]}" if log else str(err)) from err
    finally:
        link.close()
        rclpy.shutdown(context=context)
        if proc is not None:
            stop_node(proc)


def _stamp_ns(p: Plan) -> int:
    return conversions.stamp_to_ns(conversions.to_stamp(max(p.stamp, 0.0)))


# ------------------------------------------------------------------------------ the protocol
class LockStep:
    """The protocol of the module docstring, step by step, against a mirror Guidance.

    ``settle``: real seconds before a time-triggered replan (step 1); ``tick_wait``: real seconds a
    clock step waits for the node's command of its tick (then it goes on without it).
    """

    def __init__(self, link: Link, settings: Settings, proc: Any, timeout: float,
                 note: Callable[[str], None] | None = None, settle: float = SETTLE,
                 tick_wait: float = TICK_WAIT) -> None:
        self.link, self.proc, self.timeout = link, proc, timeout
        self.settle, self.tick_wait = settle, tick_wait
        self.expected: list[Any] = []
        """The mirror's approach_path messages: what the node must publish."""
        guidance = build_guidance(settings, note)

        def expect(p: Plan, now: float) -> None:
            """The approach_path the node publishes for this attempt."""
            self.expected.append(conversions.approach_path(p, guidance.plan_in_force))

        self.mirror = Schedule(guidance, settings.command_rate, expect)
        self.rate = settings.command_rate
        self.prev_ns: int | None = None

    def verify(self) -> None:
        """LiveError unless the node published exactly the mirror's plans (same count, arrays within 1e-9)."""
        diff = plans_equal(self.link.paths, self.expected)
        if diff:
            raise LiveError(f"the node's plans differ from the mirror's: {diff}")

    def wait_ready(self) -> None:
        """Node up: it subscribes to the states (it does once configured, its solver loaded)."""
        link = self.link
        if not link.spin_until(lambda: link.state_pub.get_subscription_count() > 0, self.timeout, self.proc):
            raise LiveError(f"no homotopy_guidance node subscribed to {link.state_pub.topic_name} "
                            f"within {self.timeout:g} s")

    def preroll(self, t0_ns: int) -> None:
        """Start the node's clock (and command timer) on the command grid before the first step.

        The node starts its command timer on activation, one period after its clock: a node
        that saw the first pre-roll /clock before it was active ticks first one grid point
        later. So while no command comes, the clock steps along the grid every
        PREROLL_STEP_WAIT, staying before ``t0_ns``.
        """
        period = round(NS / self.rate)
        t_pre = max((t0_ns - NS // 2) // period * period, period)
        if t_pre >= t0_ns:
            return
        link, end = self.link, time.monotonic() + self.timeout
        step_at = time.monotonic() + PREROLL_STEP_WAIT
        while not link.spin_until(lambda: link.last_command_ns >= 0, 0.05, self.proc):
            now = time.monotonic()
            if now > end:
                raise LiveError(f"the node published no bank_command after /clock {t_pre * 1e-9:.3f} s within "
                                f"{self.timeout:g} s (not active? use_sim_time not set?)")
            if now > step_at and t_pre + period < t0_ns:
                t_pre, step_at = t_pre + period, now + PREROLL_STEP_WAIT
            link.publish_clock(t_pre)
        self.prev_ns = t_pre

    def step(self, t_ns: int, raw: Any, sample: StateSample | str) -> str:
        """Clock, then sample (a replay step); the mirror's rejection reason ('' if accepted)."""
        self.clock(t_ns)
        return self.sample(t_ns, raw, sample)

    def clock(self, t_ns: int) -> bool:
        """Step 1 of the protocol; whether the node's command of the step's tick came (True if no tick)."""
        if self.settle > 0.0 and self.mirror.guidance.due(t_ns * 1e-9) is not None:
            # The latest sample becomes due by time alone at this clock step: the node must have
            # taken it (and every one before) before its clock moves, or it would plan an older one.
            self.link.spin_until(lambda: False, self.settle)
        came = self._advance_clock(t_ns)
        expected = self.mirror.clock(t_ns)
        if expected is not None:
            self._wait_plan(expected, "became due when the clock moved")
        self.prev_ns = t_ns
        return came

    def wind(self, raw: Any, w: WindSample) -> str:
        """Before step 1 of a tick: publish a wind message (rclpy message or CDR bytes), taken by the mirror at
        the clock the node is still at (the clock step's round trip then orders it before the tick's state
        and its plans); the mirror's rejection reason."""
        self.link.wind_pub.publish(raw)
        return self.mirror.wind(self.prev_ns if self.prev_ns is not None else 0, w)

    def sample(self, t_ns: int, raw: Any, sample: StateSample | str) -> str:
        """Step 2: publish the state message (rclpy message or CDR bytes); the mirror's rejection reason."""
        self.link.state_pub.publish(raw)
        reason, expected = self.mirror.sample(t_ns, sample)
        if expected is not None:
            self._wait_plan(expected, "of a new sample")
        return reason

    def _advance_clock(self, t_ns: int) -> bool:
        """Publish /clock until the node's command timer shows it is at t_ns (if a tick falls in the step)."""
        link = self.link
        first = self.prev_ns is None
        tick = first or math.floor(t_ns * 1e-9 * self.rate) > math.floor(self.prev_ns * 1e-9 * self.rate)
        deadline = time.monotonic() + (self.timeout if first else self.tick_wait)
        while True:
            link.publish_clock(t_ns)
            if link.spin_until(lambda: link.last_command_ns >= t_ns, 0.05 if tick else 0.002, self.proc):
                return True
            if not tick:
                return True
            if time.monotonic() > deadline:
                if first:
                    raise LiveError(f"the node published no bank_command after /clock {t_ns * 1e-9:.3f} s "
                                    f"within {self.timeout:g} s (not active? use_sim_time not set?)")
                return False

    def _wait_plan(self, expected: Plan, why: str) -> None:
        want = _stamp_ns(expected)
        link = self.link
        if not link.spin_until(lambda: want in link.path_stamps, self.timeout, self.proc):
            raise LiveError(f"no approach_path for the sample stamped {expected.stamp:.3f} s ({why}) within "
                            f"{self.timeout:g} s; the node's planning differs from the mirror's")
        link.path_stamps.remove(want)
