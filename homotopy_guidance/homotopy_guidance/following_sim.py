"""A pure-Python closed loop (no ROS) that flies a plan with the path follower, to tune and to test it.

``python -m homotopy_guidance.following_sim [--model point_mass | jsbsim:NAME] [--period T]
[--damping Z] [--max-correction DEG] [--offset M]``

prints the response to a step offset of the path (``--offset`` m to the left of a straight path,
heading along it, wings level): overshoot, settling time and distance, the largest flown and
commanded bank and the command's largest rate. Each of ``--period``, ``--damping`` and
``--max-correction`` takes several values: one line per combination (a tuning sweep). The aircraft is any
:class:`~homotopy_guidance.aircraft.Aircraft`: the point mass or a JSBSim model, engine out.
Each tick the command is made from the state at its start and held for ``dt`` (as the sim's
lock step); the state's ground track and true airspeed are the law's track and speed.
"""

from __future__ import annotations

import argparse
import itertools
import math
from dataclasses import dataclass

import numpy as np

import homotopy_core as hc

from .aircraft import Aircraft, Environment, InitialState, PointMass, PointMassParameters
from .following import FollowingParams, PathFollower
from .frames import wrap_angle
from .planner import Plan, Status

SETTLING_BAND = 0.05
"""Settled: |cross-track| within this fraction of the step from then on."""
DT = 0.05
"""Command period (s): the node's default command_rate, 20 Hz."""


def synthetic_plan(arc_length: np.ndarray, curvature: np.ndarray, airspeed: float, x0: float = 0.0,
                   y0: float = 0.0, heading0: float = 0.0) -> Plan:
    """An OK plan along a curvature profile (1/m at each arc length, m), integrated from (x0, y0, heading0).

    The heading is the trapezoidal integral of the curvature; each segment runs ds at the mean of
    its end headings (on an arc, the chord's direction; its length ds is 2 R sin(dpsi / 2) to
    O(ds**3)). Bank angle and rate as the planner's.
    """
    ds = np.diff(arc_length)
    heading = heading0 + np.concatenate([[0.0], np.cumsum(0.5 * (curvature[1:] + curvature[:-1]) * ds)])
    mid = 0.5 * (heading[1:] + heading[:-1])
    x = x0 + np.concatenate([[0.0], np.cumsum(np.cos(mid) * ds)])
    y = y0 + np.concatenate([[0.0], np.cumsum(np.sin(mid) * ds)])
    rate = np.gradient(curvature, arc_length)
    return Plan(status=Status.OK, message="synthetic", frame_id="map", stamp=0.0, downrange=float(arc_length[-1]),
                airspeed=airspeed, arc_length=arc_length, x=x, y=y, heading=wrap_angle(heading), curvature=curvature,
                curvature_rate=rate, bank_angle=hc.bank_angle(curvature, airspeed),
                bank_rate=hc.bank_rate(curvature, rate, airspeed))


def straight_plan(length: float, airspeed: float, nodes: int = 101) -> Plan:
    """A straight plan east from the origin, ``length`` m."""
    s = np.linspace(0.0, length, nodes)
    return synthetic_plan(s, np.zeros(nodes), airspeed)


def arc_plan(radius: float, angle: float, airspeed: float, nodes: int = 201) -> Plan:
    """An arc from the origin heading east, ``angle`` rad long at ``radius`` m (> 0: a left turn)."""
    s = np.linspace(0.0, abs(radius * angle), nodes)
    return synthetic_plan(s, np.full(nodes, 1.0 / radius), airspeed)


@dataclass(frozen=True)
class Trace:
    """A flight along a plan, one row per command tick (the state at its start, the command held)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    bank: np.ndarray
    """Flown bank (rad)."""
    command: np.ndarray
    """Commanded bank (rad)."""
    correction: np.ndarray
    """The L1 correction in it (rad)."""
    cross_track: np.ndarray
    """m, + left of the path."""
    track_error: np.ndarray
    """rad."""
    arc_length: np.ndarray
    """Progress along the plan (m)."""


def fly_plan(aircraft: Aircraft, plan: Plan, start: InitialState, follower: PathFollower, duration: float,
             dt: float = DT, env: Environment | None = None) -> Trace:
    """Fly ``plan`` from ``start`` with ``follower`` for ``duration`` s, or until at its end or on the ground."""
    s = aircraft.reset(start, env if env is not None else Environment())
    follower.reset(s.bank)
    rows = []
    for _ in range(round(duration / dt)):
        c = follower.command(plan, s.x, s.y, s.heading, s.airspeed, dt)
        e = c.error
        rows.append((s.t, s.x, s.y, s.bank, c.bank, c.correction, e.cross_track, e.track_error, e.arc_length))
        if e.remaining <= 0.0 or s.on_ground:
            break
        s = aircraft.step(c.bank, c.bank_rate, dt)
    return Trace(*(np.array(column) for column in zip(*rows, strict=True)))


@dataclass(frozen=True)
class StepResponse:
    """The response to a step offset of the path (``offset`` m, + left)."""

    offset: float
    overshoot: float
    """Largest excursion to the other side of the path, as a fraction of the offset."""
    settling_time: float
    """s until |cross-track| stays within SETTLING_BAND x offset (NaN: never within the flight)."""
    settling_distance: float
    """Progress along the path (m) at the settling time."""
    max_bank: float
    """Largest flown |bank| (rad)."""
    max_command: float
    """Largest commanded |bank| (rad)."""
    max_command_rate: float
    """Largest |change of the command| / dt (rad/s)."""


def step_response(trace: Trace, offset: float, dt: float = DT) -> StepResponse:
    """The step-response figures of a flight that started ``offset`` m off a straight path."""
    y = trace.cross_track / offset
    outside = np.flatnonzero(np.abs(y) > SETTLING_BAND)
    settled = outside[-1] + 1 if outside.size else 0
    done = settled < y.size and outside.size < y.size
    return StepResponse(offset, max(0.0, float(-y.min())),
                        float(trace.t[settled]) if done else math.nan,
                        float(trace.arc_length[settled]) if done else math.nan,
                        float(np.abs(trace.bank).max()), float(np.abs(trace.command).max()),
                        float(np.abs(np.diff(trace.command)).max() / dt))


def fly_step(aircraft: Aircraft, params: FollowingParams, offset: float = 50.0, airspeed: float = 40.0,
             altitude: float = 1000.0, duration: float = 90.0, dt: float = DT) -> StepResponse:
    """The response to a step of ``offset`` m: a straight path east, the aircraft ``offset`` m north of its
    start, heading east, wings level, at ``airspeed`` m/s."""
    plan = straight_plan(airspeed * duration + 1000.0, airspeed)
    start = InitialState(0.0, offset, altitude, 0.0, airspeed)
    return step_response(fly_plan(aircraft, plan, start, PathFollower(params), duration, dt), offset, dt)


def point_mass(airspeed: float = 40.0) -> PointMass:
    """The point mass gliding at a light aircraft's 9.2 (bank lag 0.5 s, 15 deg/s)."""
    return PointMass(PointMassParameters(airspeed=airspeed, glide_ratio=9.2))


def _aircraft(model: str) -> tuple[Aircraft, float]:
    if model == "point_mass":
        return point_mass(), 40.0
    if model.startswith("jsbsim:"):
        from .jsbsim_aircraft import JSBSimAircraft

        ac = JSBSimAircraft(model.removeprefix("jsbsim:"))
        return ac, ac.glide_speed
    raise SystemExit(f"unknown model {model!r} (point_mass or jsbsim:NAME)")


def _line(params: FollowingParams, r: StepResponse) -> str:
    return (f"T {params.l1_period:5.1f} s  zeta {params.l1_damping:4.2f}  max_corr "
            f"{math.degrees(params.max_correction):4.1f} deg | overshoot {100 * r.overshoot:5.1f} %  settling "
            f"{r.settling_time:5.1f} s {r.settling_distance:6.0f} m  max bank flown "
            f"{math.degrees(r.max_bank):4.1f} cmd {math.degrees(r.max_command):4.1f} deg  max cmd rate "
            f"{math.degrees(r.max_command_rate):4.1f} deg/s")


def main(argv: list[str] | None = None) -> int:
    """The command line (module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m homotopy_guidance.following_sim", description=__doc__.split("\n")[0])
    ap.add_argument("--model", default="point_mass")
    ap.add_argument("--period", type=float, nargs="+", default=[FollowingParams.l1_period], help="s")
    ap.add_argument("--damping", type=float, nargs="+", default=[FollowingParams.l1_damping])
    ap.add_argument("--max-correction", type=float, nargs="+",
                    default=[math.degrees(FollowingParams.max_correction)], help="deg")
    ap.add_argument("--offset", type=float, default=50.0, help="m")
    ns = ap.parse_args(argv)
    aircraft, airspeed = _aircraft(ns.model)
    for bound, period, damping in itertools.product(ns.max_correction, ns.period, ns.damping):
        params = FollowingParams(period, damping, math.radians(bound))
        print(_line(params, fly_step(aircraft, params, ns.offset, airspeed)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
