"""Closed-loop simulation: a point-mass aircraft flying the guidance node's bank commands over DDS.

``homotopy_guidance_sim [--scenario NAME | --x X --y Y --heading H --airspeed V --altitude Z]
[--json] [--report FILE.png] [--record BAG] [--speed K] [--no-spawn] [--quiet]``

The aircraft is a model behind :class:`homotopy_guidance.aircraft.Aircraft`: the point mass
(:class:`~homotopy_guidance.aircraft.PointMass`, seed Eq. 1-6, gliding at the guidance's glide
ratio when the guidance plans a glide) by default. It is advanced every ``DT`` with the latest
bank command held. The aircraft has no bank limiter of its own: the bar "bank within the bank
limit" is checked on the bank actually flown.

Time: the simulator owns the clock. It publishes ``/clock`` every step and runs the guidance node
with ``use_sim_time:=true``, pacing the steps at ``--speed`` x real time (so a 100 s approach at
speed 10 takes about 10 s). At every tick of the node's command rate the sim waits (up to
``COMMAND_WAIT`` real seconds) for the node's ``bank_command`` of that tick, so a loaded machine
slows the sim down instead of starving the aircraft of commands; a command that does not come
within that wait is counted (``missed_commands`` of the result) and the last one is held. Before
the first step it holds the clock at ``T0``, publishing the initial state, until the node has
published its first plan (the start-up of the node, numba compilation included, is not part of
the flight). After that
the planning runs free: a plan arrives when the node has computed it, ``speed`` times later in
sim time than in a real flight, a conservative handicap for the loop.

The flight ends when the aircraft crosses the runway threshold line (runway-frame x from < 0 to
>= 0; the values there are interpolated between the two steps) or after a time limit. The result:
lateral error (runway-frame y) and heading error at the threshold, maximum |bank| (flown and
commanded), replans, plan statuses and solve times.

Exit codes: 0 the bar is met, 1 it is not, 2 errors: a bad scenario or command line (wrong
parameter types or ranges, as the replay's ``--params``), a ``--record`` that exists already or
an output path that cannot be created (checked before the flight), no ``homotopy_guidance_node``
on PATH, a node that fails, or a report/record that cannot be written after the flight (the
result is printed first). Progress goes to stderr (unless ``--quiet``): a line while the node
starts (it compiles/loads the solver) and the simulated time at most every ``PROGRESS_PERIOD``
real seconds.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from homotopy_guidance import conversions
from homotopy_guidance.aircraft import Aircraft, Environment, FlightState, InitialState, PointMass
from homotopy_guidance.bags import AIRCRAFT_STATE, OutputBag, qos
from homotopy_guidance.flight_figure import flight_figure
from homotopy_guidance.frames import RunwayFrame, wrap_angle
from homotopy_guidance.outputs import OutputError, check_output_path, check_report_path
from homotopy_guidance.planner import StateSample, Status
from homotopy_guidance.processes import (
    TOOL_DOMAINS,
    SpawnError,
    absolute,
    isolate_dds,
    spawn_node,
    stop_node,
    unique_namespace,
)
from homotopy_guidance.scenario import Scenario, ScenarioError, load_scenario, scenario_names

DT = 0.02
"""Integration and /clock step (s of sim time)."""
STATE_RATE = 10.0
"""aircraft_state publication rate (Hz of sim time)."""
COMMAND_WAIT = 0.5
"""Real seconds the sim waits at each command tick for the node's bank_command of that tick."""
PROGRESS_PERIOD = 5.0
"""Real seconds between two progress lines of a flight on stderr."""
PROG = "homotopy_guidance_sim"
T0 = 10.0
"""Sim time at the start (s); > 0 so the node's clock visibly starts."""
LATERAL_BAR = 10.0
HEADING_BAR_DEG = 2.0
STATUS_NAMES = {s.value: s.name for s in Status}
TURN_NAMES = {-1: "right", 0: "straight", 1: "left"}


class SimError(Exception):
    """A simulation that cannot run (node gone, no plan); CLI exit code 2."""


def sample_of(t: float, s: FlightState, frame_id: str) -> StateSample:
    """The AircraftState content of a flight state at sim time ``t`` (heading wrapped to [-pi, pi))."""
    return StateSample(t, frame_id, s.x, s.y, s.z, float(wrap_angle(s.heading)), s.airspeed, s.bank)


def runway_errors(threshold: RunwayFrame, s: FlightState) -> tuple[float, float, float]:
    """(along, lateral, heading error) in the runway frame (+x landing direction, +y left)."""
    along, lateral = threshold.to_runway(s.x, s.y)
    return float(along), float(lateral), float(wrap_angle(threshold.heading_to_runway(s.heading)))


def threshold_crossing(threshold: RunwayFrame, before: FlightState, after: FlightState,
                       t_before: float, t_after: float) -> dict[str, float] | None:
    """Values interpolated where the step crosses the threshold line (along: < 0 -> >= 0), or None."""
    a0, y0, h0 = runway_errors(threshold, before)
    a1, y1, h1 = runway_errors(threshold, after)
    if not (a0 < 0.0 <= a1):
        return None
    w = -a0 / (a1 - a0)
    heading = h0 + w * float(wrap_angle(h1 - h0))
    return {"t": t_before + w * (t_after - t_before), "lateral_error": y0 + w * (y1 - y0),
            "heading_error": float(wrap_angle(heading)), "altitude": before.z + w * (after.z - before.z)}


# ------------------------------------------------------------------------------ the flight over DDS
@dataclass
class Flight:
    """What happened in one closed-loop flight."""

    scenario: str
    states: list[StateSample] = field(default_factory=list)
    """Published states (10 Hz)."""
    bank: list[tuple[float, float, float]] = field(default_factory=list)
    """(t, bank flown, bank commanded) every step."""
    plans: list[Any] = field(default_factory=list)
    """approach_path messages received (rclpy)."""
    commands: int = 0
    missed_commands: int = 0
    """Command ticks whose bank_command did not arrive within COMMAND_WAIT (the last command was held)."""
    crossing: dict[str, float] | None = None
    end_time: float = 0.0


class SimProgress:
    """Progress on stderr: notes, and the simulated time at most every ``period`` real seconds."""

    def __init__(self, enabled: bool = True, period: float = PROGRESS_PERIOD) -> None:
        self.enabled, self.period = enabled, period
        self._last: float | None = None

    def note(self, text: str) -> None:
        """One line now."""
        if self.enabled:
            print(f"sim: {text}", file=sys.stderr, flush=True)

    def __call__(self, elapsed: float, total: float) -> None:
        """``elapsed`` of about ``total`` seconds simulated (the first call only starts the wall clock)."""
        now = time.monotonic()
        if self._last is None:
            self._last = now
            return
        if self.enabled and now - self._last >= self.period:
            self._last = now
            print(f"sim: {elapsed:.1f} of ~{total:.0f} s simulated", file=sys.stderr, flush=True)


class SimLink:
    """The simulator's rclpy node: /clock and aircraft_state out, bank_command and approach_path in."""

    def __init__(self, context: Any, namespace: str = "") -> None:  # noqa: ANN401
        from homotopy_guidance_msgs.msg import AircraftState, ApproachPath, BankCommand
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock

        from homotopy_guidance.qos import qos_profile_latched, qos_profile_reliable

        self.node = Node("homotopy_guidance_sim", namespace=namespace or "/", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.clock_pub = self.node.create_publisher(Clock, absolute(namespace, "/clock"), 10)
        self.state_pub = self.node.create_publisher(AircraftState, "aircraft_state", qos_profile_reliable())
        self.plans: list[Any] = []
        self.command: Any = None
        self.commands = 0
        self.command_time = -math.inf
        self.node.create_subscription(ApproachPath, "approach_path", self.plans.append, qos_profile_latched(100))
        self.node.create_subscription(BankCommand, "bank_command", self._on_command, qos_profile_reliable())

    def _on_command(self, msg: Any) -> None:  # noqa: ANN401
        self.command = msg
        self.commands += 1
        self.command_time = conversions.to_seconds(msg.header.stamp)

    def wait_command(self, tick: float, timeout: float) -> bool:
        """Spin until the node's command for the tick at ``tick`` (sim time) has arrived."""
        end = time.monotonic() + timeout
        while self.command_time < tick - 1e-6:
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.002)
        return True

    def publish(self, t: float, sample: StateSample | None) -> None:
        """/clock = t, and the state if given."""
        self.clock_pub.publish(conversions.clock(round(t * conversions.NANOSECONDS)))
        if sample is not None:
            self.state_pub.publish(conversions.sample_to_state(sample))

    def spin(self, seconds: float = 0.0) -> None:
        """Handle what has arrived (and wait up to ``seconds``)."""
        end = time.monotonic() + seconds
        while True:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.002, end - time.monotonic())))
            if time.monotonic() >= end:
                return

    def close(self) -> None:
        """Destroy the simulator's node."""
        self.executor.shutdown()
        self.node.destroy_node()


def wait_first_plan(link: SimLink, start: StateSample, proc: Any, timeout: float) -> None:  # noqa: ANN401
    """Hold the clock at T0, publishing the initial state, until the node's first approach_path."""
    end = time.monotonic() + timeout
    while not link.plans:
        if proc is not None and proc.poll() is not None:
            raise SimError(f"homotopy_guidance_node exited with code {proc.returncode}")
        if time.monotonic() > end:
            raise SimError(f"no approach_path from the guidance node within {timeout:g} s")
        link.publish(T0, start if link.state_pub.get_subscription_count() else None)
        link.spin(0.1)


def aircraft_for(sc: Scenario) -> Aircraft:
    """The aircraft model of a scenario (the point mass)."""
    return PointMass(sc.point_mass())


def environment_for(sc: Scenario) -> Environment:
    """The ground the aircraft flies over: the runway's elevation."""
    return Environment(ground_elevation=sc.settings.guidance.runway_elevation)


def fly(link: SimLink, sc: Scenario, aircraft: Aircraft, speed: float, proc: Any, timeout: float,  # noqa: ANN401
        progress: Callable[[float, float], None] | None = None) -> Flight:
    """Fly the scenario until the threshold (or the time limit); paced at ``speed`` x real time.

    ``progress(elapsed, total)`` is called every step: simulated seconds since T0, and the
    expected flight time (from the latest command's remaining downrange, else the time limit).
    """
    g = sc.settings.guidance
    threshold, frame = g.threshold, g.frame_id
    s, t = aircraft.reset(sc.initial, environment_for(sc)), T0
    flight = Flight(sc.name)
    note = getattr(progress, "note", None)
    if note is not None:
        note("waiting for the guidance node's first plan (it is compiling/loading the solver: up to ~20 s "
             "on a cold numba cache) ...")
    wait_first_plan(link, sample_of(t, s, frame), proc, timeout)
    limit = T0 + 3.0 * g.downrange_length / sc.initial.airspeed + 120.0
    per_state = round(1.0 / (STATE_RATE * DT))
    period = 1.0 / sc.settings.command_rate
    real0, n = time.monotonic(), 0
    while t < limit and flight.crossing is None:
        if n % per_state == 0:
            sample = sample_of(t, s, frame)
            flight.states.append(sample)
            link.publish(t, sample)
        else:
            link.publish(t, None)
        ahead = (t - T0) / speed - (time.monotonic() - real0) if speed > 0 else 0.0
        link.spin(max(ahead, 0.0))
        if math.floor(t / period + 1e-9) > math.floor((t - DT) / period + 1e-9) and \
                not link.wait_command(math.floor(t / period + 1e-9) * period, COMMAND_WAIT):
            flight.missed_commands += 1
        cmd = link.command
        if progress is not None:
            remaining = float(getattr(cmd, "remaining_downrange", 0.0)) if cmd is not None else 0.0
            total = t - T0 + remaining / s.airspeed if remaining > 0.0 else limit - T0
            progress(t - T0, total)
        bank_cmd, rate_ff = (cmd.bank_angle, cmd.bank_rate) if cmd is not None else (0.0, 0.0)
        nxt = aircraft.step(bank_cmd, rate_ff, DT)
        flight.bank.append((t + DT, nxt.bank, bank_cmd))
        flight.crossing = threshold_crossing(threshold, s, nxt, t, t + DT)
        s, t, n = nxt, t + DT, n + 1
        if n % 250 == 0 and proc is not None and proc.poll() is not None:
            raise SimError(f"homotopy_guidance_node exited with code {proc.returncode} during the flight")
    flight.end_time, flight.plans, flight.commands = t, list(link.plans), link.commands
    return flight


# ------------------------------------------------------------------------------ results
def result(flight: Flight, sc: Scenario) -> dict[str, Any]:
    """The flight's figures against the bar (lateral <= 10 m, heading <= 2 deg, |bank| <= max_bank)."""
    g = sc.settings.guidance
    flown = max((abs(b) for _, b, _ in flight.bank), default=0.0)
    commanded = max((abs(c) for _, _, c in flight.bank), default=0.0)
    solve = [p.solve_time for p in flight.plans]
    statuses: dict[str, int] = {}
    for p in flight.plans:
        name = STATUS_NAMES.get(p.status, str(p.status))
        statuses[name] = statuses.get(name, 0) + 1
    c = flight.crossing
    out: dict[str, Any] = {
        "scenario": sc.name, "reached": c is not None, "time_s": (c["t"] if c else flight.end_time) - T0,
        "lateral_error_m": c["lateral_error"] if c else None,
        "heading_error_deg": math.degrees(c["heading_error"]) if c else None,
        "altitude_at_threshold_m": c["altitude"] if c else None,
        "max_bank_deg": math.degrees(flown), "max_bank_command_deg": math.degrees(commanded),
        "max_bank_limit_deg": math.degrees(g.max_bank),
        "max_roll_rate_deg_s": math.degrees(max_roll_rate(flight)),
        "max_roll_rate_limit_deg_s": math.degrees(g.max_roll_rate),
        "replans": len(flight.plans), "plan_statuses": statuses,
        "first_turn": TURN_NAMES.get(flight.plans[0].turn_direction, "?") if flight.plans else None,
        "solve_time_median_s": statistics.median(solve) if solve else None,
        "solve_time_max_s": max(solve) if solve else None, "bank_commands": flight.commands,
        "missed_commands": flight.missed_commands,
    }
    out["meets_bar"] = bool(c is not None and abs(out["lateral_error_m"]) <= LATERAL_BAR
                            and abs(out["heading_error_deg"]) <= HEADING_BAR_DEG
                            and flown <= g.max_bank and commanded <= g.max_bank)
    return out


def max_roll_rate(flight: Flight) -> float:
    """Largest |d bank / dt| flown (rad/s); not part of the bar, reported beside the guidance's limit."""
    if len(flight.bank) < 2:
        return 0.0
    t, phi = np.array([b[0] for b in flight.bank]), np.array([b[1] for b in flight.bank])
    return float(np.max(np.abs(np.diff(phi) / np.diff(t))))


def print_result(r: dict[str, Any]) -> None:
    """Human-readable result."""
    print(f"scenario {r['scenario']}: {'reached the threshold' if r['reached'] else 'DID NOT reach the threshold'}"
          f" after {r['time_s']:.1f} s")
    if r["reached"]:
        print(f"  lateral error   {r['lateral_error_m']:+.2f} m (bar {LATERAL_BAR:g} m)")
        print(f"  heading error   {r['heading_error_deg']:+.3f} deg (bar {HEADING_BAR_DEG:g} deg)")
    print(f"  max |bank|      flown {r['max_bank_deg']:.2f} deg, commanded {r['max_bank_command_deg']:.2f} deg "
          f"(limit {r['max_bank_limit_deg']:.2f} deg)")
    print(f"  max roll rate   flown {r['max_roll_rate_deg_s']:.2f} deg/s (guidance limit "
          f"{r['max_roll_rate_limit_deg_s']:.2f} deg/s; not part of the bar)")
    solve = "n/a" if r["solve_time_max_s"] is None else \
        f"median {r['solve_time_median_s'] * 1e3:.1f} ms, max {r['solve_time_max_s'] * 1e3:.1f} ms"
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(r["plan_statuses"].items()))
    print(f"  replans         {r['replans']} ({statuses}); first turn {r['first_turn']}")
    print(f"  solve time      {solve}")
    print(f"  bank commands   {r['bank_commands']} received, {r['missed_commands']} not in time "
          f"(waited {COMMAND_WAIT:g} s real time for each; the last one was held)")
    print(f"  meets the bar   {'yes' if r['meets_bar'] else 'NO'}")


def report(flight: Flight, sc: Scenario, path: str | Path) -> None:
    """PNG: track and plans over the runway, bank flown and commanded vs time."""
    t = np.array([b[0] for b in flight.bank]) - T0
    bank = [
        ("bank command", t, np.array([b[2] for b in flight.bank]), {"color": "tab:orange"}),
        ("bank flown", t, np.array([b[1] for b in flight.bank]), {"color": "black", "linewidth": 0.8}),
    ]
    plans = [conversions.plan_of_message(p) for p in flight.plans]
    flight_figure(path, sc.settings.guidance, flight.states, plans, f"closed-loop sim: {sc.name}", bank, "bank")


def record(flight: Flight, path: str | Path) -> None:
    """The published states as a bag (mcap): the replay fixtures."""
    from rclpy.serialization import serialize_message

    with OutputBag(path) as bag:
        bag.add_topic("aircraft_state", AIRCRAFT_STATE, qos(reliable=False, depth=5))
        for s in flight.states:
            bag.write_raw("aircraft_state", round(s.stamp * 1e9), serialize_message(conversions.sample_to_state(s)))


# ------------------------------------------------------------------------------ CLI
def parse_args(args: list[str] | None) -> argparse.Namespace:
    """The command line of ``homotopy_guidance_sim``."""
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", help=f"bundled scenario ({', '.join(scenario_names())}) or a YAML path")
    for name, unit in (("x", "m east"), ("y", "m north"), ("heading", "rad ENU"), ("airspeed", "m/s"),
                       ("altitude", "m")):
        p.add_argument(f"--{name}", type=float, help=f"initial {name} ({unit}); guidance as in --scenario "
                       "(default downwind_right)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--report", help="write a PNG report")
    p.add_argument("--record", help="write the published states to this bag (mcap)")
    p.add_argument("--speed", type=float, default=1.0, help="sim time per real time (0: as fast as possible)")
    p.add_argument("--no-spawn", action="store_true", help="use a running homotopy_guidance_node (sim time)")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for the node's first plan")
    p.add_argument("--namespace", default="", help="the node's namespace; its /clock remapped into it "
                   "(default: none with --no-spawn, a unique one when spawning)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p.parse_args(args)


def scenario_of(ns: argparse.Namespace) -> Scenario:
    """The scenario of the command line (a bundled one, a file, or an initial state)."""
    custom = [ns.x, ns.y, ns.heading, ns.airspeed, ns.altitude]
    if all(v is None for v in custom):
        return load_scenario(ns.scenario or "downwind_right")
    if any(v is None for v in custom):
        raise ScenarioError("--x, --y, --heading, --airspeed and --altitude go together")
    base = load_scenario(ns.scenario or "downwind_right")
    return base.with_initial(InitialState(ns.x, ns.y, ns.altitude, ns.heading, ns.airspeed))


def run(sc: Scenario, ns: argparse.Namespace, progress: SimProgress | None = None) -> Flight:
    """Spawn the node (DDS-isolated, sim time) unless --no-spawn, then fly.

    SpawnError if the node cannot be started.
    """
    import rclpy

    from homotopy_guidance.params import write_params_file

    proc, namespace = None, ns.namespace
    if not ns.no_spawn:
        isolate_dds(TOOL_DOMAINS)
        namespace = namespace or unique_namespace("hg_sim")
        params = write_params_file(sc.values, Path(tempfile.mkdtemp()) / "params.yaml")
        proc = spawn_node(str(params), namespace)
    context = rclpy.Context()
    rclpy.init(context=context)
    link = SimLink(context, namespace)
    try:
        return fly(link, sc, aircraft_for(sc), ns.speed, proc, ns.timeout, progress)
    except SimError as err:
        log = stop_node(proc) if proc is not None else ""
        proc = None
        raise SimError(f"{err}{os.linesep}node output:{os.linesep}{log[-3000:]}" if log else str(err)) from err
    finally:
        link.close()
        rclpy.shutdown(context=context)
        if proc is not None:
            stop_node(proc)


def main(args: list[str] | None = None) -> int:
    """Console script ``homotopy_guidance_sim``: 0 when the bar is met, 1 when not, 2 on errors."""
    ns = parse_args(args)
    try:
        # everything that can be checked is checked before the node starts and the flight is flown
        if ns.record:
            check_output_path(ns.record, "--record")
        if ns.report:
            check_report_path(ns.report)
        sc = scenario_of(ns)
        if sc.warning:
            print(f"{PROG}: warning: {sc.warning}", file=sys.stderr)
        flight = run(sc, ns, SimProgress(enabled=not ns.quiet))
    except (SimError, ScenarioError, OutputError, SpawnError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    r = result(flight, sc)
    outputs: list[tuple[str, str, Callable[[], None]]] = []
    if ns.record:
        outputs.append(("record", ns.record, lambda: record(flight, ns.record)))
    if ns.report:
        outputs.append(("report", ns.report, lambda: report(flight, sc, ns.report)))
    errors = []
    for key, path, write in outputs:
        try:
            write()
            r[key] = path
        except Exception as err:  # noqa: BLE001 -- whatever failed, the result of the flight is printed
            errors.append(f"cannot write the {key} {path}: {type(err).__name__}: {err}")
    if ns.json:
        print(json.dumps(r, indent=2))
    else:
        print_result(r)
    if errors:
        sys.stdout.flush()
        for error in errors:
            print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    return 0 if r["meets_bar"] else 1


if __name__ == "__main__":
    sys.exit(main())
