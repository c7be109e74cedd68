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
what was written. Unknown parameter names in ``--params`` are named in a warning on stderr (the
node ignores them too). If the report figure cannot be written after the replay, the summary is
still printed, then the error (exit code 2). Exit code 1: the live node failed or diverged.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import os
import shutil
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from homotopy_guidance.bags import (
    BagError,
    OutputBag,
    StateSource,
    output_bag_for_replay,
)
from homotopy_guidance.planner import (
    Command,
    Guidance,
    Plan,
    Planner,
    StateSample,
    Status,
)
from homotopy_guidance.processes import TOOL_DOMAINS, isolate_dds

NS = 1_000_000_000
SETTLE = 0.03
"""Live: real seconds given to the node to take the samples in flight before a time-triggered replan."""
PREROLL_STEP_WAIT = 0.5
"""Live: real seconds without a command before the pre-roll clock moves to the next grid point."""


# ------------------------------------------------------------------------------ parameters
def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested ROS parameter dicts -> dotted names."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def params_from_file(path: str | Path | None) -> dict[str, Any]:
    """Parameter values of ``homotopy_guidance`` (or ``/**``) in a ROS 2 params file; {} for None."""
    if path is None:
        return {}
    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as err:
        raise BagError(f"cannot read the params file {path}: {err}") from err
    values: dict[str, Any] = {}
    for node_name in ("/**", "homotopy_guidance", "/homotopy_guidance"):
        section = data.get(node_name, {}) if isinstance(data, dict) else {}
        values.update(flatten(section.get("ros__parameters", {}) if isinstance(section, dict) else {}))
    if not values:
        raise BagError(f"{path}: no homotopy_guidance ros__parameters")
    return values


NODE_EXECUTABLE = "homotopy_guidance_node"
"""The console script a live replay (or the sim) spawns."""
ROS_PARAMS = ("use_sim_time",)
"""Parameters every ROS node has: known, but set by the tools themselves (the node runs on sim time)."""


def param_problem(p: Any, value: Any) -> str:  # noqa: ANN401
    """Why ``value`` cannot be node parameter ``p``, or ''.

    The node's rules: the type of the declared default (an integer is fine for a double, nothing
    else converts, as ROS parameters are strictly typed) and the descriptor's range.
    """
    default = p.default
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, bool):
        ok, kind = isinstance(value, bool), "a boolean (true or false)"
    elif isinstance(default, int):
        ok, kind = number and isinstance(value, int), "an integer"
    elif isinstance(default, float):
        ok, kind = number, "a number"
    else:
        ok, kind = isinstance(value, str), "a string"
    if not ok:
        return f"{p.name} must be {kind}, not {value!r} ({type(value).__name__})"
    if p.low is not None and not p.low <= value <= p.high:
        return f"{p.name} = {value!r} is out of the node's range [{p.low:g}, {p.high:g}]"
    return ""


def unknown_params(values: Mapping[str, Any]) -> list[str]:
    """Names in ``values`` that are no parameter of the node, each with the likely meant one if any."""
    from homotopy_guidance.node import PARAM_BY_NAME

    unknown = []
    for name in sorted(set(values) - set(PARAM_BY_NAME) - set(ROS_PARAMS)):
        close = difflib.get_close_matches(name, list(PARAM_BY_NAME), n=1)
        unknown.append(f"{name} (did you mean {close[0]}?)" if close else name)
    return unknown


def warn_unknown_params(values: Mapping[str, Any], source: str | Path, prog: str) -> None:
    """One warning line on stderr naming the unknown parameter names of ``source``, if any."""
    unknown = unknown_params(values)
    if unknown:
        print(f"{prog}: warning: {source}: unknown parameter name(s), ignored: {', '.join(unknown)}",
              file=sys.stderr)


def settings_from(values: Mapping[str, Any]) -> Any:  # noqa: ANN401
    """The node's validated Settings from parameter overrides on top of the node's defaults.

    BagError (exit code 2) for a value of the wrong type or out of range (:func:`param_problem`)
    and for an inconsistent set; unknown names are ignored (see :func:`unknown_params`).
    """
    from homotopy_guidance.node import PARAM_BY_NAME, PARAMS, Settings

    merged = {p.name: p.default for p in PARAMS}
    problems = []
    for name, value in values.items():
        if name in PARAM_BY_NAME and name not in ROS_PARAMS:
            p = PARAM_BY_NAME[name]
            problem = param_problem(p, value)
            if problem:
                problems.append(problem)
            else:
                merged[name] = float(value) if isinstance(p.default, float) else value
    if problems:
        raise BagError(f"invalid parameters: {'; '.join(problems)}")
    try:
        settings = Settings.from_values(merged)
        reason = settings.invalid_reason()
    except (TypeError, ValueError) as err:
        reason = str(err)
    if reason:
        raise BagError(f"invalid parameters: {reason}")
    return settings


def node_params_file(values: Mapping[str, Any], path: str | Path) -> Path:
    """A clean ROS 2 params file for the node: known names only, typed like the node's defaults."""
    from homotopy_guidance.node import PARAMS

    typed: dict[str, Any] = {}
    for p in PARAMS:
        if p.name in values and p.name != "autostart":
            v = values[p.name]
            typed[p.name] = float(v) if isinstance(p.default, float) else int(v) if isinstance(p.default, int) \
                and not isinstance(p.default, bool) else v
    path = Path(path)
    # "/**": whatever namespace the node is started in (node_remaps)
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": typed}}, sort_keys=True))
    return path


def new_guidance(settings: Any, note: Callable[[str], None] | None = None) -> Guidance:  # noqa: ANN401
    """The Guidance the node builds in on_configure (planner warmed up; ``note`` told before, it may take a while)."""
    planner = Planner(settings.guidance)
    if note is not None:
        note("compiling/loading the solver (numba; up to ~20 s on a cold cache) ...")
    planner.warm_up()
    return Guidance(planner, settings.replan_period, settings.input_timeout)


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
def run_offline(source: Any, settings: Any, out: OutputBag | None = None,  # noqa: ANN401
                progress: Callable[[int, int], None] | None = None, rec: Record | None = None) -> Record:
    """Feed ``(t_ns, sample, raw)`` items in bag time through Guidance (no DDS); outputs into ``out``."""
    from homotopy_guidance import conversions

    guidance, rec = new_guidance(settings, getattr(progress, "note", None)), rec if rec is not None else Record()
    frame, name = settings.guidance.frame_id, "homotopy_guidance"

    def on_plan(p: Plan, now: float) -> None:
        msg = conversions.approach_path(p, guidance.plan_in_force)
        rec.plans.append(p)
        rec.paths.append(msg)
        t_ns = round(now * NS)
        _write(out, "approach_path", t_ns, msg)
        _write(out, "/diagnostics", t_ns, _diagnostics(conversions, name, guidance, now))

    schedule = Schedule(guidance, settings.command_rate, on_plan)
    for t_ns, sample, _ in source:
        for tick in schedule.ticks(t_ns):
            _offline_command(guidance, rec, out, tick, frame)
        schedule.clock(t_ns)
        reason, _ = schedule.sample(t_ns, sample)
        rec.messages += 1
        if reason:
            rec.rejected += 1
            _write(out, "/diagnostics", t_ns, _diagnostics(conversions, name, guidance, t_ns * 1e-9))
        else:
            rec.states.append(sample)
        if progress is not None:
            progress(rec.messages, len(source))
    return rec


def _offline_command(guidance: Guidance, rec: Record, out: OutputBag | None, tick_ns: int, frame: str) -> None:
    from homotopy_guidance import conversions

    now = tick_ns * 1e-9
    cmd: Command = guidance.command(now)
    rec.commands.append((now, cmd.bank_angle, int(cmd.status)))
    _write(out, "bank_command", tick_ns, conversions.bank_command(cmd, conversions.to_stamp(now), frame))


def _diagnostics(conversions: Any, name: str, g: Guidance, now: float) -> Any:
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
        values = params_from_file(ns.params)
        warn_unknown_params(values, ns.params, "homotopy_guidance_replay")
        settings = settings_from(values)
        if ns.params is None:
            g = settings.guidance
            print(f"homotopy_guidance_replay: no --params: default parameters (runway threshold at "
                  f"({g.runway_x:g}, {g.runway_y:g}) m, course {math.degrees(g.runway_course):g} deg); "
                  "pass the params file the flight was flown with", file=sys.stderr)
        source = StateSource(ns.input, ns.topic)
        out = output_bag_for_replay(ns.out, ns.storage) if ns.out else None
        progress = Progress("replay", enabled=not ns.quiet)
        if ns.offline:
            run_offline(source, settings, out, progress, rec)
        else:
            run_live(source, settings, ns, out, progress, rec)
    except BagError as err:
        print(f"homotopy_guidance_replay: error: {err}{_kept(out)}", file=sys.stderr)
        return 2
    except LiveError as err:
        print(f"homotopy_guidance_replay: live replay failed: {err}{_kept(out)}", file=sys.stderr)
        return 1
    finally:
        for closing in (out, source):
            if closing is not None:
                closing.close()
    if rec.messages == 0:
        print(f"homotopy_guidance_replay: error: {ns.input}: topic {source.topic.name} has no messages",
              file=sys.stderr)
        return 2
    return report_and_print(rec, settings, ns, source, out)


def check_output_path(path: str | Path, option: str, overwrite: bool = False) -> None:
    """BagError (exit code 2) unless ``path`` can be written, before the work that makes it starts.

    It must not exist (unless ``overwrite``; then it must not be a directory), and its nearest
    existing ancestor must be a writable directory (the missing ones are created when writing).
    """
    p = Path(path)
    try:
        if p.exists() or p.is_symlink():
            if not overwrite:
                raise BagError(f"{option} {p} exists already; not overwriting it")
            if p.is_dir():
                raise BagError(f"{option} {p} is a directory")
        parent = p.absolute().parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise BagError(f"{option} {p} cannot be created: {parent} is not a directory")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise BagError(f"{option} {p} cannot be created: {parent} is not writable")
    except OSError as err:
        raise BagError(f"{option} {p} cannot be created: {err}") from err


def check_report_path(path: str | Path, option: str = "--report") -> None:
    """BagError unless ``path`` can take the report figure (an existing file is replaced)."""
    from homotopy_core.figures import figure_format_error

    check_output_path(path, option, overwrite=True)
    reason = figure_format_error(path)
    if reason:
        raise BagError(f"{option}: {reason}")


def _kept(out: OutputBag | None) -> str:
    """What the output bag keeps after an error (it is closed properly in any case)."""
    if out is None:
        return ""
    counts = ", ".join(f"{k} {v}" for k, v in out.counts.items())
    return f" (output bag {out.path} closed with what was written: {counts})"


def report_and_print(rec: Record, settings: Any, ns: argparse.Namespace, source: StateSource,  # noqa: ANN401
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
        print(f"homotopy_guidance_replay: error: {error}", file=sys.stderr)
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
        for name in ("arc_length", "x", "y", "heading", "curvature", "curvature_rate", "bank_angle"):
            u, v = np.asarray(getattr(x, name), float), np.asarray(getattr(y, name), float)
            if u.shape != v.shape or (u.size and float(np.max(np.abs(u - v))) > tol):
                return f"plan {i}: {name} differs"
    return ""


# ------------------------------------------------------------------------------ live
def unique_namespace(prefix: str) -> str:
    """A ROS namespace no other process uses (the second layer of isolation, after the domain)."""
    import uuid

    return f"/{prefix}_{uuid.uuid4().hex[:10]}"


def node_remaps(namespace: str) -> list[str]:
    """--ros-args that put every topic of the node, /clock and /diagnostics included, under ``namespace``.

    A private DDS domain alone is not enough on a shared machine: ids are picked from small
    ranges, and a stray node in the same domain would answer our states and read our /clock.
    """
    if not namespace:
        return []
    return ["-r", f"__ns:={namespace}", "-r", f"/clock:={namespace}/clock", "-r",
            f"/diagnostics:={namespace}/diagnostics"]


def absolute(namespace: str, topic: str) -> str:
    """``/clock`` or ``/diagnostics`` as remapped by :func:`node_remaps`."""
    return f"{namespace}{topic}" if namespace else topic


def spawn_node(params_file: str | None, namespace: str = "", log_path: Path | None = None) -> Any:  # noqa: ANN401
    """Start ``homotopy_guidance_node`` with ``use_sim_time:=true`` (output to ``log_path`` or a temp file)."""
    import subprocess
    import tempfile

    exe = shutil.which(NODE_EXECUTABLE)
    if exe is None:
        raise LiveError(f"{NODE_EXECUTABLE} is not on PATH (make setup; source ros2_ws/activate)")
    argv = [exe, "--ros-args", "-p", "use_sim_time:=true", *node_remaps(namespace)]
    if params_file:
        argv += ["--params-file", str(params_file)]
    log = open(log_path, "wb") if log_path else tempfile.TemporaryFile()  # noqa: SIM115 -- closed by stop_node
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                            env=dict(os.environ), start_new_session=True)
    proc.log = log  # type: ignore[attr-defined]
    return proc


def stop_node(proc: Any) -> str:
    """SIGINT, then harder; returns the node's output (for error messages)."""
    from homotopy_guidance.processes import stop_process_group

    stop_process_group(proc)
    proc.log.flush()
    proc.log.seek(0)
    text = proc.log.read().decode(errors="replace")
    proc.log.close()
    return text


class LiveLink:
    """The replay's rclpy node: publishes /clock and states, records the node's outputs."""

    def __init__(self, context: Any, state_type: str, out: OutputBag | None, rec: Record,  # noqa: ANN401
                 namespace: str = "") -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        self.node = Node("homotopy_guidance_replay", namespace=namespace or "/", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.out, self.rec, self.clock_ns = out, rec, 0
        self.last_command_ns = -1
        self.path_stamps: list[int] = []
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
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
        stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        if topic == "bank_command":
            self.last_command_ns = max(self.last_command_ns, stamp)
            self.rec.commands.append((stamp * 1e-9, msg.bank_angle, msg.status))
        else:
            self.path_stamps.append(stamp)
            self.rec.paths.append(msg)
            self.rec.plans.append(plan_of_message(msg))

    def publish_clock(self, t_ns: int) -> None:
        """/clock = t_ns (and the bag time of what is recorded from now on)."""
        from rosgraph_msgs.msg import Clock

        self.clock_ns = t_ns
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, NS)
        self.clock_pub.publish(msg)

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


def plan_of_message(msg: Any) -> Plan:
    """A Plan carrying what an approach_path message says (for the summary and the report)."""
    arrays = {name: np.asarray(getattr(msg, name), float)
              for name in ("arc_length", "x", "y", "heading", "curvature", "curvature_rate", "bank_angle")}
    return Plan(status=Status(msg.status), message=msg.message, frame_id=msg.header.frame_id,
                stamp=msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, downrange=msg.downrange,
                cost=msg.cost, residual_norm=msg.residual_norm, linear_solves=msg.linear_solves,
                solve_time=msg.solve_time, turn_direction=msg.turn_direction, **arrays)


def _stamp_ns(p: Plan) -> int:
    from homotopy_guidance import conversions

    t = conversions.to_stamp(max(p.stamp, 0.0))
    return t.sec * NS + t.nanosec


class LockStep:
    """The live protocol of the module docstring, step by step, against a mirror Guidance."""

    def __init__(self, link: LiveLink, settings: Any, proc: Any, timeout: float,  # noqa: ANN401
                 note: Callable[[str], None] | None = None) -> None:
        from homotopy_guidance import conversions

        self.link, self.proc, self.timeout = link, proc, timeout
        self.expected: list[Any] = []
        """The mirror's approach_path messages: what the node must publish."""
        guidance = new_guidance(settings, note)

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


def run_live(source: Any, settings: Any, ns: argparse.Namespace, out: OutputBag | None,
             progress: Callable[[int, int], None] | None = None, rec: Record | None = None) -> Record:
    """Lock-step replay through a live node (spawned, DDS-isolated, unless ``--no-spawn``)."""
    import tempfile

    import rclpy

    proc, namespace = None, ns.namespace
    if not ns.no_spawn:
        isolate_dds(TOOL_DOMAINS)
        namespace = namespace or unique_namespace("hg_replay")
        values = params_from_file(ns.params)
        params = node_params_file(values, Path(tempfile.mkdtemp()) / "params.yaml") if values else None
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
def draw_runway(ax: Any, cfg: Any, scale: float) -> None:
    """Threshold marker and an arrow along the landing course."""
    c, n = math.cos(cfg.runway_course), math.sin(cfg.runway_course)
    ax.plot([cfg.runway_x, cfg.runway_x + 0.25 * scale * c], [cfg.runway_y, cfg.runway_y + 0.25 * scale * n],
            color="0.3", linewidth=5, solid_capstyle="butt", label="runway")
    ax.plot([cfg.runway_x - 0.04 * scale * n, cfg.runway_x + 0.04 * scale * n],
            [cfg.runway_y + 0.04 * scale * c, cfg.runway_y - 0.04 * scale * c], color="red", linewidth=2,
            label="threshold")
    ax.annotate("", xy=(cfg.runway_x + 0.2 * scale * c, cfg.runway_y + 0.2 * scale * n),
                xytext=(cfg.runway_x - 0.12 * scale * c, cfg.runway_y - 0.12 * scale * n),
                arrowprops={"arrowstyle": "->", "color": "red", "linewidth": 1.5})


def plot_plans(ax: Any, plans: list[Plan], states: list[StateSample]) -> None:
    """The aircraft track and every plan in force (the latest bold)."""
    shown = [p for p in plans if p.ok and len(p.x)]
    for i, p in enumerate(shown):
        last = i == len(shown) - 1
        ax.plot(p.x, p.y, color="tab:blue", alpha=0.9 if last else 0.25, linewidth=1.6 if last else 0.8,
                label="plan (latest)" if last else ("plans" if i == 0 else None))
    if states:
        ax.plot([s.x for s in states], [s.y for s in states], color="black", linewidth=1.2, label="track")
        ax.plot(states[0].x, states[0].y, "o", color="black", markersize=4)


def replay_report(rec: Record, cfg: Any, path: str | Path, title: str) -> None:
    """PNG: track and plans over the runway (ENU), and bank command vs time."""
    bank = []
    if rec.commands:
        t = np.array([c[0] for c in rec.commands])
        bank.append(("bank command", t - t[0], np.array([c[1] for c in rec.commands]), {"color": "tab:orange"}))
    flight_figure(path, cfg, rec.states, rec.plans, title, bank, "bank command")


BankLine = tuple[str, np.ndarray, np.ndarray, dict[str, Any]]
"""(label, time [s], bank [rad], matplotlib line options) of one bank-angle series."""


def flight_figure(path: str | Path, cfg: Any, states: list[StateSample], plans: list[Plan],  # noqa: ANN401
                  title: str, bank: list[BankLine], bank_title: str) -> None:
    """PNG of a flight: track and plans over the runway (ENU, left), bank angles vs time (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1.2, 1]})
    xs = [s.x for s in states] + [cfg.runway_x]
    ys = [s.y for s in states] + [cfg.runway_y]
    plot_plans(ax, plans, states)
    draw_runway(ax, cfg, max(max(xs) - min(xs), max(ys) - min(ys), 500.0))
    ax.set(xlabel="east [m]", ylabel="north [m]", title=title, aspect="equal")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    for label, t, phi, style in bank:
        bx.plot(t, np.degrees(phi), label=label, **style)
    limit = math.degrees(cfg.max_bank)
    bx.axhline(limit, color="red", linestyle="--", linewidth=0.8, label="limits.max_bank")
    bx.axhline(-limit, color="red", linestyle="--", linewidth=0.8)
    bx.set(xlabel="time [s]", ylabel="bank [deg] (right wing down +)", title=bank_title)
    bx.grid(True, alpha=0.3)
    bx.legend(loc="best", fontsize=8)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
