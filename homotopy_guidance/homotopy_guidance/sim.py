"""Closed-loop simulation: an aircraft model flying the guidance node's bank commands over DDS.

``homotopy_guidance_sim [--scenario NAME | --x X --y Y --heading H --airspeed V --altitude Z]
[--model point_mass | jsbsim:NAME] [--jsbsim-root DIR] [--wind E,N] [--gusts RMS] [--noise P,H,V,B]
[--latency S] [--wind-bias E,N] [--wind-noise S] [--wind-lag S] [--seed N] [--json] [--report FILE.png]
[--record BAG] [--write-params FILE] [--speed K] [--no-spawn] [--quiet] [--self-test]``

The aircraft is a model behind :class:`homotopy_guidance.aircraft.Aircraft`, one loop for all:
the point mass (:class:`~homotopy_guidance.aircraft.PointMass`, seed Eq. 1-6, gliding at the
guidance's glide ratio when the guidance plans a glide) by default, or a JSBSim aircraft, engine
out, behind its autopilot (``--model jsbsim:c172p``, any aircraft of the jsbsim wheel by name, or of
a JSBSim root of one's own with ``--jsbsim-root``; :mod:`homotopy_guidance.jsbsim_aircraft`,
docs/jsbsim.md). A JSBSim aircraft glides at its best-glide speed, so the sim makes the guidance
plan that glide: it sets ``downrange.mode`` glide and ``glide_ratio`` to the scenario's entry for
the model (``aircraft.jsbsim.<model>``; measured at the start if the scenario has none) and says
so in the result. The aircraft has no bank limiter of its own: the bar "bank within the bank
limit" is checked on the bank actually flown. Wind (``--wind`` or the scenario's ``wind``) moves
the air mass for either model, with seeded Dryden gusts on top if asked (``--gusts`` or the
scenario's ``wind.gust_rms``; :class:`homotopy_guidance.aircraft.DrydenGusts`). Sensor noise and
latency (``--noise``, ``--latency``, ``--seed`` or the scenario's ``sensors``) act on the state the
node is given, never on the flight. The node is given the wind too, on topic ``wind``
(``geometry_msgs/TwistWithCovarianceStamped``: the linear part the air mass's velocity in ENU, m/s,
blowing toward, as MAVROS's ``/mavros/wind_estimation``; the covariance's linear diagonal the noise's
variance), one per state, stamped and delayed as the state, published before the clock step of its
tick (:meth:`homotopy_guidance.lockstep.LockStep.wind`): the wind at the aircraft (constant and
gust), or low-passed, biased and noisy (``--wind-lag``, ``--wind-bias``, ``--wind-noise`` or the
scenario's ``sensors.wind_*``). The node plans in the air mass of the wind it is given
(docs/wind.md). ``--seed`` seeds the sensor noise, the wind's noise (a stream of its own) and the
gusts.

Time: lock-step on /clock (:mod:`homotopy_guidance.lockstep`, the live replay's protocol, against
a mirror of the node's guidance). The sim owns the clock; at each tick of the node's command rate
it publishes ``/clock``, waits for the node's ``bank_command`` of that tick (and for the plan, if
the node's replan rule says one is due), publishes the state of that tick (and waits for the plan
it causes, if any), then flies the tick with that command held. So a plan is in force from the
tick of its state however long the solve took, every bank command is checked against the
mirror's (``lockstep_mismatches``), and the same scenario gives the same flight in every run: as
fast as the node answers by default, ``--speed K`` paces it at K x real time. One state per tick,
so that an offline replay of the recorded states makes the same plans.

The flight ends at the first of: the crossing of the runway threshold line (runway-frame x from
< 0 to >= 0; the values there are interpolated), a touchdown (any gear, skid or structure contact
point touching the ground, ``FlightState.on_ground``, before the threshold: TOUCHDOWN SHORT; the
point mass's lowest point is its position), a stall (``FlightState.stalled``), or a time limit.
The result: the crossing (lateral offset, track error, height of the lowest point above the
runway, airspeed) or the touchdown point or the stall; the bank and roll rate flown against the
commanded ones; the plans by status; the engine (not running, thrust never positive: the maximum
over the flight) and the bank commands. The bar: the threshold crossed with |lateral| <= 10 m,
|track error| <= 2 deg, |bank| <= ``limits.max_bank`` all the way (flown and commanded), at
least one plan OK, no failed replan within ``guidance.capture_time`` of the end and no bank command
beyond 5 deg below ``final.min_height`` (the path-following issue's final phase).

Exit codes: 0 the bar is met, 1 it is not (a touchdown short or a stall never meets it), 2 errors:
a bad scenario or command line (wrong parameter types or ranges, as the replay's ``--params``; an
unknown model; a start JSBSim cannot fly), a ``--record`` that exists already or an output path
that cannot be created (checked before the flight), no ``homotopy_guidance_node`` on PATH, a node
that fails or plans otherwise than the mirror, or a report/record that cannot be written after
the flight (the result is printed first). Progress goes to stderr (unless ``--quiet``).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from homotopy_guidance import conversions
from homotopy_guidance.aircraft import Aircraft, Environment, FlightState, InitialState, PointMass
from homotopy_guidance.bags import AIRCRAFT_STATE, WIND, WIND_TOPIC, OutputBag, qos
from homotopy_guidance.config import GuidanceConfig
from homotopy_guidance.flight_figure import Profile, flight_figure
from homotopy_guidance.following import LOW_HEIGHT_BANK
from homotopy_guidance.frames import GeodeticPoint, RunwayFrame, course_to_true_heading, wrap_angle
from homotopy_guidance.lockstep import NS, RECORD_DEPTH, LockStep, live_link
from homotopy_guidance.outputs import OutputError, check_output_path, check_report_path, print_outcome
from homotopy_guidance.planner import StateSample, Status
from homotopy_guidance.processes import SpawnError
from homotopy_guidance.scenario import (
    ModelEntry,
    Scenario,
    ScenarioError,
    Sensors,
    load_scenario,
    scenario_names,
)
from homotopy_guidance.wind import WindSample

DT = 0.02
"""Longest integration step (s of sim time): each command tick is flown in equal steps up to this."""
T0 = 10.0
"""Sim time at the start (s); > 0 so the node's clock visibly starts."""
T0_NS = round(T0 * NS)
COMMAND_WAIT = 5.0
"""Real seconds the sim waits at a command tick for the node's bank_command of it (else the last one is held)."""
PROGRESS_PERIOD = 5.0
"""Real seconds between two progress lines of a flight on stderr."""
PROG = "homotopy_guidance_sim"
LATERAL_BAR = 10.0
HEADING_BAR_DEG = 2.0
ARRIVAL_BAR = (-10.0, 20.0)
"""Gliding, the crossing height over the threshold is within these of ``runway.arrival_height`` (m)."""
FIRST_TURN_BANK = math.radians(2.0)
"""'First turn': the side of the first bank command beyond this (rad)."""
DEFAULT_SCENARIO = "downwind_right"
"""The scenario flown without --scenario and without an initial state."""
CUSTOM_SCENARIO = "straight_in"
"""The scenario whose guidance (glide mode) an initial state given without --scenario is flown with."""
POINT_MASS = "point_mass"
JSBSIM = "jsbsim:"
"""Prefix of a JSBSim model name on the command line."""
STATUS_NAMES = {s.value: s.name for s in Status}
WIND_STREAM = 1
"""The wind noise's generator is seeded with (seed, WIND_STREAM): a stream apart from the state's noise."""


class SimError(Exception):
    """A simulation that cannot run (node gone, no plan, a divergence from the mirror); CLI exit code 2."""


# ------------------------------------------------------------------------------ runway geometry
def runway_errors(threshold: RunwayFrame, s: FlightState) -> tuple[float, float, float]:
    """(along, lateral, track error) in the runway frame (+x landing direction, +y left)."""
    along, lateral = threshold.to_runway(s.x, s.y)
    return float(along), float(lateral), float(wrap_angle(threshold.heading_to_runway(s.heading)))


def _between(a: FlightState, b: FlightState, w: float, threshold: RunwayFrame) -> dict[str, float]:
    """The state a fraction ``w`` from ``a`` to ``b``, in runway terms (flight time, m, rad, m/s)."""
    a0, y0, h0 = runway_errors(threshold, a)
    a1, y1, h1 = runway_errors(threshold, b)
    track = h0 + w * float(wrap_angle(h1 - h0))
    return {"t": a.t + w * (b.t - a.t), "x": a.x + w * (b.x - a.x), "y": a.y + w * (b.y - a.y),
            "along": a0 + w * (a1 - a0), "lateral": y0 + w * (y1 - y0), "track_error": float(wrap_angle(track)),
            "height": a.lowest_height + w * (b.lowest_height - a.lowest_height),
            "airspeed": a.airspeed + w * (b.airspeed - a.airspeed)}


CROSSING_GATE = 300.0
"""m: the threshold line crossed farther than this from the centreline is not the threshold (a path from
abeam the runway may cross the line on its way out) and does not end the flight."""


def threshold_crossing(threshold: RunwayFrame, before: FlightState, after: FlightState) -> dict[str, float] | None:
    """Values interpolated where the step crosses the threshold line (along: < 0 -> >= 0) within
    :data:`CROSSING_GATE` of the centreline, or None.

    ``height`` is that of the lowest point above the runway.
    """
    a0, _, _ = runway_errors(threshold, before)
    a1, _, _ = runway_errors(threshold, after)
    if not (a0 < 0.0 <= a1):
        return None
    crossing = _between(before, after, -a0 / (a1 - a0), threshold)
    return crossing if abs(crossing["lateral"]) <= CROSSING_GATE else None


def flight_end(threshold: RunwayFrame, before: FlightState, after: FlightState) -> dict[str, Any] | None:
    """What ends the flight in this step, if anything: the first of a crossing, a touchdown and a stall.

    A touchdown is ``after.on_ground`` (at the interpolated ground contact of the lowest point: the
    point mass's height crosses 0; JSBSim's contacts report 0 while touching); a stall is
    ``after.stalled``.
    """
    events = []
    crossing = threshold_crossing(threshold, before, after)
    if crossing is not None:
        events.append({"kind": "crossing", **crossing})
    if after.on_ground:
        drop = before.lowest_height - after.lowest_height
        w = min(max(before.lowest_height / drop, 0.0), 1.0) if drop > 0.0 else 1.0
        events.append({"kind": "touchdown", **_between(before, after, w, threshold)})
    if after.stalled:
        events.append({"kind": "stall", **_between(before, after, 1.0, threshold)})
    return min(events, key=lambda e: e["t"]) if events else None


# ------------------------------------------------------------------------------ the sensors
class SensorChannel:
    """What the node is given: the flown state ``latency`` old, with seeded white noise, and the wind at
    the aircraft then, low-passed, biased and with seeded white noise of its own (Sensors)."""

    def __init__(self, sensors: Sensors, period: float, frame_id: str) -> None:
        self.sensors, self.frame_id, self.period = sensors, frame_id, period
        self.delay = round(sensors.latency_s / period)
        """Latency in command ticks."""
        self._rng = np.random.default_rng(sensors.seed)
        self._wind_rng = np.random.default_rng([sensors.seed, WIND_STREAM])
        self._lagged: np.ndarray | None = None
        self._history: deque[tuple[float, FlightState]] = deque(maxlen=self.delay + 1)

    def measure(self, t: float, s: FlightState) -> tuple[StateSample, WindSample] | None:
        """The state and wind samples published at sim time ``t`` (the flown state at ``t``: ``s``), or None
        while the latency has not passed since the start. Stamped with the time of the state they measure."""
        self._history.append((t, s))
        if len(self._history) <= self.delay:
            return None
        stamp, m = self._history[0]
        return self._state(stamp, m), self._wind(stamp, m)

    def _state(self, stamp: float, m: FlightState) -> StateSample:
        c = self.sensors
        if c.perfect:
            return StateSample(stamp, self.frame_id, m.x, m.y, m.z, float(wrap_angle(m.heading)), m.airspeed, m.bank)
        e = self._rng.standard_normal(6)
        pos, heading = c.position_m * e[:3], math.radians(c.heading_deg) * e[3]
        return StateSample(stamp, self.frame_id, m.x + pos[0], m.y + pos[1], m.z + pos[2],
                           float(wrap_angle(m.heading + heading)), m.airspeed + c.speed_ms * e[4],
                           m.bank + math.radians(c.bank_deg) * e[5])

    def _wind(self, stamp: float, m: FlightState) -> WindSample:
        c, true = self.sensors, np.array([m.wind_east, m.wind_north, m.wind_up])
        if self._lagged is None or c.wind_lag_s <= 0.0:
            self._lagged = true
        else:
            self._lagged = self._lagged + (1.0 - math.exp(-self.period / c.wind_lag_s)) * (true - self._lagged)
        noise = c.wind_noise_ms * self._wind_rng.standard_normal(3) if c.wind_noise_ms > 0.0 else np.zeros(3)
        east, north, up = self._lagged + np.array([c.wind_bias_east, c.wind_bias_north, 0.0]) + noise
        return WindSample(stamp, float(east), float(north), float(up), c.wind_noise_ms)


# ------------------------------------------------------------------------------ the flight
@dataclass
class Flight:
    """What happened in one closed-loop flight (times: flight time, s from the start)."""

    scenario: str
    model: str
    samples: list[tuple[int, StateSample]] = field(default_factory=list)
    """(sim time ns published at, sample) of every published state."""
    winds: list[tuple[int, WindSample]] = field(default_factory=list)
    """(sim time ns published at, sample) of every published wind."""
    truth: list[FlightState] = field(default_factory=list)
    """The flown state at every command tick (and at the end)."""
    bank: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    """(t, bank flown, bank commanded, roll rate flown, roll rate commanded) every integration step."""
    plans: list[Any] = field(default_factory=list)
    """approach_path messages received (rclpy)."""
    commands: int = 0
    missed_commands: int = 0
    """Command ticks whose bank_command did not arrive within COMMAND_WAIT (the last command was held)."""
    mismatches: int = 0
    """Bank commands that differ from the mirror's (a sample the node took late, say)."""
    last_remaining: float = math.nan
    """remaining_downrange of the last bank command (m)."""
    end: dict[str, Any] | None = None
    """The event that ended the flight (flight_end), None at the time limit."""
    end_time: float = 0.0
    engine_running: bool = False
    """Whether any engine ran at any step."""
    max_thrust: float = -math.inf
    """Largest thrust over the flight (N)."""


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


def environment_for(sc: Scenario) -> Environment:
    """What the aircraft flies in: ground at the runway's elevation, the frame's geodetic origin (the
    geodetic runway's ``frame_origin``, else 0 N 0 E on the ellipsoid), the scenario's wind and gusts."""
    g = sc.settings.guidance
    origin = GeodeticPoint(g.frame_origin_latitude, g.frame_origin_longitude) if g.geodetic else GeodeticPoint(0, 0)
    return Environment(ground_elevation=g.runway_elevation, origin=origin, wind_east=sc.wind[0],
                       wind_north=sc.wind[1], gusts=sc.gusts)


def time_limit(sc: Scenario) -> float:
    """Flight time (s) after which the flight is given up: three times the planned path's."""
    g = sc.settings.guidance
    path = g.glide_ratio * (sc.initial.altitude - g.runway_elevation) if g.downrange_mode == "glide" \
        else g.downrange_length
    return 3.0 * max(path, 1.0) / sc.initial.airspeed + 120.0


def fly(lock: LockStep, sc: Scenario, aircraft: Aircraft, speed: float,
        progress: SimProgress | None = None) -> Flight:
    """Fly the scenario in lock-step with the node until the flight ends (module docstring)."""
    settings = sc.settings
    period_ns = round(NS / settings.command_rate)
    s = aircraft.reset(sc.initial, environment_for(sc))
    flight = Flight(sc.name, aircraft.name, engine_running=s.engine_running, max_thrust=s.thrust)
    sensors = SensorChannel(sc.sensors, period_ns / NS, settings.guidance.frame_id)
    if progress is not None:
        progress.note("waiting for the guidance node (it loads the solver too) ...")
    lock.wait_ready()
    lock.preroll(T0_NS)
    limit, real0, tick = time_limit(sc), time.monotonic(), 0
    while flight.end is None and s.t < limit:
        t_ns = T0_NS + tick * period_ns
        if speed > 0.0:
            lock.link.spin_until(lambda: False, max(s.t / speed - (time.monotonic() - real0), 0.0))
        measured = sensors.measure(t_ns / NS, s)
        if measured is not None:  # the wind before the clock step: the tick's state and plans use it
            sample, wind = measured
            flight.winds.append((t_ns, wind))
            message = conversions.wind_message(wind, sample.frame_id)
            lock.wind(message, conversions.wind_of_message(message))  # the mirror takes what the node gets
        command = _command(lock, flight, t_ns)
        flight.truth.append(s)
        if measured is not None:
            flight.samples.append((t_ns, sample))
            lock.sample(t_ns, conversions.sample_to_state(sample), sample)
        s = _fly_tick(aircraft, s, command, period_ns / NS, flight, settings.guidance.threshold)
        tick += 1
        if progress is not None:
            remaining = flight.last_remaining
            progress(s.t, s.t + remaining / s.airspeed if remaining > 0.0 else limit)
    flight.truth.append(s)
    flight.end_time = flight.end["t"] if flight.end else s.t
    lock.link.spin_until(lambda: False, 0.05)
    flight.plans = list(lock.link.paths)
    lock.verify()
    return flight


def _command(lock: LockStep, flight: Flight, t_ns: int) -> tuple[float, float]:
    """The clock to ``t_ns``; the node's command of that tick (checked against the mirror's), or the last one."""
    expected = conversions.bank_command(lock.mirror.guidance.command(t_ns * 1e-9), conversions.ns_to_stamp(t_ns), "")
    if not lock.clock(t_ns):
        flight.missed_commands += 1
        last = lock.link.commands[-1] if lock.link.commands else None
        return (last.bank_angle, last.bank_rate) if last is not None else (0.0, 0.0)
    got = lock.link.commands[-1]
    flight.commands += 1
    if (got.status, got.bank_angle, got.bank_rate, got.remaining_downrange) != \
            (expected.status, expected.bank_angle, expected.bank_rate, expected.remaining_downrange):
        flight.mismatches += 1
    flight.last_remaining = math.nan if got.status in (Status.NO_PLAN, Status.STALE) else got.remaining_downrange
    return got.bank_angle, got.bank_rate


def _fly_tick(aircraft: Aircraft, s: FlightState, command: tuple[float, float], period: float, flight: Flight,
              threshold: RunwayFrame) -> FlightState:
    """Fly one command period with the command held, in equal steps of at most DT; stop at the flight's end."""
    n = math.ceil(period / DT - 1e-9)
    for _ in range(n):
        nxt = aircraft.step(command[0], command[1], period / n)
        flight.bank.append((nxt.t, nxt.bank, command[0], nxt.roll_rate, command[1]))
        flight.engine_running = flight.engine_running or nxt.engine_running
        flight.max_thrust = max(flight.max_thrust, nxt.thrust)
        flight.end = flight_end(threshold, s, nxt)
        s = nxt
        if flight.end is not None:
            break
    return s


# ------------------------------------------------------------------------------ results
def result(flight: Flight, sc: Scenario, changed: dict[str, Any] | None = None) -> dict[str, Any]:
    """The flight's figures against the bar (module docstring); ``changed``: the guidance parameters the
    sim set for the model (JSBSim: glide mode at the model's glide ratio)."""
    g = sc.settings.guidance
    rows = np.array(flight.bank) if flight.bank else np.zeros((0, 5))
    flown, commanded = (float(np.max(np.abs(rows[:, i]), initial=0.0)) for i in (1, 2))
    statuses: dict[str, int] = {}
    for p in flight.plans:
        name = STATUS_NAMES.get(p.status, str(p.status))
        statuses[name] = statuses.get(name, 0) + 1
    solve = [p.solve_time for p in flight.plans]
    end = flight.end or {}
    crossing, touchdown, stall = (end if end.get("kind") == k else None for k in ("crossing", "touchdown", "stall"))
    out: dict[str, Any] = {
        "scenario": sc.name, "model": flight.model, "outcome": end.get("kind", "time_limit"),
        "reached": crossing is not None, "time_s": flight.end_time,
        "lateral_error_m": crossing["lateral"] if crossing else None,
        "track_error_deg": math.degrees(crossing["track_error"]) if crossing else None,
        "height_at_threshold_m": crossing["height"] if crossing else None,
        "airspeed_at_threshold_ms": crossing["airspeed"] if crossing else None,
        "touchdown": _point(touchdown, flight.last_remaining), "stall": _point(stall, flight.last_remaining),
        "max_bank_deg": math.degrees(flown), "max_bank_command_deg": math.degrees(commanded),
        "max_bank_limit_deg": math.degrees(g.max_bank),
        "max_roll_rate_deg_s": math.degrees(float(np.max(np.abs(rows[:, 3]), initial=0.0))),
        "max_roll_rate_command_deg_s": math.degrees(float(np.max(np.abs(rows[:, 4]), initial=0.0))),
        "max_roll_rate_limit_deg_s": math.degrees(g.max_roll_rate),
        "replans": len(flight.plans), "plan_statuses": statuses, **turns(flight),
        "solve_time_median_s": statistics.median(solve) if solve else None,
        "solve_time_max_s": max(solve) if solve else None,
        "engine_running": flight.engine_running, "max_thrust_n": flight.max_thrust,
        "guidance_set_by_sim": dict(changed or {}), "wind_ms": {"east": sc.wind[0], "north": sc.wind[1]},
        "gusts": {"rms_ms": sc.gusts.rms, "seed": sc.gusts.seed},
        "sensors": vars(sc.sensors), "bank_commands": flight.commands, "missed_commands": flight.missed_commands,
        "lockstep_mismatches": flight.mismatches,
    }
    out.update(final_phase(flight, g))
    out["arrival_bar_m"] = arrival_bar(g)
    height_ok = out["arrival_bar_m"] is None or (
        crossing is not None and out["arrival_bar_m"][0] <= out["height_at_threshold_m"] <= out["arrival_bar_m"][1])
    out["meets_bar"] = bool(crossing is not None and abs(crossing["lateral"]) <= LATERAL_BAR
                            and abs(out["track_error_deg"]) <= HEADING_BAR_DEG and height_ok
                            and flown <= g.max_bank and commanded <= g.max_bank and statuses.get("OK", 0) > 0
                            and out["failed_replans_final"] == 0
                            and out["max_bank_command_low_deg"] <= math.degrees(LOW_HEIGHT_BANK) + 1e-9)
    return out


def final_phase(flight: Flight, g: GuidanceConfig) -> dict[str, Any]:
    """The final phase's figures: failed replans within ``guidance.capture_time`` of the flight's end, and the
    largest bank flown and commanded below ``final.min_height``."""
    plans = [(conversions.to_seconds(p.header.stamp) - T0, p.status) for p in flight.plans]
    failed = sum(status != Status.OK for t, status in plans if t >= flight.end_time - g.capture_time)
    truth = flight.truth
    times = np.array([s.t for s in truth])
    heights = np.array([s.z for s in truth]) - g.runway_elevation
    rows = np.array(flight.bank) if flight.bank else np.zeros((0, 5))
    low = np.interp(rows[:, 0], times, heights) < g.final_min_height if len(times) else np.zeros(0, bool)
    return {"failed_replans_final": int(failed),
            "max_bank_low_deg": math.degrees(float(np.max(np.abs(rows[low, 1]), initial=0.0))),
            "max_bank_command_low_deg": math.degrees(float(np.max(np.abs(rows[low, 2]), initial=0.0)))}


def arrival_bar(g: GuidanceConfig) -> tuple[float, float] | None:
    """The crossing heights (m above the runway) of the bar when gliding (:data:`ARRIVAL_BAR`), else None."""
    if g.downrange_mode != "glide":
        return None
    return g.arrival_height + ARRIVAL_BAR[0], g.arrival_height + ARRIVAL_BAR[1]


def _point(end: dict[str, Any] | None, remaining: float) -> dict[str, float] | None:
    """Where a touchdown or stall happened: runway frame (m), height, airspeed, plan left to fly (None: no plan)."""
    if end is None:
        return None
    return {"along_m": end["along"], "lateral_m": end["lateral"], "x_m": end["x"], "y_m": end["y"],
            "height_m": end["height"], "airspeed_ms": end["airspeed"],
            "plan_remaining_m": remaining if math.isfinite(remaining) else None}


def turns(flight: Flight) -> dict[str, Any]:
    """``net_turn``: the side of the flown track's net change from the start to the end
    (``net_heading_change_deg``, positive left), and ``first_bank_side``: the side of the first bank
    command beyond FIRST_TURN_BANK ('none' if none; a plan may open with a small opposite bank)."""
    side = next((("right" if c > 0.0 else "left") for _, _, c, _, _ in flight.bank if abs(c) > FIRST_TURN_BANK),
                "none")
    change = math.degrees(flight.truth[-1].heading - flight.truth[0].heading) if flight.truth else 0.0
    net = "left" if change > 1.0 else "right" if change < -1.0 else "straight"
    return {"net_turn": net, "net_heading_change_deg": change, "first_bank_side": side}


def outcome_line(r: dict[str, Any]) -> str:
    """The flight's end in words."""
    head = f"scenario {r['scenario']} ({r['model']}): "
    if r["outcome"] == "crossing":
        return head + f"reached the threshold after {r['time_s']:.1f} s"
    if r["outcome"] == "time_limit":
        return head + f"DID NOT reach the threshold within {r['time_s']:.1f} s"
    p = r["touchdown"] or r["stall"]
    where = (f"{abs(p['along_m']):.0f} m {'before' if p['along_m'] < 0.0 else 'past'} the threshold line, "
             f"{abs(p['lateral_m']):.0f} m {'left' if p['lateral_m'] > 0.0 else 'right'} of the centreline")
    left = f", {p['plan_remaining_m']:.0f} m of the plan left" if p["plan_remaining_m"] is not None else ""
    if r["outcome"] == "touchdown":
        return head + f"TOUCHDOWN SHORT after {r['time_s']:.1f} s, {where}{left}"
    return head + f"STALL after {r['time_s']:.1f} s, {where}, {p['height_m']:.0f} m up{left}"


def print_result(r: dict[str, Any]) -> None:
    """Human-readable result."""
    print(outcome_line(r))
    if r["guidance_set_by_sim"]:
        print("  guidance        " + ", ".join(f"{k} {v}" for k, v in r["guidance_set_by_sim"].items())
              + f" (set by the sim: {r['model']} glides engine out at its best-glide speed)")
    if r["reached"]:
        print(f"  lateral error   {r['lateral_error_m']:+.2f} m (bar {LATERAL_BAR:g} m)")
        print(f"  track error     {r['track_error_deg']:+.3f} deg (bar {HEADING_BAR_DEG:g} deg)")
        bar = f" (bar {r['arrival_bar_m'][0]:g}-{r['arrival_bar_m'][1]:g} m)" if r["arrival_bar_m"] else ""
        print(f"  at threshold    lowest point {r['height_at_threshold_m']:.1f} m above the runway{bar}, "
              f"airspeed {r['airspeed_at_threshold_ms']:.1f} m/s")
    print(f"  max |bank|      flown {r['max_bank_deg']:.2f} deg, commanded {r['max_bank_command_deg']:.2f} deg "
          f"(limit {r['max_bank_limit_deg']:.2f} deg)")
    print(f"  max roll rate   flown {r['max_roll_rate_deg_s']:.2f} deg/s, commanded "
          f"{r['max_roll_rate_command_deg_s']:.2f} deg/s (guidance limit {r['max_roll_rate_limit_deg_s']:.2f} deg/s; "
          "not part of the bar)")
    solve = "n/a" if r["solve_time_max_s"] is None else \
        f"median {r['solve_time_median_s'] * 1e3:.1f} ms, max {r['solve_time_max_s'] * 1e3:.1f} ms"
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(r["plan_statuses"].items())) or "none"
    print(f"  plans           {r['replans']} ({statuses})")
    print(f"  turn            {r['net_turn']} (net heading change {r['net_heading_change_deg']:+.1f} deg); first bank "
          f"command beyond {math.degrees(FIRST_TURN_BANK):g} deg: {r['first_bank_side']}")
    print(f"  solve time      {solve}")
    print(f"  engine          {'RUNNING at some point' if r['engine_running'] else 'not running'}, "
          f"max thrust {r['max_thrust_n']:.1f} N")
    print(f"  bank commands   {r['bank_commands']} received, {r['missed_commands']} not in time "
          f"(waited {COMMAND_WAIT:g} s real time for each; the last one was held), "
          f"{r['lockstep_mismatches']} differ from the mirror's")
    print(f"  meets the bar   {'yes' if r['meets_bar'] else 'NO'}")


def report(flight: Flight, sc: Scenario, path: str | Path) -> None:
    """PNG: track over the plans and the runway, height profile against the planned glides, bank vs time."""
    g = sc.settings.guidance
    rows = np.array(flight.bank)
    bank = [("bank commanded", rows[:, 0], rows[:, 2], {"color": "tab:orange", "linewidth": 1.4}),
            ("bank flown", rows[:, 0], rows[:, 1], {"color": "black", "linewidth": 0.9})]
    plans = [conversions.plan_of_message(p) for p in flight.plans]
    truth = flight.truth
    states = [StateSample(s.t, "", s.x, s.y, s.z, s.heading, s.airspeed, s.bank) for s in truth]
    given = {round(sample.stamp * NS): sample.z for _, sample in flight.samples}
    starts = [(p.stamp - T0, given[round(p.stamp * NS)] - g.runway_elevation, p.downrange) for p in plans
              if p.ok and round(p.stamp * NS) in given]
    end = flight.end if flight.end and flight.end["kind"] != "crossing" else None
    label = {"touchdown": "touchdown (short)", "stall": "stall"}.get(end["kind"]) if end else ""
    profile = Profile.of_states(np.array([s.t for s in truth]), np.array([s.x for s in truth]),
                                np.array([s.y for s in truth]), np.array([s.z for s in truth]) - g.runway_elevation,
                                np.array([s.lowest_height for s in truth]), starts, g,
                                (label, end["t"]) if end else None)
    title = f"closed-loop sim: {sc.name} ({', '.join([flight.model, *air_notes(sc)])})"
    flight_figure(path, g, states, plans, title, bank, "bank angle", profile=profile,
                  end=(label, end["x"], end["y"]) if end else None, wind=wind_arrow(sc))


def air_notes(sc: Scenario) -> list[str]:
    """What the report's title says of the air and the sensors."""
    notes = [f"wind east {sc.wind[0]:g} north {sc.wind[1]:g} m/s"] if any(sc.wind) else []
    notes += [f"gusts {sc.gusts.rms:g} m/s rms, seed {sc.gusts.seed}"] if sc.gusts.rms > 0.0 else []
    notes += [] if sc.sensors.perfect else ["sensor noise/latency"]
    return notes + ([] if sc.sensors.true_wind else ["wind given with errors"])


def wind_arrow(sc: Scenario) -> tuple[float, float, str] | None:
    """The report's wind arrow: the constant wind, its speed and the direction it blows from (deg true)."""
    if not sc.windy:
        return None
    east, north = sc.wind
    speed = math.hypot(east, north)
    label = f"wind {speed:.0f} m/s from {course_to_true_heading(math.atan2(-north, -east)):03.0f}" if speed else ""
    return east, north, label + (f" + gusts {sc.gusts.rms:g} rms" if sc.gusts.rms > 0.0 else "")


def record(flight: Flight, path: str | Path, frame_id: str, windy: bool) -> None:
    """The published states, and the winds if the air moves, as a bag (mcap; bag time = sim time of
    publication): replay fixtures. (A still-air flight's wind topic, all zeros, would double the bag.)"""
    from rclpy.serialization import serialize_message

    with OutputBag(path) as bag:
        bag.add_topic("aircraft_state", AIRCRAFT_STATE, qos(reliable=False, depth=5))
        if windy:
            bag.add_topic(WIND_TOPIC, WIND, qos(depth=RECORD_DEPTH))
        for (t_ns, s), (_, w) in zip(flight.samples, flight.winds, strict=True):
            if windy:
                bag.write_raw(WIND_TOPIC, t_ns, serialize_message(conversions.wind_message(w, frame_id)))
            bag.write_raw("aircraft_state", t_ns, serialize_message(conversions.sample_to_state(s)))


# ------------------------------------------------------------------------------ the model
@dataclass
class Model:
    """The aircraft of a flight and the scenario as flown with it."""

    aircraft: Aircraft
    scenario: Scenario
    """JSBSim: glide mode at the model's glide ratio, starting at its best-glide speed."""
    changed: dict[str, Any] = field(default_factory=dict)
    """Guidance parameters the sim set (schema names)."""


def jsbsim_aircraft(name: str, root: str | None, entry: ModelEntry | None) -> Any:
    """A JSBSimAircraft (ScenarioError for an unknown model or a missing jsbsim wheel)."""
    try:
        from homotopy_guidance.jsbsim_aircraft import JSBSimAircraft
    except ImportError as err:
        raise ScenarioError(f"--model {JSBSIM}{name} needs the jsbsim package ({err})") from err
    try:
        return JSBSimAircraft(name, root, glide_speed=entry.airspeed if entry else None)
    except ValueError as err:
        raise ScenarioError(str(err)) from err


def model_for(sc: Scenario, model: str, root: str | None, note: Callable[[str], None]) -> Model:
    """The aircraft of ``--model`` and the scenario it flies (module docstring); ScenarioError if unknown."""
    if model == POINT_MASS:
        if root:
            raise ScenarioError(f"--jsbsim-root needs --model {JSBSIM}NAME")
        return Model(PointMass(sc.point_mass()), sc)
    if not model.startswith(JSBSIM) or model == JSBSIM:
        raise ScenarioError(f"--model {model!r}: {POINT_MASS} or {JSBSIM}NAME (e.g. {JSBSIM}c172p)")
    name = model[len(JSBSIM):]
    entry = sc.jsbsim.get(name)
    aircraft = jsbsim_aircraft(name, root, entry)
    if entry is None:
        note(f"the scenario has no aircraft.jsbsim.{name} entry: measuring {name}'s best glide ...")
        entry = ModelEntry(*aircraft.best_glide())
    flown, changed = sc.in_glide(entry.glide_ratio)
    flown = replace(flown, initial=replace(flown.initial, airspeed=entry.airspeed))
    note(f"{aircraft.name} glides engine out at {entry.airspeed:g} m/s: the guidance plans in glide mode, "
         f"glide_ratio {entry.glide_ratio:g}")
    return Model(aircraft, flown, changed)


def with_glide_error(model: Model, error: float) -> Model:
    """``model`` with the guidance's ``glide_ratio`` (1 + ``error``) times what the aircraft glides: a book
    value ``error`` optimistic (> 0) or pessimistic (< 0). The aircraft flies as before; the online glide
    estimate has to find it out. ScenarioError in fixed mode (no glide to plan)."""
    g = model.scenario.settings.guidance
    if error == 0.0:
        return model
    if g.downrange_mode != "glide" or not -1.0 < error <= 10.0:
        raise ScenarioError(f"--glide-error {error:g}: needs glide mode and a value in (-1, 10]")
    flown, changed = model.scenario.in_glide(g.glide_ratio * (1.0 + error))
    return replace(model, scenario=flown, changed={**model.changed, **changed})


def check_start(model: Model) -> None:
    """ScenarioError if the aircraft cannot start the scenario (in the ground, below the stall speed, a
    wind it cannot fly the track in): found before the node is started."""
    try:
        model.aircraft.reset(model.scenario.initial, environment_for(model.scenario))
    except ValueError as err:
        raise ScenarioError(f"{model.aircraft.name} cannot start {model.scenario.name}: {err}") from err


# ------------------------------------------------------------------------------ CLI
def parse_args(args: list[str] | None) -> argparse.Namespace:
    """The command line of ``homotopy_guidance_sim``."""
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", help=f"bundled scenario ({', '.join(scenario_names())}) or a YAML path")
    for name, unit in (("x", "m east"), ("y", "m north"), ("heading", "rad ENU, the ground track"),
                       ("airspeed", "m/s"), ("altitude", "m")):
        p.add_argument(f"--{name}", type=float, help=f"initial {name} ({unit}); guidance as in --scenario "
                       f"(default {CUSTOM_SCENARIO}: glide mode, so that the altitude counts)")
    p.add_argument("--model", default=POINT_MASS, help=f"{POINT_MASS} (default) or {JSBSIM}NAME, a JSBSim aircraft "
                   "flown engine out (e.g. jsbsim:c172p, jsbsim:c182)")
    p.add_argument("--jsbsim-root", help="a JSBSim root (aircraft/, engine/, systems/) with the --model aircraft")
    p.add_argument("--wind", help="EAST,NORTH: the air mass's velocity, m/s blowing toward (overrides the scenario; "
                   "--wind=-5,0 for a negative first value)")
    p.add_argument("--gusts", type=float, help="RMS: Dryden gusts, sigma of each horizontal component (m/s; "
                   "overrides the scenario's wind.gust_rms; 0: none)")
    p.add_argument("--noise", help="POS_M,HEADING_DEG,SPEED_MS,BANK_DEG: 1-sigma noise on the state the node gets")
    p.add_argument("--latency", type=float, help="age (s) of the state the node gets (whole command periods)")
    p.add_argument("--wind-bias", help="EAST,NORTH: error of the wind the node gets (m/s; --wind-bias=-3,0 for a "
                   "negative first value)")
    p.add_argument("--wind-noise", type=float, help="1-sigma noise (m/s) on each axis of the wind the node gets")
    p.add_argument("--wind-lag", type=float, help="time constant (s) of a low-pass on the wind the node gets")
    p.add_argument("--seed", type=int, help="seed of the sensor noise, the wind's noise and the gusts (default: the "
                   "scenario's, else 0)")
    p.add_argument("--self-test", action="store_true", help="JSBSim: print the 20 deg bank step responses of the "
                   "model's autopilot against the bar (no node, no flight)")
    p.add_argument("--glide-error", type=float, default=0.0, help="the guidance's glide_ratio this share above "
                   "what the aircraft glides (0.1: a book value 10 %% optimistic; the online estimate must absorb it)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--report", help="write a PNG report")
    p.add_argument("--record", help="write the published states to this bag (mcap)")
    p.add_argument("--write-params", help="write the node's parameters as flown (a --params file for the replay)")
    p.add_argument("--speed", type=float, default=0.0, help="sim time per real time (default 0: as fast as the "
                   "lock-step allows; 1: real time)")
    p.add_argument("--no-spawn", action="store_true", help="use a running homotopy_guidance_node (sim time)")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for the node (start-up, each plan)")
    p.add_argument("--namespace", default="", help="the node's namespace; its /clock remapped into it "
                   "(default: none with --no-spawn, a unique one when spawning)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p.parse_args(args)


def _floats(text: str, n: int, option: str, names: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ScenarioError(f"{option} {text!r}: {n} comma-separated numbers {names}")
    return values


def scenario_of(ns: argparse.Namespace) -> Scenario:
    """The scenario of the command line (a bundled one, a file, or an initial state; wind, sensors)."""
    custom = [ns.x, ns.y, ns.heading, ns.airspeed, ns.altitude]
    if any(v is None for v in custom) and not all(v is None for v in custom):
        raise ScenarioError("--x, --y, --heading, --airspeed and --altitude go together")
    sc = load_scenario(ns.scenario or (CUSTOM_SCENARIO if ns.x is not None else DEFAULT_SCENARIO))
    if ns.x is not None:
        sc = sc.with_initial(InitialState(ns.x, ns.y, ns.altitude, ns.heading, ns.airspeed))
    if ns.wind is not None:
        sc = replace(sc, wind=tuple(_floats(ns.wind, 2, "--wind", "EAST,NORTH (m/s)")))
    gusts = replace(sc.gusts, **{k: v for k, v in (("rms", ns.gusts), ("seed", ns.seed)) if v is not None})
    if not (gusts.rms >= 0.0 and math.isfinite(gusts.rms) and gusts.seed >= 0):
        raise ScenarioError(f"--gusts and --seed must be >= 0: {gusts}")
    return replace(sc, gusts=gusts, sensors=sensors_of(ns, sc.sensors))


def sensors_of(ns: argparse.Namespace, sensors: Sensors) -> Sensors:
    """The scenario's sensors with the command line's noise, latency, wind errors and seed."""
    if ns.noise is not None:
        pos, heading, speed, bank = _floats(ns.noise, 4, "--noise", "POS_M,HEADING_DEG,SPEED_MS,BANK_DEG")
        sensors = replace(sensors, position_m=pos, heading_deg=heading, speed_ms=speed, bank_deg=bank)
    if ns.wind_bias is not None:
        east, north = _floats(ns.wind_bias, 2, "--wind-bias", "EAST,NORTH (m/s)")
        sensors = replace(sensors, wind_bias_east=east, wind_bias_north=north)
    options = {"latency_s": ns.latency, "wind_noise_ms": ns.wind_noise, "wind_lag_s": ns.wind_lag, "seed": ns.seed}
    sensors = replace(sensors, **{k: v for k, v in options.items() if v is not None})
    if sensors.invalid_reason():
        raise ScenarioError(sensors.invalid_reason())
    return sensors


def run(model: Model, ns: argparse.Namespace, progress: SimProgress | None = None) -> Flight:
    """Spawn the node (DDS-isolated, sim time) unless --no-spawn, then fly.

    SpawnError if the node cannot be started, SimError if it fails or plans otherwise than the mirror.
    """
    sc = model.scenario
    with live_link(AIRCRAFT_STATE, spawn=not ns.no_spawn, namespace=ns.namespace, prefix="hg_sim",
                   values=sc.values, error=SimError) as (link, proc):
        lock = LockStep(link, sc.settings, proc, ns.timeout, getattr(progress, "note", None),
                        tick_wait=COMMAND_WAIT)
        return fly(lock, sc, model.aircraft, ns.speed, progress)


def self_test(aircraft: Any, quiet: bool) -> int:
    """Print the 20 deg bank step responses (right and left) against the bar; 0 if both meet it."""
    ok = True
    print(f"{aircraft.name}: 20 deg bank step from wings level at {aircraft.glide_speed:g} m/s, 600 m "
          f"(bar: 90 % within 2.5 s, overshoot <= 10 %, |sideslip| <= 2 deg)")
    for sign in (1.0, -1.0):
        r = aircraft.roll_step_response(step=math.radians(20.0 * sign))
        ok = ok and r.meets()
        print(f"  step {20.0 * sign:+.0f} deg: 90 % in {r.rise_time:.2f} s, overshoot {100 * r.overshoot:.1f} %, "
              f"max |sideslip| {math.degrees(r.max_sideslip):.2f} deg, settled (5 %) in {r.settling_time:.2f} s, "
              f"final error {math.degrees(r.final_error):+.2f} deg: {'meets the bar' if r.meets() else 'FAILS'}")
        if not quiet:
            for k in range(0, len(r.t), round(0.25 / (r.t[1] - r.t[0]))):
                print(f"    t {r.t[k]:5.2f} s  bank {math.degrees(r.bank[k]):+6.2f} deg  roll rate "
                      f"{math.degrees(r.roll_rate[k]):+6.2f} deg/s  sideslip {math.degrees(r.sideslip[k]):+5.2f} deg")
    return 0 if ok else 1


def write_outputs(flight: Flight, model: Model, ns: argparse.Namespace, r: dict[str, Any]) -> list[str]:
    """The --record, --report and --write-params outputs after the flight; the errors (the result is printed anyway)."""
    from homotopy_guidance.params import write_params_file

    outputs: list[tuple[str, str, Callable[[], Any]]] = []
    if ns.record:
        outputs.append(("record", ns.record,
                        lambda: record(flight, ns.record, model.scenario.settings.guidance.frame_id,
                                       model.scenario.windy)))
    if ns.report:
        outputs.append(("report", ns.report, lambda: report(flight, model.scenario, ns.report)))
    if ns.write_params:
        outputs.append(("params", ns.write_params, lambda: write_params_file(model.scenario.values, ns.write_params)))
    errors = []
    for key, path, write in outputs:
        try:
            write()
            r[key] = path
        except Exception as err:
            errors.append(f"cannot write the {key} {path}: {type(err).__name__}: {err}")
    return errors


def main(args: list[str] | None = None) -> int:
    """Console script ``homotopy_guidance_sim``: 0 when the bar is met, 1 when not, 2 on errors."""
    ns = parse_args(args)
    progress = SimProgress(enabled=not ns.quiet)
    try:
        # everything that can be checked is checked before the node starts and the flight is flown
        for option, path in (("--record", ns.record), ("--write-params", ns.write_params)):
            if path:
                check_output_path(path, option)
        if ns.report:
            check_report_path(ns.report)
        sc = scenario_of(ns)
        if sc.warning:
            print(f"{PROG}: warning: {sc.warning}", file=sys.stderr)
        model = with_glide_error(model_for(sc, ns.model, ns.jsbsim_root, progress.note), ns.glide_error)
        check_start(model)
        if ns.self_test:
            if ns.model == POINT_MASS:
                raise ScenarioError(f"--self-test needs a JSBSim model (--model {JSBSIM}NAME): the point mass "
                                    "has no autopilot loops")
            return self_test(model.aircraft, ns.quiet)
        flight = run(model, ns, progress)
    except (SimError, ScenarioError, OutputError, SpawnError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    r = result(flight, model.scenario, model.changed)
    errors = write_outputs(flight, model, ns, r)
    if print_outcome(r, ns.json, print_result, PROG, errors):
        return 2
    return 0 if r["meets_bar"] else 1


if __name__ == "__main__":
    sys.exit(main())
