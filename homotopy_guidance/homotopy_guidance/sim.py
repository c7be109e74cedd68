"""Closed-loop simulation: a point-mass aircraft flying the guidance node's bank commands over DDS.

``homotopy_guidance_sim [--scenario NAME | --x X --y Y --heading H --airspeed V --altitude Z]
[--json] [--report FILE.png] [--record BAG] [--speed K] [--no-spawn] [--quiet]``

Model (seed Eq. 1-6, point mass, in the ENU frame of the runway parameters): constant airspeed
``V`` (dV/dt = 0, thrust balancing drag, or the engine-out glide), constant flight-path angle
``gamma`` (0 in level flight; ``-atan(1 / glide_ratio)`` when gliding, so the height lost matches
the planner's ``glide`` downrange), lift balancing weight (dgamma/dt = 0 in Eq. 2, L cos(phi) = m g
cos(gamma)), which turns Eq. 3 into dpsi/dt = -g tan(phi) / V with the REP-103 sign (phi > 0 right
wing down, a clockwise turn, so psi decreases). Eq. 4-6 move the aircraft: dx/dt = V cos(gamma)
cos(psi), dy/dt = V cos(gamma) sin(psi), dz/dt = V sin(gamma). The bank follows the command through
a first-order lag with a roll-rate limit, the autopilot's roll loop using the command's rate
feed-forward: dphi/dt = clip(p_ff + (phi_cmd - phi) / tau, -p_max, p_max) (BankCommand.bank_rate is
p_ff; with p_ff = 0 it is the plain lag). The aircraft has no bank limiter of its own: the bar
"bank within limits.max_bank" is checked on the bank actually flown.
Integration is RK4 at ``DT`` with the command held over a step.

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
import yaml

from homotopy_core import STANDARD_GRAVITY as G
from homotopy_guidance.bags import BagError
from homotopy_guidance.planner import StateSample, Status, wrap_angle

DT = 0.02
"""Integration and /clock step (s of sim time)."""
STATE_RATE = 10.0
"""aircraft_state publication rate (Hz of sim time)."""
COMMAND_WAIT = 0.5
"""Real seconds the sim waits at each command tick for the node's bank_command of that tick."""
PROGRESS_PERIOD = 5.0
"""Real seconds between two progress lines of a flight on stderr."""
SCENARIO_DIR = Path(__file__).parent / "scenarios"
NODE_NAME = "homotopy_guidance"
PROG = "homotopy_guidance_sim"


# ------------------------------------------------------------------------------ the aircraft
@dataclass(frozen=True)
class AircraftModel:
    """Point-mass parameters."""

    airspeed: float
    bank_lag: float = 0.5
    """Time constant tau of the bank response (s)."""
    max_roll_rate: float = math.radians(15.0)
    """Roll-rate limit of the bank response (rad/s)."""
    glide_ratio: float = 0.0
    """0: level flight; > 0: constant glide with this lift-to-drag ratio."""

    @property
    def gamma(self) -> float:
        """Flight-path angle (rad, negative descending)."""
        return -math.atan(1.0 / self.glide_ratio) if self.glide_ratio > 0.0 else 0.0


@dataclass
class FlightState:
    """Sim state: time (s), ENU position (m), track heading (rad), bank (rad, REP-103)."""

    t: float
    x: float
    y: float
    z: float
    heading: float
    bank: float = 0.0

    def vector(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z, self.heading, self.bank])


def derivatives(v: np.ndarray, bank_cmd: float, rate_ff: float, m: AircraftModel) -> np.ndarray:
    """d/dt of (x, y, z, psi, phi): seed Eq. 3-6 in a coordinated turn, bank lag with rate limit."""
    _, _, _, psi, phi = v
    horizontal = m.airspeed * math.cos(m.gamma)
    roll_rate = min(max(rate_ff + (bank_cmd - phi) / m.bank_lag, -m.max_roll_rate), m.max_roll_rate)
    return np.array([horizontal * math.cos(psi), horizontal * math.sin(psi), m.airspeed * math.sin(m.gamma),
                     -G * math.tan(phi) / m.airspeed, roll_rate])


def step(s: FlightState, bank_cmd: float, rate_ff: float, m: AircraftModel, dt: float = DT) -> FlightState:
    """One RK4 step with the bank command (and its rate feed-forward) held."""
    v = s.vector()
    k1 = derivatives(v, bank_cmd, rate_ff, m)
    k2 = derivatives(v + 0.5 * dt * k1, bank_cmd, rate_ff, m)
    k3 = derivatives(v + 0.5 * dt * k2, bank_cmd, rate_ff, m)
    k4 = derivatives(v + dt * k3, bank_cmd, rate_ff, m)
    x, y, z, psi, phi = v + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return FlightState(s.t + dt, x, y, z, psi, phi)


def sample_of(s: FlightState, m: AircraftModel, frame_id: str) -> StateSample:
    """The AircraftState content of a sim state (heading wrapped to [-pi, pi))."""
    return StateSample(s.t, frame_id, s.x, s.y, s.z, float(wrap_angle(s.heading)), m.airspeed, s.bank)


# ------------------------------------------------------------------------------ scenarios
@dataclass
class Scenario:
    """An initial state, the aircraft, and the guidance node's parameters (ROS names)."""

    name: str
    description: str
    initial: dict[str, float]
    aircraft: dict[str, float]
    guidance: dict[str, Any]
    expect: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    def model(self) -> AircraftModel:
        """The point mass: glides (at the guidance's glide ratio) when the guidance plans a glide."""
        glide = self.guidance.get("downrange.mode", "fixed") == "glide"
        return AircraftModel(airspeed=float(self.initial["airspeed"]),
                             bank_lag=float(self.aircraft.get("bank_lag", 0.5)),
                             max_roll_rate=float(self.aircraft.get("max_roll_rate", math.radians(15.0))),
                             glide_ratio=float(self.guidance.get("glide_ratio", 12.0)) if glide else 0.0)

    def start(self) -> FlightState:
        """The initial state at t = 0."""
        i = self.initial
        return FlightState(0.0, float(i["x"]), float(i["y"]), float(i["altitude"]), float(i["heading"]),
                           float(i.get("bank", 0.0)))


def scenario_names() -> list[str]:
    """The bundled scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def load_scenario(name: str) -> Scenario:
    """A bundled scenario by name, or a scenario YAML file by path."""
    path = Path(name) if name.endswith((".yaml", ".yml")) else SCENARIO_DIR / f"{name}.yaml"
    if not path.is_file():
        raise SimError(f"no scenario {name!r} (bundled: {', '.join(scenario_names())})")
    from homotopy_guidance.replay import flatten

    try:
        data = yaml.safe_load(path.read_text())
        sc = data["scenario"]
        guidance = flatten(data.get("homotopy_guidance", {}).get("ros__parameters", {}))
        scenario = Scenario(name=path.stem, description=str(sc.get("description", "")).strip(),
                            initial=dict(sc["initial"]), aircraft=dict(sc.get("aircraft", {})),
                            guidance=guidance, expect=dict(sc.get("expect") or {}), path=path)
        scenario.model(), scenario.start()  # numbers where numbers belong, before the flight
        return scenario
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as err:
        raise SimError(f"{path}: not a scenario ({err!r})") from err


def custom_scenario(x: float, y: float, heading: float, airspeed: float, altitude: float,
                    base: Scenario | None = None) -> Scenario:
    """A scenario from an initial state (guidance and aircraft taken from ``base`` if given)."""
    return Scenario(name="custom", description="initial state from the command line",
                    initial={"x": x, "y": y, "heading": heading, "airspeed": airspeed, "altitude": altitude},
                    aircraft=dict(base.aircraft) if base else {}, guidance=dict(base.guidance) if base else {},
                    path=base.path if base else None)


class SimError(Exception):
    """A simulation that cannot run (bad scenario, node gone); CLI exit code 2."""


# ------------------------------------------------------------------------------ the runway frame
@dataclass(frozen=True)
class Runway:
    """Threshold position, landing course (rad ENU) and elevation."""

    x: float = 0.0
    y: float = 0.0
    course: float = 0.0
    elevation: float = 0.0

    @classmethod
    def of(cls, guidance: dict[str, Any]) -> Runway:
        return cls(float(guidance.get("runway.x", 0.0)), float(guidance.get("runway.y", 0.0)),
                   float(guidance.get("runway.course", 0.0)), float(guidance.get("runway.elevation", 0.0)))

    def frame(self, s: FlightState) -> tuple[float, float, float]:
        """(along, lateral, heading error) in the runway frame (+x landing direction, +y left)."""
        c, n = math.cos(self.course), math.sin(self.course)
        dx, dy = s.x - self.x, s.y - self.y
        return c * dx + n * dy, -n * dx + c * dy, float(wrap_angle(s.heading - self.course))


def threshold_crossing(runway: Runway, before: FlightState, after: FlightState) -> dict[str, float] | None:
    """Values interpolated where the step crosses the threshold line (along: < 0 -> >= 0), or None."""
    a0, y0, h0 = runway.frame(before)
    a1, y1, h1 = runway.frame(after)
    if not (a0 < 0.0 <= a1):
        return None
    w = -a0 / (a1 - a0)
    heading = h0 + w * float(wrap_angle(h1 - h0))
    return {"t": before.t + w * (after.t - before.t), "lateral_error": y0 + w * (y1 - y0),
            "heading_error": float(wrap_angle(heading)), "altitude": before.z + w * (after.z - before.z)}


# ------------------------------------------------------------------------------ the flight over DDS
T0 = 10.0
"""Sim time at the start (s); > 0 so the node's clock visibly starts."""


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
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        from homotopy_guidance.replay import absolute

        self.node = Node("homotopy_guidance_sim", namespace=namespace or "/", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.clock_pub = self.node.create_publisher(Clock, absolute(namespace, "/clock"), 10)
        self.state_pub = self.node.create_publisher(AircraftState, "aircraft_state", 10)
        latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.plans: list[Any] = []
        self.command: Any = None
        self.commands = 0
        self.command_time = -math.inf
        self.node.create_subscription(ApproachPath, "approach_path", self.plans.append, latched)
        self.node.create_subscription(BankCommand, "bank_command", self._on_command, 10)
        self._clock, self._state = Clock, AircraftState

    def _on_command(self, msg: Any) -> None:  # noqa: ANN401
        self.command = msg
        self.commands += 1
        self.command_time = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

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
        from homotopy_guidance import conversions

        clock = self._clock()
        clock.clock = conversions.to_stamp(t)
        self.clock_pub.publish(clock)
        if sample is not None:
            msg = self._state(heading=sample.heading, airspeed=sample.airspeed, bank_angle=sample.bank)
            msg.header.stamp, msg.header.frame_id = conversions.to_stamp(sample.stamp), sample.frame_id
            msg.position.x, msg.position.y, msg.position.z = sample.x, sample.y, sample.z
            self.state_pub.publish(msg)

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


def fly(link: SimLink, sc: Scenario, speed: float, proc: Any, timeout: float,  # noqa: ANN401
        progress: Callable[[float, float], None] | None = None) -> Flight:
    """Fly the scenario until the threshold (or the time limit); paced at ``speed`` x real time.

    ``progress(elapsed, total)`` is called every step: simulated seconds since T0, and the
    expected flight time (from the latest command's remaining downrange, else the time limit).
    """
    m, runway, frame = sc.model(), Runway.of(sc.guidance), str(sc.guidance.get("frame_id", "map"))
    s = sc.start()
    s.t = T0
    flight = Flight(sc.name)
    note = getattr(progress, "note", None)
    if note is not None:
        note("waiting for the guidance node's first plan (it is compiling/loading the solver: up to ~20 s "
             "on a cold numba cache) ...")
    wait_first_plan(link, sample_of(s, m, frame), proc, timeout)
    limit = T0 + 3.0 * float(sc.guidance.get("downrange.length", 6000.0)) / m.airspeed + 120.0
    per_state = round(1.0 / (STATE_RATE * DT))
    period = 1.0 / float(sc.guidance.get("command_rate", 20.0))
    real0, n = time.monotonic(), 0
    while s.t < limit and flight.crossing is None:
        if n % per_state == 0:
            sample = sample_of(s, m, frame)
            flight.states.append(sample)
            link.publish(s.t, sample)
        else:
            link.publish(s.t, None)
        ahead = (s.t - T0) / speed - (time.monotonic() - real0) if speed > 0 else 0.0
        link.spin(max(ahead, 0.0))
        if math.floor(s.t / period + 1e-9) > math.floor((s.t - DT) / period + 1e-9) and \
                not link.wait_command(math.floor(s.t / period + 1e-9) * period, COMMAND_WAIT):
            flight.missed_commands += 1
        cmd = link.command
        if progress is not None:
            remaining = float(getattr(cmd, "remaining_downrange", 0.0)) if cmd is not None else 0.0
            ground_speed = m.airspeed * math.cos(m.gamma)
            total = s.t - T0 + remaining / ground_speed if remaining > 0.0 else limit - T0
            progress(s.t - T0, total)
        bank_cmd, rate_ff = (cmd.bank_angle, cmd.bank_rate) if cmd is not None else (0.0, 0.0)
        nxt = step(s, bank_cmd, rate_ff, m)
        flight.bank.append((nxt.t, nxt.bank, bank_cmd))
        flight.crossing = threshold_crossing(runway, s, nxt)
        s, n = nxt, n + 1
        if n % 250 == 0 and proc is not None and proc.poll() is not None:
            raise SimError(f"homotopy_guidance_node exited with code {proc.returncode} during the flight")
    flight.end_time, flight.plans, flight.commands = s.t, list(link.plans), link.commands
    return flight


# ------------------------------------------------------------------------------ results
def result(flight: Flight, sc: Scenario) -> dict[str, Any]:
    """The flight's figures against the bar (lateral <= 10 m, heading <= 2 deg, |bank| <= max_bank)."""
    max_bank = float(sc.guidance.get("limits.max_bank", math.radians(30.0)))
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
        "max_bank_limit_deg": math.degrees(max_bank),
        "max_roll_rate_deg_s": math.degrees(max_roll_rate(flight)),
        "max_roll_rate_limit_deg_s": math.degrees(float(sc.guidance.get("limits.max_roll_rate", math.radians(10.0)))),
        "replans": len(flight.plans), "plan_statuses": statuses,
        "first_turn": TURN_NAMES.get(flight.plans[0].turn_direction, "?") if flight.plans else None,
        "solve_time_median_s": statistics.median(solve) if solve else None,
        "solve_time_max_s": max(solve) if solve else None, "bank_commands": flight.commands,
        "missed_commands": flight.missed_commands,
    }
    out["meets_bar"] = bool(c is not None and abs(out["lateral_error_m"]) <= LATERAL_BAR
                            and abs(out["heading_error_deg"]) <= HEADING_BAR_DEG
                            and flown <= max_bank and commanded <= max_bank)
    return out


def max_roll_rate(flight: Flight) -> float:
    """Largest |d bank / dt| flown (rad/s); not part of the bar, reported beside the guidance's limit."""
    if len(flight.bank) < 2:
        return 0.0
    t, phi = np.array([b[0] for b in flight.bank]), np.array([b[1] for b in flight.bank])
    return float(np.max(np.abs(np.diff(phi) / np.diff(t))))


LATERAL_BAR = 10.0
HEADING_BAR_DEG = 2.0
STATUS_NAMES = {s.value: s.name for s in Status}
TURN_NAMES = {-1: "right", 0: "straight", 1: "left"}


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
    from homotopy_guidance.replay import flight_figure, plan_of_message, settings_from

    t = np.array([b[0] for b in flight.bank]) - T0
    bank = [
        ("bank command", t, np.array([b[2] for b in flight.bank]), {"color": "tab:orange"}),
        ("bank flown", t, np.array([b[1] for b in flight.bank]), {"color": "black", "linewidth": 0.8}),
    ]
    plans = [plan_of_message(p) for p in flight.plans]
    cfg = settings_from(sc.guidance).guidance
    flight_figure(path, cfg, flight.states, plans, f"closed-loop sim: {sc.name}", bank, "bank")


def record(flight: Flight, path: str | Path) -> None:
    """The published states as a bag (mcap): the replay fixtures."""
    from homotopy_guidance.bags import AIRCRAFT_STATE, OutputBag, qos, state_message

    with OutputBag(path) as bag:
        bag.add_topic("aircraft_state", AIRCRAFT_STATE, qos(reliable=False, depth=5))
        for s in flight.states:
            bag.write("aircraft_state", round(s.stamp * 1e9), state_message(s))


# ------------------------------------------------------------------------------ CLI
def parse_args(args: list[str] | None) -> argparse.Namespace:
    """The command line of ``homotopy_guidance_sim``."""
    p = argparse.ArgumentParser(prog="homotopy_guidance_sim", description=__doc__.split("\n\n")[0])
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
        raise SimError("--x, --y, --heading, --airspeed and --altitude go together")
    return custom_scenario(*custom, base=load_scenario(ns.scenario or "downwind_right"))


def run(sc: Scenario, ns: argparse.Namespace, progress: SimProgress | None = None) -> Flight:
    """Spawn the node (DDS-isolated, sim time) unless --no-spawn, then fly.

    LiveError (from :func:`~homotopy_guidance.replay.spawn_node`) if the node cannot be started.
    """
    import rclpy

    from homotopy_guidance.processes import TOOL_DOMAINS, isolate_dds
    from homotopy_guidance.replay import node_params_file, spawn_node, stop_node, unique_namespace

    proc, namespace = None, ns.namespace
    if not ns.no_spawn:
        isolate_dds(TOOL_DOMAINS)
        namespace = namespace or unique_namespace("hg_sim")
        params = node_params_file(sc.guidance, Path(tempfile.mkdtemp()) / "params.yaml")
        proc = spawn_node(str(params), namespace)
    context = rclpy.Context()
    rclpy.init(context=context)
    link = SimLink(context, namespace)
    try:
        return fly(link, sc, ns.speed, proc, ns.timeout, progress)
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
    from homotopy_guidance.replay import (
        LiveError,
        check_output_path,
        check_report_path,
        settings_from,
        warn_unknown_params,
    )

    ns = parse_args(args)
    try:
        # everything that can be checked is checked before the node starts and the flight is flown
        if ns.record:
            check_output_path(ns.record, "--record")
        if ns.report:
            check_report_path(ns.report)
        sc = scenario_of(ns)
        warn_unknown_params(sc.guidance, sc.path or sc.name, PROG)
        settings_from(sc.guidance)  # the node's types and ranges
        flight = run(sc, ns, SimProgress(enabled=not ns.quiet))
    except (SimError, BagError, LiveError) as err:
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
