"""Replay recorded aircraft states through the guidance, offline or through the live node over DDS.

``homotopy_guidance_replay INPUT_BAG [--out OUTPUT_BAG] [--rate R] [--offline] [--no-spawn]
[--json] [--report FILE.png] [--params FILE.yaml] [--topic NAME] [--storage mcap|sqlite3] [--quiet]``

Both modes drive :class:`homotopy_guidance.planner.Guidance` with one and the same sequence of
calls (:class:`homotopy_guidance.lockstep.Schedule`), so for the same input bag and parameters they
make the same plans (the tests check count, statuses, stamps and arrays within 1e-9):

* The clock takes the bag times ``t_k`` of the messages, in order (``/clock`` in live mode).
* When the clock has moved to ``t_k`` the planner looks at the latest sample: ``due(t_k)`` ->
  ``plan`` (the sample before may have become due because ``replan_period`` elapsed). Then
  sample ``k`` is accepted at ``t_k`` (``accept``, or ``reject`` for an Odometry the node's
  conversion refuses) and ``due(t_k)`` -> ``plan`` again.
* Bank commands: offline at the node's ``command_rate`` on the bag-time grid; live, whatever the
  node's command timer publishes on sim time.
* The bag's ``wind`` estimates (if any) are taken before the clock step to the first sample at or
  after them, at the clock before it (``accept_wind``, then ``due`` -> ``plan``), as the sim gives
  them to the node.

Offline (``--offline``) these calls are made directly, no DDS. Live, the replay publishes
``/clock`` and the recorded messages (their CDR bytes, unchanged) to ``homotopy_guidance_node``
(spawned with ``use_sim_time:=true`` in a DDS domain of its own, or a running one with
``--no-spawn``) in lock-step with a mirror ``Guidance`` (:mod:`homotopy_guidance.lockstep`, the
protocol the sim uses too): before the first sample a pre-roll starts the node's clock on the
command grid (up to 0.5 s of bag time earlier) and waits for its first ``bank_command``; then each
sample is one step (``/clock``, the plan that became due by time, the sample, the plan it caused),
giving the node ``SETTLE`` real seconds before a time-triggered replan to take the samples in
flight (the one timing assumption). The node's command timer wakes its planning worker when a plan
is due, so a time-triggered replan costs the solve, not the worker's 0.5 s idle wake-up. The replay
stops with exit code 1 when the node does not publish a plan the mirror made, and at the end it
checks that the node's plans are the mirror's (count, statuses, stamps, arrays within 1e-9).
``--rate R`` caps the pace at R x real time (default 0: as fast as the lock-step allows; 1: real
time). Every ``approach_path``, ``bank_command`` and ``/diagnostics`` message the node publishes is
recorded into OUTPUT_BAG (bag time = sim time); offline, the same three topics are written with the
node's own conversions. OUTPUT_BAG is a bag directory in rosbag2's layout, as ``ros2 bag record -o
OUTPUT_BAG`` makes it: ``--out /tmp/run1`` writes ``/tmp/run1/run1_0.mcap`` (``run1_0.db3`` with
``--storage sqlite3``) and ``/tmp/run1/metadata.yaml``; it must not exist yet.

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
import math
import shutil
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from homotopy_guidance import conversions
from homotopy_guidance.bags import BagError, OutputBag, StateSource, output_bag_for_replay
from homotopy_guidance.config import Settings, settings_from
from homotopy_guidance.flight_figure import flight_figure
from homotopy_guidance.guidance import Guidance, build_guidance
from homotopy_guidance.lockstep import NS, Link, LiveError, LockStep, Schedule, live_link
from homotopy_guidance.outputs import OutputError, check_output_path, check_report_path, print_outcome
from homotopy_guidance.params import ParamError, check_names_and_values, load_params_file
from homotopy_guidance.planner import Command, Plan, StateSample
from homotopy_guidance.processes import NODE_EXECUTABLE, SpawnError

PROG = "homotopy_guidance_replay"


# ------------------------------------------------------------------------------ the record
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

    schedule, winds, clock_ns = Schedule(guidance, settings.command_rate, on_plan), list(source.winds), None
    for t_ns, sample, _ in source:
        while winds and winds[0][0] <= t_ns:  # taken at the clock before the sample's (as the sim gives them)
            schedule.wind(t_ns if clock_ns is None else clock_ns, winds.pop(0)[1])
        for tick in schedule.ticks(t_ns):
            _offline_command(guidance, rec, out, tick, frame)
        schedule.clock(t_ns)
        clock_ns = t_ns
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


def _diagnostics(name: str, g: Guidance, now: float) -> Any:
    return conversions.diagnostics(name, conversions.to_stamp(now), g.command(now, commit=False), g.last_attempt,
                                   g.input_age(now), g.rejections, g.last_rejection, *g.diagnostic_values(now))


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
    if "output" in s:
        counts = ", ".join(f"{topic} {n}" for topic, n in s["output"]["counts"].items())
        print(f"  output bag      {s['output']['path']} ({Path(s['output']['storage_file']).name}, metadata.yaml): "
              f"{counts}")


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
    p.add_argument("--out", metavar="OUTPUT_BAG",
                   help="output bag of approach_path, bank_command, /diagnostics: a rosbag2 directory, as ros2 bag "
                   "record -o (--out /tmp/run1 writes /tmp/run1/run1_0.mcap and /tmp/run1/metadata.yaml; must not "
                   "exist)")
    p.add_argument("--rate", type=float, default=0.0, help="live pace, x real time (default 0: as fast as the "
                   "lock-step allows; 1: real time)")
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
        summary["output"] = {"path": str(out.path), "storage_file": str(out.storage_file), "counts": dict(out.counts)}
    error = ""
    if ns.report:
        try:
            replay_report(rec, settings.guidance, ns.report, f"replay of {Path(ns.input).name} ({summary['mode']})")
            summary["report"] = ns.report
        except Exception as err:
            error = f"cannot write the report {ns.report}: {type(err).__name__}: {err}"
    return 2 if print_outcome(summary, ns.json, print_summary, PROG, [error] if error else []) else 0


def run_live(source: StateSource, settings: Settings, values: dict[str, Any], ns: argparse.Namespace,
             out: OutputBag | None, progress: Callable[[int, int], None] | None = None,
             rec: Record | None = None) -> Record:
    """Lock-step replay through a live node (spawned with parameter ``values``, DDS-isolated, unless ``--no-spawn``)."""
    rec = rec if rec is not None else Record()
    with live_link(source.topic.msgtype, spawn=not ns.no_spawn, namespace=ns.namespace, prefix="hg_replay",
                   values=values or None, recorder=None if out is None else out.write_raw) as (link, proc):
        try:
            lock = LockStep(link, settings, proc, ns.timeout, getattr(progress, "note", None))
            _drive(lock, source, rec, ns.rate, progress)
            link.spin_until(lambda: False, 0.2)  # the last commands and diagnostics
            lock.verify()
        finally:
            _collect(link, rec)
    return rec


def _collect(link: Link, rec: Record) -> None:
    """The node's plans and commands as the link received them, into the record."""
    rec.paths.extend(link.paths)
    rec.plans.extend(conversions.plan_of_message(m) for m in link.paths)
    rec.commands.extend((conversions.to_seconds(m.header.stamp), m.bank_angle, m.status) for m in link.commands)


def _drive(lock: LockStep, source: Any, rec: Record, rate: float,
           progress: Callable[[int, int], None] | None) -> None:
    lock.wait_ready()
    start_real, t0 = time.monotonic(), None
    for t_ns, sample, raw in source:
        if t0 is None:
            t0, winds = t_ns, list(source.winds)
            lock.preroll(t0)
        if rate > 0.0:
            lag = (t_ns - t0) * 1e-9 / rate - (time.monotonic() - start_real)
            if lag > 0.0:
                lock.link.spin_until(lambda: False, lag)
        while winds and winds[0][0] <= t_ns:  # before the clock step, as the sim gives them
            _, wind, wind_raw = winds.pop(0)
            lock.wind(wind_raw, wind)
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
