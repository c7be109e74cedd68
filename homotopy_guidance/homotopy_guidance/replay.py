"""Replay recorded aircraft states through the guidance, offline or through the live node over DDS.

``homotopy_guidance_replay INPUT_BAG [--out OUTPUT_BAG] [--rate R] [--offline] [--no-spawn]
[--json] [--report FILE.png] [--params FILE.yaml] [--topic NAME] [--storage mcap|sqlite3] [--quiet]``

Both modes drive :class:`homotopy_guidance.planner.Guidance` with one and the same sequence of
calls (:class:`Schedule`), so for the same input bag and parameters they make the same plans
(the tests check count, statuses, stamps and arrays within 1e-9):

* The clock takes the bag times ``t_k`` of the messages, in order (``/clock`` in live mode).
* When the clock has moved to ``t_k`` the planner looks at the latest sample: ``due(t_k)`` ->
  ``plan`` (the sample before may have become due because ``replan_period`` elapsed). Then
  sample ``k`` is accepted at ``t_k`` (``accept``, or ``reject`` for an Odometry the node's
  conversion refuses) and ``due(t_k)`` -> ``plan`` again.
* Bank commands: offline at the node's ``command_rate`` on the bag-time grid; live, whatever the
  node's command timer publishes on sim time.

Offline (``--offline``) these calls are made directly, no DDS. Live, the replay publishes
``/clock`` and the recorded messages (their CDR bytes, unchanged) to ``homotopy_guidance_node``
(spawned with ``use_sim_time:=true`` in a DDS domain of its own, or a running one with
``--no-spawn``). The node plans on a worker thread that is woken by every accepted sample and by
an idle timeout (0.5 s real time) and plans only the latest due sample. A mirror ``Guidance`` in
the replay runs the schedule one step ahead, and the replay paces the node so that its worker can
only see the (clock, latest sample) pairs the mirror saw. Before the first sample a pre-roll
starts the node's clock on the command grid (up to 0.5 s of bag time earlier) and waits for its
first ``bank_command``; then, for each sample ``k``:

1. If the mirror says the latest sample becomes due by time alone at ``t_k``, first give the node
   ``SETTLE`` real seconds to take the samples still in flight (the node's sensor-data
   subscription gives no acknowledgement; this is the one timing assumption).
2. Publish ``/clock`` = ``t_k`` (re-sent: the node's clock subscription is best effort) until a
   ``bank_command`` stamped ``t_k`` shows the node's clock is there, whenever a command tick falls
   in the step (the timer fires on the jump).
3. If the mirror plans from the sample before at ``t_k``, wait for the node's ``approach_path`` of
   it (its worker finds it on the idle wake-up: this is what makes a time-triggered replan cost
   up to 0.5 s of real time).
4. Publish sample ``k``; if the mirror plans from it, wait for that ``approach_path``. A sample
   the mirror does not plan from needs no wait: ``due`` only becomes true with more time, and the
   next clock step is covered by 1-3.

So no plan is skipped or made from another sample because a solve was slow; a divergence is not
hidden either: the replay stops with exit code 1 when the node does not publish a plan the
mirror made, and at the end it checks that the node's plans are the mirror's (count, statuses,
stamps, arrays within 1e-9). Limitation: a gap in the input longer than ``input_timeout`` (staleness decided on
the node's receive time) is not covered by the lock-step. ``--rate R`` caps the pace at R x
real time (0: as fast as the lock-step allows). Every ``approach_path``, ``bank_command`` and
``/diagnostics`` message the node publishes is recorded into OUTPUT_BAG (bag time = sim time);
offline, the same three topics are written with the node's own conversions.

Errors: missing/unknown/truncated bags, undecodable messages, bad parameters (a value of another
type than the node declares, or out of the node's range) and output paths that cannot be written
(``--out`` exists or ``--report`` cannot be created there: checked before the replay starts)
and, for a live replay that spawns its node, no ``homotopy_guidance_node`` on PATH
print one line and exit with code 2; the output bag is closed properly in every case, keeping
what was written. Unknown parameter names in ``--params`` are reported as the node reports them
(:mod:`homotopy_guidance.params`): one under the node's own prefixes (a typo) is an error (exit
code 2), any other is named in a warning on stderr. If the report figure cannot be written after
the replay, the summary is still printed, then the error (exit code 2). Exit code 1: the live node
failed or diverged.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from homotopy_guidance import conversions
from homotopy_guidance.bags import BagError, OutputBag, StateSource, output_bag_for_replay
from homotopy_guidance.config import Settings, settings_from
from homotopy_guidance.flight_figure import flight_figure
from homotopy_guidance.guidance import Guidance, build_guidance
from homotopy_guidance.outputs import OutputError, check_output_path, check_report_path
from homotopy_guidance.params import ParamError, check_names_and_values, load_params_file, write_params_file
from homotopy_guidance.planner import Command, Plan, StateSample
from homotopy_guidance.processes import (
    NODE_EXECUTABLE,
    TOOL_DOMAINS,
    SpawnError,
    absolute,
    isolate_dds,
    spawn_node,
    stop_node,
    unique_namespace,
)
from homotopy_guidance.qos import qos_profile_latched, qos_profile_reliable

PROG = "homotopy_guidance_replay"
NS = conversions.NANOSECONDS
SETTLE = 0.03
"""Live: real seconds given to the node to take the samples in flight before a time-triggered replan."""
PREROLL_STEP_WAIT = 0.5
"""Live: real seconds without a command before the pre-roll clock moves to the next grid point."""
RECORD_DEPTH = 1000
"""Live: history depth of the recorder's subscriptions (nothing dropped between two spins)."""


# ------------------------------------------------------------------------------ the schedule
@dataclass
class Record:
    """What a replay produced (both modes)."""

    messages: int = 0
    rejected: int = 0
    plans: list[Plan] = field(default_factory=list)
    """Planning attempts in order (live: from the node's approach_path messages)."""
    paths: list[Any] = field(default_factory=list)
    """approach_path messages (rclpy) in order."""
    commands: list[tuple[float, float, int]] = field(default_factory=list)
    """(time s, bank_angle rad, status) of every bank command."""
    states: list[StateSample] = field(default_factory=list)


class Schedule:
    """The call sequence both modes share (module docstring); ``on_plan`` sees each attempt."""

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

    def ticks(self, until_ns: int) -> list[int]:
        """Command times (ns) on the bag-time grid up to ``until_ns``."""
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


# ------------------------------------------------------------------------------ offline
def run_offline(source: StateSource, settings: Settings, out: OutputBag | None = None,
                progress: Callable[[int, int], None] | None = None, rec: Record | None = None) -> Record:
    """Feed ``(t_ns, sample, raw)`` items in bag time through Guidance (no DDS); outputs into ``out``."""
    guidance, rec = build_guidance(settings, getattr(progress, "note", None)), rec if rec is not None else Record()
    frame, name = settings.guidance.frame_id, "homotopy_guidance"

    def on_plan(p: Plan, now: float) -> None:
        msg = conversions.approach_path(p, guidance.plan_in_force)
        rec.plans.append(p)
        rec.paths.append(msg)
        t_ns = round(now * NS)
        _write(out, "approach_path", t_ns, msg)
        _write(out, "/diagnostics", t_ns, _diagnostics(name, guidance, now))

    schedule = Schedule(guidance, settings.command_rate, on_plan)
    for t_ns, sample, _ in source:
        for tick in schedule.ticks(t_ns):
            _offline_command(guidance, rec, out, tick, frame)
        schedule.clock(t_ns)
        reason, _ = schedule.sample(t_ns, sample)
        rec.messages += 1
        if reason:
            rec.rejected += 1
            _write(out, "/diagnostics", t_ns, _diagnostics(name, guidance, t_ns * 1e-9))
        else:
            rec.states.append(sample)
        if progress is not None:
            progress(rec.messages, len(source))
    return rec


def _offline_command(guidance: Guidance, rec: Record, out: OutputBag | None, tick_ns: int, frame: str) -> None:
    now = tick_ns * 1e-9
    cmd: Command = guidance.command(now)
    rec.commands.append((now, cmd.bank_angle, int(cmd.status)))
    _write(out, "bank_command", tick_ns, conversions.bank_command(cmd, conversions.to_stamp(now), frame))


def _diagnostics(name: str, g: Guidance, now: float) -> Any:  # noqa: ANN401 -- an rclpy message
    return conversions.diagnostics(name, conversions.to_stamp(now), g.command(now), g.last_attempt, g.input_age(now),
                                   g.rejections, g.last_rejection)


def _write(out: OutputBag | None, topic: str, t_ns: int, msg: Any) -> None:
    """Serialise an rclpy message (CDR, exactly what DDS carries) into the output bag."""
    if out is not None:
        from rclpy.serialization import serialize_message

        out.write_raw(topic, t_ns, serialize_message(msg))


# ------------------------------------------------------------------------------ summary
def summarize(rec: Record, mode: str, bag: str, topic: str) -> dict[str, Any]:
    """The replay summary (printed, or as JSON)."""
    statuses: dict[str, int] = {}
    first_failures: dict[str, dict[str, Any]] = {}
    for p in rec.plans:
        statuses[p.status.name] = statuses.get(p.status.name, 0) + 1
        if not p.ok and p.status.name not in first_failures:
            first_failures[p.status.name] = {"stamp": p.stamp, "message": p.message}
    solve = [p.solve_time for p in rec.plans]
    banks = [abs(b) for _, b, _ in rec.commands if math.isfinite(b)]
    return {
        "mode": mode, "input": bag, "topic": topic, "messages": rec.messages, "rejected": rec.rejected,
        "plans": len(rec.plans), "statuses": statuses, "first_failures": first_failures,
        "solve_time_median_s": statistics.median(solve) if solve else None,
        "solve_time_max_s": max(solve) if solve else None,
        "commands": len(rec.commands),
        "max_abs_bank_rad": max(banks) if banks else 0.0,
        "max_abs_bank_deg": math.degrees(max(banks)) if banks else 0.0,
    }


def print_summary(s: dict[str, Any]) -> None:
    """Human-readable summary on stdout."""
    def ms(v: float | None) -> str:
        return "n/a" if v is None else f"{v * 1e3:.1f} ms"

    statuses = ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items())) or "none"
    print(f"replay ({s['mode']}) of {s['input']} [{s['topic']}]")
    print(f"  messages read   {s['messages']} ({s['rejected']} rejected)")
    print(f"  plans           {s['plans']} ({statuses})")
    for name, first in sorted(s["first_failures"].items(), key=lambda item: item[1]["stamp"]):
        print(f"  first {name:<13s} at {first['stamp']:.1f} s: {first['message']}")
    print(f"  solve time      median {ms(s['solve_time_median_s'])}, max {ms(s['solve_time_max_s'])}")
    print(f"  bank commands   {s['commands']}, max |bank| {s['max_abs_bank_deg']:.2f} deg")


class Progress:
    """Progress of a long input on stderr: one updating line on a terminal, else a line per quarter."""

    def __init__(self, label: str, minimum: int = 200, enabled: bool = True) -> None:
        self.label, self.minimum, self.enabled = label, minimum, enabled
        self.tty = sys.stderr.isatty()
        self._last, self._quarter = 0.0, 0

    def note(self, text: str) -> None:
        """One line on stderr (unless disabled), e.g. before a slow step."""
        if self.enabled:
            print(f"{self.label}: {text}", file=sys.stderr, flush=True)

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total < self.minimum:
            return
        text = f"{self.label}: {done}/{total} messages ({100.0 * done / max(total, 1):.0f}%)"
        if self.tty:
            now = time.monotonic()
            if done >= total or now - self._last >= 0.25:
                self._last = now
                print(f"\r{text}", end="\n" if done >= total else "", file=sys.stderr, flush=True)
        elif 4 * done >= (self._quarter + 1) * total:
            self._quarter = 4 * done // total
            print(text, file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------ CLI
def parse_args(args: list[str] | None) -> argparse.Namespace:
    """The command line of ``homotopy_guidance_replay``."""
    p = argparse.ArgumentParser(prog="homotopy_guidance_replay", description=__doc__.split("\n\n")[0])
    p.add_argument("input", help="rosbag2 directory or .mcap/.db3 file with AircraftState or Odometry")
    p.add_argument("--out", help="output bag (mcap) of approach_path, bank_command, /diagnostics")
    p.add_argument("--rate", type=float, default=1.0, help="live pace, x real time (0: as fast as possible)")
    p.add_argument("--offline", action="store_true", help="no DDS: drive the planning code directly")
    p.add_argument("--no-spawn", action="store_true", help="live: use a running homotopy_guidance_node")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--report", help="write a PNG report (track, plans, bank command)")
    p.add_argument("--params", help="ROS 2 params file for the guidance (same as the node's)")
    p.add_argument("--topic", default="", help="input topic (default: the first usable one)")
    p.add_argument("--storage", default="mcap", choices=("mcap", "sqlite3"), help="output storage")
    p.add_argument("--timeout", type=float, default=30.0, help="live: seconds to wait for the node")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--namespace", default="", help="live: the node's namespace; its /clock and /diagnostics "
                   "remapped into it (default: none with --no-spawn, a unique one when spawning)")
    return p.parse_args(args)


def main(args: list[str] | None = None) -> int:
    """Console script ``homotopy_guidance_replay``."""
    ns = parse_args(args)
    rec, out, source = Record(), None, None
    try:
        if ns.out:
            check_output_path(ns.out, "--out")
        if ns.report:
            check_report_path(ns.report)
        if not (ns.offline or ns.no_spawn) and shutil.which(NODE_EXECUTABLE) is None:
            raise BagError(f"{NODE_EXECUTABLE} is not on PATH (make setup; source ros2_ws/activate)")
        values = checked_params(ns.params, PROG)
        settings = settings_from(values)
        if ns.params is None:
            threshold = settings.guidance.threshold
            print(f"{PROG}: no --params: default parameters (runway threshold at "
                  f"({threshold.x:g}, {threshold.y:g}) m, course {math.degrees(threshold.course):g} deg); "
                  "pass the params file the flight was flown with", file=sys.stderr)
        source = StateSource(ns.input, ns.topic)
        out = output_bag_for_replay(ns.out, ns.storage) if ns.out else None
        progress = Progress("replay", enabled=not ns.quiet)
        if ns.offline:
            run_offline(source, settings, out, progress, rec)
        else:
            run_live(source, settings, values, ns, out, progress, rec)
    except (BagError, OutputError, ParamError, SpawnError) as err:
        print(f"{PROG}: error: {err}{_kept(out)}", file=sys.stderr)
        return 2
    except LiveError as err:
        print(f"{PROG}: live replay failed: {err}{_kept(out)}", file=sys.stderr)
        return 1
    finally:
        for closing in (out, source):
            if closing is not None:
                closing.close()
    if rec.messages == 0:
        print(f"{PROG}: error: {ns.input}: topic {source.topic.name} has no messages",
              file=sys.stderr)
        return 2
    return report_and_print(rec, settings, ns, source, out)


def checked_params(path: str | None, prog: str) -> dict[str, Any]:
    """The node's parameter values of a params file ({} for None), unknown names reported as the node does.

    ParamError for a typo under the node's prefixes or a wrong type or range (all of them in one message);
    a warning line on stderr for other unknown names.
    """
    if path is None:
        return {}
    values = load_params_file(path)
    warning = check_names_and_values(values, path)
    if warning:
        print(f"{prog}: warning: {warning}", file=sys.stderr)
    return values


def _kept(out: OutputBag | None) -> str:
    """What the output bag keeps after an error (it is closed properly in any case)."""
    if out is None:
        return ""
    counts = ", ".join(f"{k} {v}" for k, v in out.counts.items())
    return f" (output bag {out.path} closed with what was written: {counts})"


def report_and_print(rec: Record, settings: Settings, ns: argparse.Namespace, source: StateSource,
                     out: OutputBag | None) -> int:
    """The optional PNG report, then the summary (text or JSON) in any case; the exit code (2: no report)."""
    summary = summarize(rec, "offline" if ns.offline else "live", str(ns.input), source.topic.name)
    summary["storage"] = source.info.storage
    if out is not None:
        summary["output"] = {"path": str(out.path), "counts": dict(out.counts)}
    error = ""
    if ns.report:
        try:
            replay_report(rec, settings.guidance, ns.report, f"replay of {Path(ns.input).name} ({summary['mode']})")
            summary["report"] = ns.report
        except Exception as err:  # noqa: BLE001 -- whatever failed, the summary of the whole replay is printed
            error = f"cannot write the report {ns.report}: {type(err).__name__}: {err}"
    if ns.json:
        print(json.dumps(summary, indent=2))
    else:
        print_summary(summary)
    if error:
        sys.stdout.flush()
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    return 0


class LiveError(Exception):
    """The live node did not answer as the lock-step needs (exit code 1)."""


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


# ------------------------------------------------------------------------------ live
class LiveLink:
    """The replay's rclpy node: publishes /clock and states, records the node's outputs."""

    def __init__(self, context: Any, state_type: str, out: OutputBag | None, rec: Record,  # noqa: ANN401
                 namespace: str = "") -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock

        self.node = Node("homotopy_guidance_replay", namespace=namespace or "/", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.out, self.rec, self.clock_ns = out, rec, 0
        self.last_command_ns = -1
        self.path_stamps: list[int] = []
        reliable, latched = qos_profile_reliable(RECORD_DEPTH), qos_profile_latched(RECORD_DEPTH)
        self.clock_pub = self.node.create_publisher(Clock, absolute(namespace, "/clock"), 10)
        is_state = state_type.endswith("AircraftState")
        self.state_pub = self.node.create_publisher(AircraftState if is_state else Odometry,
                                                    "aircraft_state" if is_state else "odom", reliable)
        self._types = {"approach_path": ApproachPath, "bank_command": BankCommand}
        self.node.create_subscription(ApproachPath, "approach_path", lambda m: self._on("approach_path", m), latched,
                                      raw=True)
        self.node.create_subscription(BankCommand, "bank_command", lambda m: self._on("bank_command", m), reliable,
                                      raw=True)
        self.node.create_subscription(DiagnosticArray, absolute(namespace, "/diagnostics"),
                                      lambda m: self._on("/diagnostics", m), reliable, raw=True)

    def _on(self, topic: str, raw: bytes) -> None:
        from rclpy.serialization import deserialize_message

        if self.out is not None:
            self.out.write_raw(topic, self.clock_ns, raw)
        if topic == "/diagnostics":
            return
        msg = deserialize_message(raw, self._types[topic])
        stamp = conversions.stamp_to_ns(msg.header.stamp)
        if topic == "bank_command":
            self.last_command_ns = max(self.last_command_ns, stamp)
            self.rec.commands.append((stamp * 1e-9, msg.bank_angle, msg.status))
        else:
            self.path_stamps.append(stamp)
            self.rec.paths.append(msg)
            self.rec.plans.append(conversions.plan_of_message(msg))

    def publish_clock(self, t_ns: int) -> None:
        """/clock = t_ns (and the bag time of what is recorded from now on)."""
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
        """Destroy the replay's node."""
        self.executor.shutdown()
        self.node.destroy_node()


def _stamp_ns(p: Plan) -> int:
    return conversions.stamp_to_ns(conversions.to_stamp(max(p.stamp, 0.0)))


class LockStep:
    """The live protocol of the module docstring, step by step, against a mirror Guidance."""

    def __init__(self, link: LiveLink, settings: Settings, proc: Any, timeout: float,  # noqa: ANN401
                 note: Callable[[str], None] | None = None) -> None:
        self.link, self.proc, self.timeout = link, proc, timeout
        self.expected: list[Any] = []
        """The mirror's approach_path messages: what the node must publish."""
        guidance = build_guidance(settings, note)

        def expect(p: Plan, now: float) -> None:
            self.expected.append(conversions.approach_path(p, guidance.plan_in_force))

        self.mirror = Schedule(guidance, settings.command_rate, expect)
        self.rate = settings.command_rate
        self.prev_ns: int | None = None

    def verify(self) -> None:
        """LiveError unless the node published exactly the mirror's plans (same count, arrays within 1e-9)."""
        diff = plans_equal(self.link.rec.paths, self.expected)
        if diff:
            raise LiveError(f"the node's plans differ from the replay's mirror: {diff}")

    def wait_ready(self) -> None:
        """Node up: it subscribes to the states and answers the first /clock with a command."""
        link = self.link
        if not link.spin_until(lambda: link.state_pub.get_subscription_count() > 0, self.timeout, self.proc):
            raise LiveError(f"no homotopy_guidance node subscribed to {link.state_pub.topic_name} "
                            f"within {self.timeout:g} s")

    def preroll(self, t0_ns: int) -> None:
        """Start the node's clock (and command timer) on the command grid before the first sample.

        The node starts its command timer on activation, one period after its clock: a node
        that saw the first pre-roll /clock before it was active ticks first one grid point
        later. So while no command comes, the clock steps along the grid every
        PREROLL_STEP_WAIT, staying before the first sample.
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

    def step(self, t_ns: int, raw: bytes, sample: StateSample | str) -> str:
        """One sample through the protocol; returns the mirror's rejection reason ('' if accepted)."""
        if self.mirror.guidance.due(t_ns * 1e-9) is not None:
            # The latest sample becomes due by time alone at this clock step: the node must have
            # taken it (and every one before) before its clock moves, or it would plan an older one.
            self.link.spin_until(lambda: False, SETTLE)
        self._advance_clock(t_ns)
        expected = self.mirror.clock(t_ns)
        if expected is not None:
            self._wait_plan(expected, "became due when the clock moved")
        self.link.state_pub.publish(raw)
        reason, expected = self.mirror.sample(t_ns, sample)
        if expected is not None:
            self._wait_plan(expected, "of a new sample")
        self.prev_ns = t_ns
        return reason

    def _advance_clock(self, t_ns: int) -> None:
        """Publish /clock until the node's command timer shows it is at t_ns (if a tick falls in the step)."""
        link = self.link
        first = self.prev_ns is None
        tick = first or math.floor(t_ns * 1e-9 * self.rate) > math.floor(self.prev_ns * 1e-9 * self.rate)
        deadline = time.monotonic() + (self.timeout if first else 0.25)
        while True:
            link.publish_clock(t_ns)
            if link.spin_until(lambda: link.last_command_ns >= t_ns, 0.05 if tick else 0.002, self.proc):
                return
            if not tick or time.monotonic() > deadline:
                if first:
                    raise LiveError(f"the node published no bank_command after /clock {t_ns * 1e-9:.3f} s "
                                    f"within {self.timeout:g} s (not active? use_sim_time not set?)")
                return

    def _wait_plan(self, expected: Plan, why: str) -> None:
        want = _stamp_ns(expected)
        link = self.link
        if not link.spin_until(lambda: want in link.path_stamps, self.timeout, self.proc):
            raise LiveError(f"no approach_path for the sample stamped {expected.stamp:.3f} s ({why}) within "
                            f"{self.timeout:g} s; the node's planning differs from the replay's mirror")
        link.path_stamps.remove(want)


def run_live(source: StateSource, settings: Settings, values: dict[str, Any], ns: argparse.Namespace,
             out: OutputBag | None, progress: Callable[[int, int], None] | None = None,
             rec: Record | None = None) -> Record:
    """Lock-step replay through a live node (spawned with parameter ``values``, DDS-isolated, unless ``--no-spawn``)."""
    import tempfile

    import rclpy

    proc, namespace = None, ns.namespace
    if not ns.no_spawn:
        isolate_dds(TOOL_DOMAINS)
        namespace = namespace or unique_namespace("hg_replay")
        params = write_params_file(values, Path(tempfile.mkdtemp()) / "params.yaml") if values else None
        proc = spawn_node(str(params) if params else None, namespace)
    context = rclpy.Context()
    rclpy.init(context=context)
    rec = rec if rec is not None else Record()
    link = LiveLink(context, source.topic.msgtype, out, rec, namespace)
    try:
        lock = LockStep(link, settings, proc, ns.timeout, getattr(progress, "note", None))
        _drive(lock, source, rec, ns.rate, progress)
        link.spin_until(lambda: False, 0.2)  # the last commands and diagnostics
        lock.verify()
    except LiveError as err:
        log = stop_node(proc) if proc is not None else ""
        proc = None
        raise LiveError(f"{err}{chr(10) + 'node output:' + chr(10) + log[-3000:] if log else ''}") from err
    finally:
        link.close()
        rclpy.shutdown(context=context)
        if proc is not None:
            stop_node(proc)
    return rec


def _drive(lock: LockStep, source: Any, rec: Record, rate: float,  # noqa: ANN401
           progress: Callable[[int, int], None] | None) -> None:
    lock.wait_ready()
    start_real, t0 = time.monotonic(), None
    for t_ns, sample, raw in source:
        if t0 is None:
            t0 = t_ns
            lock.preroll(t0)
        if rate > 0.0:
            lag = (t_ns - t0) * 1e-9 / rate - (time.monotonic() - start_real)
            if lag > 0.0:
                lock.link.spin_until(lambda: False, lag)
        reason = lock.step(t_ns, raw, sample)
        rec.messages += 1
        if reason:
            rec.rejected += 1
        else:
            rec.states.append(sample)
        if progress is not None:
            progress(rec.messages, len(source))


# ------------------------------------------------------------------------------ report
def replay_report(rec: Record, cfg: Any, path: str | Path, title: str) -> None:
    """PNG: track and plans over the runway (ENU), and bank command vs time."""
    bank = []
    if rec.commands:
        t = np.array([c[0] for c in rec.commands])
        bank.append(("bank command", t - t[0], np.array([c[1] for c in rec.commands]), {"color": "tab:orange"}))
    flight_figure(path, cfg, rec.states, rec.plans, title, bank, "bank command")


if __name__ == "__main__":
    sys.exit(main())
