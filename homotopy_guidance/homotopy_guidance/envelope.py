"""Certification sweep of the guidance over a seeded envelope of aircraft states (on Dask).

``homotopy_guidance_envelope [--states N] [--seed S] [--distance LOW [HIGH]] ... [--bound NAME]
[--energy [--glide-ratio E0] [--reserve R ...]] [--workers N | --scheduler ADDRESS] [--chunk-size N]
[--report FILE.md] [--json FILE] [--results FILE] [--resume] [--scaling] [--quiet]``, or
``--replay-state ID [same options] [--plot FILE]`` / ``--replay-json FILE [--plot FILE]`` to re-plan
one state in-process with the solver's full record.

It answers: over the states the aircraft can be in, where does the guidance give a flyable plan,
and is every plan it gives flyable? Every state is planned by exactly the node's code,
:meth:`homotopy_guidance.planner.Planner.plan` (both turns, the state's bank and roll-rate limits);
every OK plan is checked by :func:`homotopy_core.approach.verify.verify_path` (an OK plan that fails it is a
*false OK*), and every state is labelled feasible / marginal / infeasible by a pluggable
:class:`FeasibilityBound` chosen by name (``--bound``, registry :data:`BOUNDS`).

Two modes. Without ``--energy`` (the constrained-planning definitions) each state is planned with
its downrange given, no final and no planning margin, and labelled by :class:`DubinsBound`. With
``--energy`` (the energy-aware envelope, issue 17) each state is given a height instead, the one
whose wings-level glide is its sampled downrange over the arrival height (:class:`Energy`), and
planned in the node's glide mode with its energy defaults (arrival height, reserve, final, planning
margin); every OK plan is verified with the glide check too, and the default bound is
:class:`EnergyBound`. ``--reserve R1 R2 ...`` sweeps the same states once per reserve (one results
file each, on one cluster): the report's trade-off table gives, per reserve, the states feasible by
the bound, the OK plans, the coverage, the "short by" plans and the false OKs.

Design
------
- **Dimensions**: the envelope is the table :data:`DIMENSIONS`, one :class:`Dimension` per sampled
  quantity (its option, unit, default range and allowed range). A new dimension is one more entry
  at the end of the table, and its use in :meth:`EnvelopeState.sample` / :meth:`EnvelopeState.config`.
- **Seeding**: state ``i`` is drawn from ``numpy.random.default_rng([seed, i])`` (one uniform per
  dimension, in table order), so it depends on the seed, the ranges and its id only: not on the
  chunking, the number of workers or the order tasks run in. A dimension added at the end of the
  table leaves the earlier dimensions' draws of every state unchanged.
- **Chunks**: the ids still to plan are split into chunks of ``--chunk-size`` (default 100) ids;
  a task plans one chunk on a worker (each worker generates its states from the ids). Worker
  processes have one thread; the numba kernels are warmed up once per worker process
  (:func:`warm_worker`, run on every worker when the client connects, and a cached no-op in
  every task for workers that join later).
- **Labels** are computed in the client from the recorded states, so a bound registered in the
  client process (a test, a later issue) applies without re-deploying workers, and a finished
  results file can be re-labelled (``--resume`` on it plans nothing and reports again).
- **Resume**: each finished chunk is appended to the results file (JSON lines: a header with the
  sweep's seed and ranges and the workers' code fingerprint, then one line of records per chunk; a
  line cut short by a kill is ignored). SIGINT (Ctrl-C) stops the sweep keeping every finished chunk
  (exit code 130; the LocalCluster's workers ignore the terminal's SIGINT, the client closes them);
  ``--resume`` plans only the ids not in the file (the seed and ranges must match, and the workers'
  code, :func:`code_fingerprint`; ``--states`` may grow) and gives the same counts as an
  uninterrupted run.
- **Replay**: ``--replay-state ID`` re-plans one state in this process and prints the plan, its
  check, and the seed's homotopy on each turn branch of the state's problem solved with
  ``record=True`` (the path at every RK4 step of alpha); ``--plot`` draws those paths. With
  ``--energy`` it takes one ``--reserve``; ``--replay-json`` replays a state with the energy
  settings its file names, if any.
- **Several reserves** (``--energy --reserve R ...``): one :class:`SweepSpec` per reserve (its
  :class:`Energy` in the results file's header, so ``--resume`` continues each reserve's file), the
  chunks of all of them on one cluster; the report details the node's default reserve if it is swept
  (else the first) and tabulates all (``--scaling``, the 1 -> N timing, is the fixed mode's).

Exit codes: 0 done; 1 done with false OKs (the report is written); 2 usage or input error (one
line on stderr); 130 interrupted (``--stop-after-chunks`` simulates it, for tests).
"""

from __future__ import annotations

import argparse
import contextlib
import enum
import functools
import hashlib
import json
import logging
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np

import homotopy_core as hc
from homotopy_core.approach import verify as hc_verify
from homotopy_core.approach.dubins import radius_for, shortest_length, shortest_path
from homotopy_core.approach.verify import Verification, verify_path

from .air_path import MAX_WIND, air_runway
from .config import GuidanceConfig
from .energy import final_length, height_to_spend
from .outputs import OutputError, check_output_path, check_report_path
from .params import BY_FIELD, default
from .planner import Plan, Planner, StateSample, Status
from .wind import Wind

PROG = "homotopy_guidance_envelope"
ENERGY_BOUND = "energy"
"""The bound of an --energy sweep (:class:`EnergyBound`)."""
DEFAULT_SEED = 1
DEFAULT_STATES = 4000
DEFAULT_CHUNK = 100
"""States per task: ~0.3 s of planning, so scheduling costs ~1 % and the last tasks leave cores idle briefly."""
DEFAULT_JSON = "build/envelope/envelope.json"
RESULTS_SUFFIX = ".results.jsonl"
"""The results file is the JSON path with this suffix instead of ``.json`` (unless ``--results``)."""
RESULTS_FORMAT = "homotopy_guidance_envelope results 1"
FRAME_ID = "map"
RUNWAY_END = (0.0, 0.0, 0.0)
"""The threshold at the ENU origin, landing course 0: the ENU frame is the runway frame."""
PLANNER_CACHE = 64
"""Planners kept per worker process, one per (bank limit, roll-rate limit, energy setting)."""
TIMING_FIELDS = ("solve_time", "cpu_time")
"""Record fields that depend on the machine, left out when runs are compared."""
LOCAL_HTTP = "127.0.0.1:0"
"""The LocalCluster scheduler's HTTP server: loopback, any free port (a second cluster does not clash)."""
CONNECT_TIMEOUT = 30.0
"""s to connect to ``--scheduler``."""
EXIT_FALSE_OK, EXIT_USAGE, EXIT_INTERRUPTED = 1, 2, 130
PLANNING_PACKAGES = ("homotopy_core", "homotopy_guidance")
"""Packages whose source decides a state's record."""
FINGERPRINT_LENGTH = 16
MAX_DIFFERING = 20
"""Ids of states whose records differ between the 1- and the N-worker run, kept for the report."""
DEG = math.pi / 180.0
ARRIVAL_HEIGHT = default("arrival_height")
"""m over the threshold a gliding plan arrives at (the node's default, --energy)."""
INDUCED_SHARE = default("induced_share")
"""f of the glide model the node plans with (--energy): the glide check's."""
GROUND_DRIFT_TOL = 1.0
"""m: the ground path of a plan in a wind may differ this much from its air path drifted by the wind."""
SHORT_OF_ENERGY = "short by "
"""How the message of a plan INFEASIBLE for want of height starts (glide mode)."""


class UsageError(Exception):
    """A bad option or input file, with the reason for a person (exit code 2)."""


# ------------------------------------------------------------------------------ the envelope
@dataclass(frozen=True)
class Dimension:
    """One sampled quantity of the envelope: uniform in [low, high) (in ``unit``, SI x ``to_si``)."""

    name: str
    unit: str
    low: float
    high: float
    limits: tuple[float, float]
    """Closed interval any range must lie in (``unit``)."""
    help: str
    to_si: float = 1.0

    @property
    def option(self) -> str:
        return "--" + self.name.replace("_", "-")


def _schema_deg(field_name: str) -> tuple[float, float]:
    """The node's range of a limit parameter (rad or rad/s), in degrees."""
    p = BY_FIELD[field_name]
    return math.degrees(p.low), math.degrees(p.high)


DIMENSIONS: tuple[Dimension, ...] = (
    Dimension("distance", "m", 1000.0, 12000.0, (1.0, default("envelope_radius")),
              "distance from the threshold"),
    Dimension("bearing", "deg", -180.0, 180.0, (-360.0, 360.0),
              "direction threshold -> aircraft, counter-clockwise from the landing course (180: on the approach side)",
              DEG),
    Dimension("heading", "deg", -180.0, 180.0, (-360.0, 360.0),
              "aircraft heading, counter-clockwise from the landing course", DEG),
    Dimension("airspeed", "m/s", 30.0, 80.0, (1.0, BY_FIELD["airspeed"].high), "airspeed"),
    Dimension("max_bank", "deg", 30.0, 30.0, _schema_deg("max_bank"), "bank-angle limit", DEG),
    Dimension("max_roll_rate", "deg/s", 20.0, 20.0, _schema_deg("max_roll_rate"), "roll-rate limit", DEG),
    Dimension("initial_bank_fraction", "-", -0.5, 0.5, (-1.0, 1.0),
              "initial bank as a fraction of the state's bank limit", 1.0),
    Dimension("downrange_ratio", "-", 1.02, 6.0, (0.01, 100.0), "downrange (path length) / distance"),
    Dimension("wind_speed", "m/s", 0.0, 0.0, (0.0, MAX_WIND), "wind speed (the air mass's; 0: still air)"),
    Dimension("wind_direction", "deg", -180.0, 180.0, (-360.0, 360.0),
              "direction the wind blows toward, counter-clockwise from the landing course", DEG),
)
"""The envelope, in draw order: append new dimensions at the end (earlier draws then stay the same)."""
BY_DIMENSION = {d.name: d for d in DIMENSIONS}
CALM = {"wind_speed": 0.0, "wind_direction": 0.0}
"""The wind dimensions' values of a state recorded before they existed (still air)."""


def _number_text(v: float) -> str:
    """A float as a command-line token that reads back exactly."""
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


@dataclass(frozen=True)
class Energy:
    """The glide of an energy-aware sweep (``--energy``): its states have a height and are planned gliding.

    A state's height is the one whose wings-level glide is its sampled downrange over the arrival
    height, no reserve: ``z = runway elevation + arrival_height + downrange_ratio * distance /
    glide_ratio`` (:attr:`EnvelopeState.z`); its plan spends it less the arrival height and the
    reserve (:attr:`EnvelopeState.height_to_spend`).
    """

    glide_ratio: float = default("glide_ratio")
    """E0: the still-air, wings-level glide ratio (``--glide-ratio``)."""
    reserve: float = default("reserve")
    """glide.reserve [m]: height kept, not spent on path length (``--reserve``)."""

    def options(self) -> list[str]:
        """The command-line tokens that give this energy setting."""
        ratio = [] if self.glide_ratio == default("glide_ratio") else ["--glide-ratio", _number_text(self.glide_ratio)]
        return ["--energy", *ratio, "--reserve", _number_text(self.reserve)]

    def to_json(self) -> dict[str, float]:
        return {"glide_ratio": self.glide_ratio, "reserve": self.reserve}

    @classmethod
    def from_json(cls, data: Any) -> Energy:
        """From :meth:`to_json`'s form (UsageError if it is not one)."""
        try:
            return cls(float(data["glide_ratio"]), float(data["reserve"]))
        except (KeyError, TypeError, ValueError) as err:
            raise UsageError(f"not an energy setting ({type(err).__name__}: {err})") from err


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep samples: the seed, the number of states and each dimension's range (its unit); and with an
    ``energy``, the glide its states are planned with (``--energy``; None: the fixed downrange)."""

    seed: int = DEFAULT_SEED
    states: int = DEFAULT_STATES
    ranges: tuple[tuple[float, float], ...] = tuple((d.low, d.high) for d in DIMENSIONS)
    energy: Energy | None = None

    def state(self, state_id: int) -> EnvelopeState:
        """State ``state_id``: one uniform draw per dimension from ``default_rng([seed, state_id])``."""
        u = np.random.default_rng([self.seed, state_id]).random(len(DIMENSIONS))
        values = {d.name: float((lo + ui * (hi - lo)) * d.to_si)
                  for d, (lo, hi), ui in zip(DIMENSIONS, self.ranges, u, strict=True)}
        return EnvelopeState(state_id, values, self.energy)

    def range_of(self, name: str) -> tuple[float, float]:
        """(low, high) of dimension ``name``, in its unit."""
        return self.ranges[DIMENSIONS.index(BY_DIMENSION[name])]

    def compatible(self, other: SweepSpec) -> bool:
        """Whether the states and plans of ``other`` are this spec's (the number of states may differ)."""
        return self.seed == other.seed and self.ranges == other.ranges and self.energy == other.energy

    def options(self) -> list[str]:
        """The command-line tokens that give this spec's seed, non-default ranges and energy setting."""
        tokens = ["--seed", str(self.seed)]
        for d, (lo, hi) in zip(DIMENSIONS, self.ranges, strict=True):
            if (lo, hi) != (d.low, d.high):
                tokens += [d.option, _number_text(lo)] + ([_number_text(hi)] if hi != lo else [])
        return tokens + (self.energy.options() if self.energy else [])

    def to_json(self) -> dict[str, Any]:
        """The spec as JSON (``energy`` only in an energy-aware sweep's)."""
        data = {"seed": self.seed, "states": self.states,
                "ranges": {d.name: [lo, hi] for d, (lo, hi) in zip(DIMENSIONS, self.ranges, strict=True)},
                "units": {d.name: d.unit for d in DIMENSIONS}}
        return {**data, "energy": self.energy.to_json()} if self.energy else data

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SweepSpec:
        """The spec of a results file's header (UsageError if it is not one of this tool's)."""
        try:
            ranges = data["ranges"]
            if set(ranges) != set(BY_DIMENSION):
                raise UsageError(f"its dimensions {sorted(ranges)} are not this tool's {sorted(BY_DIMENSION)}")
            energy = Energy.from_json(data["energy"]) if data.get("energy") is not None else None
            return cls(int(data["seed"]), int(data["states"]),
                       tuple((float(ranges[d.name][0]), float(ranges[d.name][1])) for d in DIMENSIONS), energy)
        except (KeyError, TypeError, ValueError, IndexError) as err:
            raise UsageError(f"not a sweep specification ({type(err).__name__}: {err})") from err


@dataclass(frozen=True)
class EnvelopeState:
    """One sampled state: its id and each dimension's value (SI: m, rad, m/s, rad/s, ratios); with an
    ``energy``, a state of an energy-aware sweep (it has a height and is planned gliding)."""

    id: int
    values: dict[str, float] = field(compare=True)
    energy: Energy | None = None

    @property
    def distance(self) -> float:
        return self.values["distance"]

    @property
    def x(self) -> float:
        """Runway frame (= ENU here) east of the threshold [m]."""
        return self.distance * math.cos(self.values["bearing"])

    @property
    def y(self) -> float:
        return self.distance * math.sin(self.values["bearing"])

    @property
    def heading(self) -> float:
        return self.values["heading"]

    @property
    def airspeed(self) -> float:
        return self.values["airspeed"]

    @property
    def max_bank(self) -> float:
        return self.values["max_bank"]

    @property
    def max_roll_rate(self) -> float:
        return self.values["max_roll_rate"]

    @property
    def bank0(self) -> float:
        """Initial bank [rad] (REP-103 roll)."""
        return self.values["initial_bank_fraction"] * self.max_bank

    @property
    def wind(self) -> Wind:
        """The air mass's velocity (m/s, ENU = the runway frame here, blowing toward)."""
        speed, toward = self.values["wind_speed"], self.values["wind_direction"]
        return Wind(speed * math.cos(toward), speed * math.sin(toward)) if speed > 0.0 else Wind()

    @property
    def horizontal_airspeed(self) -> float:
        """V_h [m/s]: the airspeed in the fixed mode, V cos(gamma) = V / hypot(1, 1/E0) gliding."""
        v = self.airspeed
        return v if self.energy is None else v / math.hypot(1.0, 1.0 / self.energy.glide_ratio)

    @property
    def air_heading(self) -> float:
        """The air heading [rad] that makes good the state's heading (its ground track) in its wind:
        ``chi0 - asin(W_cross(chi0) / V_h)`` (the heading itself in still air)."""
        w = self.wind
        return self.heading - math.asin((-w.east * math.sin(self.heading) + w.north * math.cos(self.heading))
                                        / self.horizontal_airspeed)

    def air_threshold(self, length: float) -> tuple[float, float, float]:
        """Where the air mass has the threshold when an air path of ``length`` m reaches it (``-W T``, T =
        length / V_h; m, runway frame) and the air heading ``-asin(W_cross / V_h)`` that flies the course 0
        over the ground: the end of the air path (the threshold itself in still air)."""
        w, t = self.wind, length / self.horizontal_airspeed
        return -w.east * t, -w.north * t, -math.asin(w.north / self.horizontal_airspeed)

    @property
    def z(self) -> float:
        """Height [m] (ENU z): the runway's without an energy (not used in the fixed downrange mode); with one,
        the height whose wings-level glide is ``downrange_ratio * distance`` over the arrival height."""
        if self.energy is None:
            return RUNWAY_END[2]
        return RUNWAY_END[2] + ARRIVAL_HEIGHT + self.values["downrange_ratio"] * self.distance / self.energy.glide_ratio

    @property
    def height_to_spend(self) -> float:
        """Energy height [m] a gliding plan spends (NaN without an energy): z above the runway less the arrival
        height and the reserve (no speed to lose: the plan flies the state's airspeed)."""
        if self.energy is None:
            return math.nan
        return height_to_spend(self.z - RUNWAY_END[2], 0.0, ARRIVAL_HEIGHT, self.energy.reserve)

    @property
    def downrange(self) -> float:
        """The path length [m] the state has: ``downrange_ratio * distance``, given (fixed mode); with an energy,
        the glide length available, E0 * :attr:`height_to_spend` (wings level: the longest path a plan may fly)."""
        if self.energy is None:
            return self.values["downrange_ratio"] * self.distance
        return self.energy.glide_ratio * self.height_to_spend

    def sample(self) -> StateSample:
        """The state as the node receives it (z is not used in the fixed downrange mode)."""
        return StateSample(0.0, FRAME_ID, self.x, self.y, self.z, self.heading, self.airspeed, self.bank0)

    def config(self) -> GuidanceConfig:
        return config_for(self.max_bank, self.max_roll_rate, self.energy, self.wind)

    def planner(self) -> Planner:
        """This process's planner for the state's limits, energy setting and wind."""
        return planner_for(self.max_bank, self.max_roll_rate, self.energy).in_wind(self.wind)

    def to_json(self) -> dict[str, Any]:
        data = {"id": self.id, **self.values}
        return {**data, "energy": self.energy.to_json()} if self.energy else data

    @classmethod
    def from_json(cls, data: Any) -> EnvelopeState:
        """From :meth:`to_json`'s form, or a record / failing-state entry holding it under ``state`` (and its
        energy setting, if any, under ``energy``)."""
        if isinstance(data, dict) and isinstance(data.get("state"), dict):
            data = {"id": data.get("id", -1), **data["state"], "energy": data.get("energy")}
        if not isinstance(data, dict):
            raise UsageError("a state must be a JSON object with the dimensions' values")
        data = {**CALM, **data}
        missing = [d.name for d in DIMENSIONS if d.name not in data]
        if missing:
            raise UsageError(f"the state has no {', '.join(missing)}")
        energy = Energy.from_json(data["energy"]) if data.get("energy") is not None else None
        try:
            values = {d.name: float(data[d.name]) for d in DIMENSIONS}
            return cls(int(data.get("id", -1)), values, energy)
        except (TypeError, ValueError) as err:
            raise UsageError(f"a state value is not a number: {err}") from err


def config_for(max_bank: float, max_roll_rate: float, energy: Energy | None = None,
               wind: Wind = Wind()) -> GuidanceConfig:  # noqa: B008 -- a frozen dataclass
    """The guidance configuration of a state's limits: runway at the origin, course 0, both turns, in ``wind``
    (the ``wind.*`` parameters).

    Without ``energy``: the downrange given (fixed mode), no final and no planning margin, so that the
    plan's problem is the one the bounds D and "feasible" are defined on (the constrained-planning
    definitions). With it: the node's glide mode with its energy defaults (arrival height, final,
    planning margin, induced share), the sweep's glide ratio and reserve.
    """
    if energy is None:
        return GuidanceConfig(frame_id=FRAME_ID, runway_x=0.0, runway_y=0.0, runway_course=0.0,
                              max_bank=max_bank, max_roll_rate=max_roll_rate, turn="auto", downrange_mode="fixed",
                              final_length=0.0, planning_margin=0.0, wind_east=wind.east, wind_north=wind.north)
    return GuidanceConfig(frame_id=FRAME_ID, runway_x=0.0, runway_y=0.0, runway_course=0.0,
                          max_bank=max_bank, max_roll_rate=max_roll_rate, turn="auto", downrange_mode="glide",
                          glide_ratio=energy.glide_ratio, reserve=energy.reserve,
                          wind_east=wind.east, wind_north=wind.north)


# ------------------------------------------------------------------------------ feasibility bounds
class Label(str, enum.Enum):
    """What a bound says of a state."""

    FEASIBLE = "feasible"
    MARGINAL = "marginal"
    INFEASIBLE = "infeasible"


class BoundResult(NamedTuple):
    """A bound's verdict on one state, with its numbers [m]."""

    label: Label
    shortest: float
    """D: no flyable path is shorter."""
    required: float
    """The least downrange the bound calls feasible."""


class FeasibilityBound(Protocol):
    """A definition of which states the guidance must plan (registered by name in :data:`BOUNDS`)."""

    name: str
    description: str

    def label(self, state: EnvelopeState) -> BoundResult:
        """The label of ``state`` and the bound's numbers."""
        ...


FEASIBLE_RATIO = 1.15
"""Feasible needs a downrange of at least this multiple of D ..."""
ROLL_TURNS = 4.0
"""... and of D plus the path flown during this many full-limit roll-ins (4 V max_bank / max_roll_rate),
plus the roll-out from the initial bank (V |bank0| / max_roll_rate)."""


@dataclass(frozen=True)
class DubinsBound:
    """The project's definition: D is the Dubins length with the bank limit's turn radius (in a wind, to the
    moving target of the state's downrange L: :func:`moving_target_shortest`)."""

    name: str = "dubins"
    description: str = (
        "D = Dubins shortest path with R = V^2 / (g tan max_bank) to the threshold on the runway heading (in a wind: "
        "in the air mass, to the moving target of the state's downrange); "
        f"feasible: downrange >= max({FEASIBLE_RATIO:g} D, D + {ROLL_TURNS:g} V max_bank / max_roll_rate "
        "+ V |bank0| / max_roll_rate); marginal: D <= downrange below that; infeasible: downrange < D")

    def label(self, state: EnvelopeState) -> BoundResult:
        v, rate = state.airspeed, state.max_roll_rate
        d = moving_target_shortest(state, radius_for(v, state.max_bank), state.downrange)
        required = max(FEASIBLE_RATIO * d, d + ROLL_TURNS * v * state.max_bank / rate + v * abs(state.bank0) / rate)
        return BoundResult(label_for(state.downrange, d, required), d, required)


@dataclass(frozen=True)
class EnergyBound:
    """The energy-aware definition (``--energy``): the glide length available against D_E.

    - L = E0 (z - arrival_height - reserve) (:attr:`EnvelopeState.downrange`) is the longest path the
      glide allows: a path of length l costs (l + f (V^2/g)^2 int kappa^2 ds) / E0 >= l / E0 of height.
    - D_E = the final + the Dubins length to the final point with the planner's turn radius (the
      planning bank b_p = max_bank - planning_margin at the state's airspeed), the planner's own
      ``Plan.shortest`` (:func:`final_approach`): no path the planner may plan is shorter.
    - So L < D_E is *infeasible*: no plan has the energy. *Feasible*: L >= max(1.15 D_E, D_E + 4 V b_p / p
      + V |bank0| / p) + T, the fixed bound's room for the roll-ins at the planning bank (p the
      roll-rate limit), plus T = f (V^2/g)^2 theta / R_p = f (V^2/g) tan(b_p) theta, the wings-level length
      the turns of that Dubins path (total turn angle theta on the radius R_p) cost by the glide model.
      *Marginal* between, and so is a state that would be feasible but is below ``final.min_height``,
      where the node makes no new plan by design.
    - Coverage is computed on the feasible states: the lower bound D_E is exact for the planner's problem
      (:func:`final_approach`), the margins above it are the project's definition of "must be planned".
    """

    name: str = ENERGY_BOUND
    description: str = (
        "L = E0 (z - arrival_height - reserve), the glide length available; D_E = final + Dubins shortest path to "
        "the final point with R_p = V^2 / (g tan b_p), b_p = max_bank - planning_margin (Plan.shortest); feasible: "
        f"L >= max({FEASIBLE_RATIO:g} D_E, D_E + {ROLL_TURNS:g} V b_p / max_roll_rate + V |bank0| / max_roll_rate) "
        "+ f (V^2/g) tan(b_p) theta (theta: the Dubins path's total turn angle; what its turns cost by the glide "
        "model) and not below final.min_height; marginal: D_E <= L below that; infeasible: L < D_E")

    def label(self, state: EnvelopeState) -> BoundResult:
        if state.energy is None:
            raise ValueError("the energy bound labels the states of an --energy sweep only")
        planner = state.planner()
        shortest, turns = final_approach(planner, state)
        v, rate = state.airspeed, state.max_roll_rate
        rolls = ROLL_TURNS * v * planner.cfg.planning_bank / rate + v * abs(state.bank0) / rate
        required = max(FEASIBLE_RATIO * shortest, shortest + rolls) + turns
        label = label_for(state.downrange, shortest, required)
        if label is Label.FEASIBLE and state.z - RUNWAY_END[2] < planner.cfg.final_min_height:
            label = Label.MARGINAL
        return BoundResult(label, shortest, required)


def final_approach(planner: Planner, state: EnvelopeState) -> tuple[float, float]:
    """D_E [m] of a state and what the turns of its Dubins path cost [m of wings-level length] (:class:`EnergyBound`).

    D_E: the final plus the Dubins shortest path to the final point with the planner's turn radius, on
    :meth:`Planner.problem` for the state's glide length (the numbers of ``Plan.shortest``, in the same
    order; in a wind the final point of the air runway of that length and the final's air length,
    :func:`~homotopy_guidance.air_path.air_runway`); the cost: the glide model's
    :meth:`~homotopy_guidance.energy.GlideModel.turn_length` of int kappa^2 ds = theta / R_p.
    """
    sample = state.sample()
    problem, unit = planner.problem(sample, state.downrange), planner._unit(sample)
    radius = problem.limits.radius
    path = shortest_path(problem.x0, problem.y0, problem.psi0, radius)
    xr, yr = planner.cfg.threshold.to_runway(sample.x, sample.y)
    final = final_length(float(xr), float(yr), planner.cfg.final_length)
    final = air_runway(planner.cfg.threshold, state.wind, state.horizontal_airspeed, state.downrange, final).final
    turned = sum(length for piece, length in zip(path.word, path.segments, strict=True) if piece != "S") / radius
    return path.length * unit + final, planner.glide.turn_length(turned / (radius * unit), sample.airspeed)


def moving_target_shortest(state: EnvelopeState, radius: float, length: float) -> float:
    """D [m]: the Dubins length (turn radius ``radius`` m) from the state at its air heading to the end of its air
    path of ``length`` m (:meth:`EnvelopeState.air_threshold`; the threshold in still air); infinite in a wind
    at or above the horizontal airspeed (no ground track holds)."""
    if state.wind.speed >= state.horizontal_airspeed:
        return math.inf
    tx, ty, course = state.air_threshold(length)
    c, s = math.cos(course), math.sin(course)
    dx, dy = state.x - tx, state.y - ty
    return shortest_length(c * dx + s * dy, -s * dx + c * dy, state.air_heading - course, radius)


def label_for(downrange: float, shortest: float, required: float) -> Label:
    """Feasible at or above ``required``, infeasible below ``shortest``, marginal between."""
    if downrange >= required:
        return Label.FEASIBLE
    return Label.INFEASIBLE if downrange < shortest else Label.MARGINAL


BOUNDS: dict[str, FeasibilityBound] = {}
DEFAULT_BOUND = "dubins"
"""The bound of a fixed-downrange sweep (that of an --energy sweep: :data:`ENERGY_BOUND`)."""


def register_bound(bound: FeasibilityBound) -> None:
    """Make ``bound`` selectable by ``--bound NAME`` (a later registration of a name replaces it)."""
    BOUNDS[bound.name] = bound


def default_bound(energy: bool) -> str:
    """The bound's name without ``--bound``: :data:`ENERGY_BOUND` for an --energy sweep, else :data:`DEFAULT_BOUND`."""
    return ENERGY_BOUND if energy else DEFAULT_BOUND


def bound_named(name: str) -> FeasibilityBound:
    """The registered bound ``name`` (UsageError naming the known ones)."""
    if name not in BOUNDS:
        raise UsageError(f"unknown bound {name!r} (known: {', '.join(sorted(BOUNDS))})")
    return BOUNDS[name]


register_bound(DubinsBound())
register_bound(EnergyBound())


# ------------------------------------------------------------------------------ planning a state (workers)
@functools.lru_cache(maxsize=PLANNER_CACHE)
def planner_for(max_bank: float, max_roll_rate: float, energy: Energy | None = None) -> Planner:
    """This process's planner for a pair of limits and an energy setting (:func:`config_for`)."""
    return Planner(config_for(max_bank, max_roll_rate, energy))


def code_fingerprint() -> str:
    """Digest of the source of every module of :data:`PLANNING_PACKAGES` this process has imported.

    Called in a worker before it plans (:func:`warm_worker`), where the modules imported are those of
    this module's imports, the same in every worker. Runs compared or resumed must plan with the same
    code: the planner is changed while sweeps run.
    """
    modules = sorted(name for name in sys.modules if name.split(".")[0] in PLANNING_PACKAGES)
    digest = hashlib.sha256()
    for name in modules:
        path = getattr(sys.modules[name], "__file__", None)
        if path:
            digest.update(name.encode() + b"\0" + Path(path).read_bytes())
    return digest.hexdigest()[:FINGERPRINT_LENGTH]


@functools.cache
def warm_worker() -> str:
    """Compile and exercise the solver once in this process (later calls do nothing); its code fingerprint."""
    fingerprint = code_fingerprint()
    Planner(GuidanceConfig()).warm_up()
    return fingerprint


def verify_plan(plan: Plan, state: EnvelopeState) -> Verification:
    """The project's independent check of a plan's published arrays against the state and its limits.

    With an energy, the glide check too: the path (its length is the plan's) must cost by the glide model
    the height the state has to spend, :attr:`EnvelopeState.height_to_spend` (the sweep's own number, not
    the plan's ``Plan.height_to_spend``), so that it arrives with the reserve over the arrival height.
    In a wind the check is on the air path (``air_x``, ``air_y``, ``air_heading``), from the state at its
    air heading to the moving target (:meth:`EnvelopeState.air_threshold`, computed here from the state's
    wind, not the planner's), and the ground path must be that air path drifted by the wind
    (:func:`ground_failures`).
    """
    energy = state.energy
    glide = None if energy is None else (state.height_to_spend, energy.glide_ratio, INDUCED_SHARE)
    length = state.downrange if energy is None else plan.downrange
    windy = state.wind != Wind()
    check = verify_path(
        plan.arc_length, plan.air_x if windy else plan.x, plan.air_y if windy else plan.y,
        plan.air_heading if windy else plan.heading, plan.curvature, plan.curvature_rate, plan.bank_angle,
        start=(state.x, state.y, state.air_heading), end=state.air_threshold(length) if windy else RUNWAY_END,
        length=length, airspeed=plan.airspeed, max_bank=state.max_bank, max_roll_rate=state.max_roll_rate,
        glide=glide,
    )
    more = ground_failures(plan, state, length) if windy else []
    return replace(check, ok=check.ok and not more, failures=check.failures + tuple(more)) if more else check


def ground_failures(plan: Plan, state: EnvelopeState, length: float) -> list[str]:
    """Why the ground path of a plan in a wind is not its air path drifted onto the ground (``p_a + W s / V_h``,
    within :data:`GROUND_DRIFT_TOL`) ending at the threshold along the course (the verification's end
    tolerances); [] if it is."""
    w, vh = state.wind, state.horizontal_airspeed
    t = np.asarray(plan.arc_length) / vh
    drift = float(np.max(np.hypot(plan.x - (plan.air_x + w.east * t), plan.y - (plan.air_y + w.north * t))))
    end = math.hypot(plan.x[-1] - RUNWAY_END[0], plan.y[-1] - RUNWAY_END[1])
    track = abs(math.remainder(float(plan.heading[-1]) - RUNWAY_END[2], 2.0 * math.pi))
    end_tol = max(hc_verify.END_POSITION_TOL, hc_verify.END_POSITION_REL_TOL * length)
    failures = []
    if not drift <= GROUND_DRIFT_TOL:
        failures.append(f"ground path is {drift:.3g} m from the air path drifted by the wind "
                        f"(tol {GROUND_DRIFT_TOL:g})")
    if not end <= end_tol:
        failures.append(f"ground path ends {end:.3g} m from the threshold (tol {end_tol:.3g})")
    if not track <= hc_verify.END_HEADING_TOL:
        failures.append(f"ground track at the threshold is {math.degrees(track):.3g} deg off the course "
                        f"(tol {math.degrees(hc_verify.END_HEADING_TOL):g})")
    return failures


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def outcome(state: EnvelopeState, plan: Plan) -> dict[str, Any]:
    """The JSON record of a state's plan (verified when OK); NaN numbers are None."""
    check = verify_plan(plan, state) if plan.ok else None
    return {
        "id": state.id,
        "state": dict(state.values),
        "status": plan.status.name,
        "message": plan.message,
        "source": plan.source,
        "stage": getattr(plan, "stage", ""),  # the planning stage, where the planner names it
        "turn": plan.turn_direction,
        "solve_time": plan.solve_time,
        "linear_solves": plan.linear_solves,
        "linear_solve_bound": plan.linear_solve_bound,
        "shortest": _finite_or_none(plan.shortest),
        "verified": None if check is None else check.ok,
        "failures": [] if check is None else list(check.failures),
        **({"energy": state.energy.to_json()} if state.energy else {}),
    }


def is_false_ok(record: dict[str, Any]) -> bool:
    """An OK plan that fails the verification."""
    return record["status"] == Status.OK.name and record["verified"] is False


def verified_ok(record: dict[str, Any]) -> bool:
    """An OK plan that passes the verification."""
    return record["status"] == Status.OK.name and record["verified"] is True


def short_of_energy(record: dict[str, Any]) -> bool:
    """An INFEASIBLE plan for want of height ("short by X m of height ...", glide mode)."""
    return record["status"] == Status.INFEASIBLE.name and record["message"].startswith(SHORT_OF_ENERGY)


def plan_state(state: EnvelopeState) -> tuple[Plan, dict[str, Any]]:
    """Plan one state exactly as the node does, with the downrange given (with an energy: gliding, the
    length from the height); the plan and its record.

    The record's ``cpu_time`` is this thread's CPU time for the plan and its check [s]: unlike the
    wall time, it does not grow when other processes share the core.
    """
    t0 = time.thread_time()
    planner = state.planner()
    plan = planner.plan(state.sample(), downrange=state.downrange if state.energy is None else 0.0)
    record = outcome(state, plan)
    record["cpu_time"] = time.thread_time() - t0
    return plan, record


def run_chunk(spec: SweepSpec, ids: Sequence[int]) -> list[dict[str, Any]]:
    """A task: plan the states ``ids`` of ``spec`` (in this worker process) and return their records."""
    warm_worker()
    return [plan_state(spec.state(i))[1] for i in ids]


def comparable(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Records by id without the timing fields: equal for equal runs on any machine and cluster."""
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in sorted(records, key=lambda r: r["id"])]


# ------------------------------------------------------------------------------ results file
def _read_results(path: Path, spec: SweepSpec) -> tuple[dict[int, dict[str, Any]], str]:
    """The records (ids < spec.states) of a results file made with ``spec``'s seed and ranges, and its code."""
    try:
        lines = path.read_text().splitlines()
        header = json.loads(lines[0]) if lines else {}
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise UsageError(f"cannot resume from {path}: {err}") from err
    if not isinstance(header, dict) or header.get("format") != RESULTS_FORMAT:
        raise UsageError(f"cannot resume from {path}: not a results file of {PROG}")
    try:
        theirs = SweepSpec.from_json(header.get("spec"))
    except UsageError as err:
        raise UsageError(f"cannot resume from {path}: {err}") from err
    if not spec.compatible(theirs):
        raise UsageError(f"cannot resume from {path}: it was made with other options ({' '.join(theirs.options())}); "
                         "give the same seed and ranges, or run without --resume to start over")
    done: dict[int, dict[str, Any]] = {}
    for line in lines[1:]:
        try:
            records = json.loads(line)["records"]
        except (json.JSONDecodeError, KeyError, TypeError):
            continue  # a line cut short by a kill: its states are planned again
        done.update({r["id"]: r for r in records if r["id"] < spec.states})
    return done, str(header.get("code", ""))


class Recorder:
    """A sweep's records: those of the results file resumed, then each finished chunk, appended to the file.

    The file: a header line (format, spec, the workers' code fingerprint), then one line of records per
    chunk. It is (re)written when the cluster is up (:meth:`start`), so that it names the code that plans.
    """

    def __init__(self, path: Path, spec: SweepSpec, resume: bool) -> None:
        self.path, self.spec = path, spec
        self.done, self.code = _read_results(path, spec) if resume and path.exists() else ({}, "")
        self._file: Any = None

    def start(self, code: str) -> None:
        """The workers plan with ``code``: the file afresh, with the records kept as its first chunk."""
        if self.code and code != self.code:
            raise UsageError(f"cannot resume from {self.path}: it was planned with other planning code ({self.code}, "
                             f"now {code}); run without --resume to start over")
        self.code = code
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w") as f:
            f.write(json.dumps({"format": RESULTS_FORMAT, "spec": self.spec.to_json(), "code": code}) + "\n")
            if self.done:
                f.write(json.dumps({"records": [self.done[i] for i in sorted(self.done)]}) + "\n")
        tmp.replace(self.path)
        self._file = self.path.open("a")

    def keep(self, records: list[dict[str, Any]]) -> None:
        """One finished chunk, on disk (flushed) before the next one is taken."""
        self._file.write(json.dumps({"records": records}) + "\n")
        self._file.flush()
        self.done.update({r["id"]: r for r in records})

    def close(self) -> None:
        if self._file is not None:
            self._file.close()


# ------------------------------------------------------------------------------ Dask
class SweepStoppedError(Exception):
    """``--stop-after-chunks`` reached: the sweep stops as an interrupt would."""


class Progress:
    """A progress bar on stderr: one updating line on a terminal, else a line per tenth."""

    WIDTH = 30
    PERIOD = 0.2
    """s between redraws on a terminal."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        self.total, self.enabled = total, enabled and total > 0
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self._last, self._tenth = 0.0, 0

    def __call__(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        finished = done >= self.total
        if self.tty and not finished and now - self._last < self.PERIOD:
            return
        if not self.tty and not finished and 10 * done < (self._tenth + 1) * self.total:
            return
        self._last, self._tenth = now, 10 * done // self.total
        rate = done / max(now - self.t0, 1e-9)
        bar = "#" * round(self.WIDTH * done / self.total)
        left = (self.total - done) / rate if rate > 0 else math.inf
        text = (f"{PROG}: [{bar:<{self.WIDTH}}] {done}/{self.total} states ({100.0 * done / self.total:.0f}%), "
                f"{rate:.0f} plans/s, {left:.0f} s left")
        end = "\n" if finished or not self.tty else ""
        print(("\r" if self.tty else "") + text, end=end, file=sys.stderr, flush=True)


class _UnmadeFutureCancel(logging.Filter):
    """Drops the one log record of distributed's ``sync`` (2026.11.0) cancelling, on a Ctrl-C, a future it had
    not made yet: its ``cancel`` callback raises NameError and tornado logs it with a traceback. Nothing is
    lost (the wait it belonged to was interrupted anyway); the user sees the sweep's own message only."""

    def filter(self, record: logging.LogRecord) -> bool:
        error = record.exc_info[1] if record.exc_info else None
        return not (isinstance(error, NameError) and "sync.<locals>.cancel" in record.getMessage())


_TORNADO_LOG = logging.getLogger("tornado.application")
"""Where tornado logs an exception of a callback of the client's event loop."""


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored meanwhile (in the main thread): worker processes started now inherit it, so a Ctrl-C
    at the terminal reaches only this process, which keeps the finished chunks and closes the cluster."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def dask_client(workers: int, scheduler: str | None) -> Iterator[tuple[Any, str]]:
    """A Dask client of a new LocalCluster (processes, one thread each) or of ``scheduler``, its workers
    warmed, and their code fingerprint (UsageError if they differ)."""
    from dask.distributed import Client, LocalCluster

    if not any(isinstance(f, _UnmadeFutureCancel) for f in _TORNADO_LOG.filters):
        _TORNADO_LOG.addFilter(_UnmadeFutureCancel())
    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        else:
            with _sigint_ignored():
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=LOCAL_HTTP, silence_logs=logging.ERROR)
            client = Client(cluster)
    except (OSError, TimeoutError, RuntimeError) as err:  # RuntimeError: a LocalCluster worker did not start
        raise UsageError(f"cannot start or reach the Dask cluster: {err}") from err
    try:
        codes = set(client.run(warm_worker).values())
        if len(codes) != 1:
            raise UsageError(f"the workers plan with different code ({', '.join(sorted(codes))}): it changed on disk "
                             "while they started, or they run different installs")
        yield client, codes.pop()
    finally:
        with contextlib.suppress(Exception):  # a cluster hit by the same Ctrl-C: nothing left to keep
            client.close()
            if cluster is not None:
                cluster.close()


def cores(client: Any) -> int:
    """Worker threads of the cluster (= worker cores: one thread per worker process)."""
    return sum(w["nthreads"] for w in client.scheduler_info()["workers"].values())


class Job(NamedTuple):
    """One sweep of a run (a reserve of an --energy run): its spec, the ids left to plan, its recorder."""

    spec: SweepSpec
    todo: Sequence[int]
    recorder: Any  # a Recorder or a _Collector


def sweep(client: Any, jobs: Sequence[Job], chunk_size: int,
          on_chunk: Callable[[Job, list[dict[str, Any]]], None], stop_after: int = 0) -> float:
    """Plan each job's ids ``todo`` in chunks on the cluster, ``on_chunk(job, records)`` per finished chunk;
    the wall time [s].

    KeyboardInterrupt (or :class:`SweepStoppedError` after ``stop_after`` > 0 chunks) cancels the rest.
    """
    from dask.distributed import as_completed

    t0 = time.perf_counter()
    chunks = [(job, list(job.todo[i:i + chunk_size])) for job in jobs for i in range(0, len(job.todo), chunk_size)]
    futures = [client.submit(run_chunk, job.spec, ids, pure=False) for job, ids in chunks]
    job_of = {future.key: job for future, (job, _) in zip(futures, chunks, strict=True)}
    try:
        for finished, future in enumerate(as_completed(futures), start=1):
            on_chunk(job_of[future.key], future.result())
            if stop_after and finished >= stop_after and finished < len(futures):
                raise SweepStoppedError
    finally:
        client.cancel([f for f in futures if not f.done()])
    return time.perf_counter() - t0


@dataclass
class Throughput:
    """A timed sweep: plans and worker cores over the wall time of the planning (after the warm-up)."""

    plans: int
    cores: int
    seconds: float
    planner_seconds: float = 0.0
    """Sum of the plans' own ``solve_time``."""
    cpu_seconds: float = 0.0
    """Sum of the workers' CPU time for the plans and their checks (records' ``cpu_time``)."""

    @property
    def per_core(self) -> float:
        return self.plans / self.seconds / self.cores if self.seconds > 0 and self.plans else math.nan

    @property
    def per_cpu_second(self) -> float:
        """Plans per CPU-second of a worker: the throughput per core of a core not shared with other work."""
        return self.plans / self.cpu_seconds if self.cpu_seconds > 0 else math.nan

    @property
    def availability(self) -> float:
        """Fraction of the worker cores' wall time the workers got the CPU (the rest went to other processes
        or to waiting for tasks)."""
        return self.cpu_seconds / (self.seconds * self.cores) if self.seconds > 0 and self.plans else math.nan

    @property
    def planner_share(self) -> float:
        """Fraction of the worker cores' wall time spent in ``Planner.plan`` (the rest: the sweep's own work)."""
        return self.planner_seconds / (self.seconds * self.cores) if self.seconds > 0 and self.plans else math.nan

    def to_json(self) -> dict[str, Any]:
        return {"plans": self.plans, "cores": self.cores, "seconds": self.seconds,
                "plans_per_s_per_core": self.per_core, "planner_seconds": self.planner_seconds,
                "planner_share": self.planner_share, "cpu_seconds": self.cpu_seconds,
                "plans_per_cpu_second": self.per_cpu_second, "cpu_availability": self.availability}


class ClusterOptions(NamedTuple):
    """Where and how a sweep runs."""

    workers: int
    scheduler: str | None
    chunk_size: int
    stop_after: int = 0


def timed_sweep(jobs: Sequence[Job], options: ClusterOptions, progress: Progress) -> Throughput:
    """Plan the jobs' ``todo`` on a cluster of their own: each ``job.recorder.start(code)`` once it is up,
    ``job.recorder.keep`` per finished chunk of the job, with the progress bar; the throughput."""
    plans = sum(len(job.todo) for job in jobs)
    if not plans:
        return Throughput(0, 0, 0.0)
    planned, planner_seconds, cpu_seconds = [0], [0.0], [0.0]

    def chunk_done(job: Job, records: list[dict[str, Any]]) -> None:
        job.recorder.keep(records)
        planned[0] += len(records)
        planner_seconds[0] += sum(r["solve_time"] for r in records)
        cpu_seconds[0] += sum(r["cpu_time"] for r in records)
        progress(planned[0])

    with dask_client(options.workers, options.scheduler) as (client, code):
        for job in jobs:
            job.recorder.start(code)
        n = cores(client)
        progress.t0 = time.perf_counter()
        seconds = sweep(client, jobs, options.chunk_size, chunk_done, options.stop_after)
    return Throughput(plans, n, seconds, planner_seconds[0], cpu_seconds[0])


class _Collector:
    """A recorder that only keeps the records in memory (the scaling run)."""

    def __init__(self) -> None:
        self.records: list[dict[str, Any]] = []
        self.code = ""

    def start(self, code: str) -> None:
        self.code = code

    def keep(self, records: list[dict[str, Any]]) -> None:
        self.records.extend(records)


def measure_scaling(spec: SweepSpec, options: ClusterOptions, quiet: bool) -> tuple[Throughput, _Collector]:
    """The whole sample on a 1-worker LocalCluster: its throughput and records (to compare with N workers)."""
    if not quiet:
        print(f"{PROG}: scaling: the sample on 1 worker first, then on {options.workers}", file=sys.stderr)
    collector = _Collector()
    one = timed_sweep([Job(spec, range(spec.states), collector)], options._replace(workers=1),
                      Progress(spec.states, not quiet))
    return one, collector


# ------------------------------------------------------------------------------ replay
class Branch(NamedTuple):
    """One turn branch solved as the planner solves it, with the homotopy's path at every RK4 step."""

    name: str
    psi0: float
    distance: float
    """Length unit of ``result`` [m] (distance to the final point: the threshold's without a final)."""
    result: hc.ApproachResult
    final: float = 0.0
    """The final [m]: ``result`` is in the frame of the final point, the threshold at x = final."""


def alpha_paths(state: EnvelopeState, length: float | None = None) -> list[Branch]:
    """The seed's homotopy on each turn branch of the state's nondimensional problem, with ``record=True``.

    The problem as the planner builds it (:meth:`Planner.problem`): the frame of the final point (the
    runway frame, moved back by the final with --energy), unit length = the distance to it, the path
    length ``length`` [m, the final included] (default: the state's downrange), ``turn_branches`` of
    the runway-frame heading, kappa0 from the (clamped) initial bank, the configured nodes and
    homotopy steps; the limits are not in it (they are checked on the result). In a wind: the air
    runway's frame (the path in the air mass; the final its ground length).
    """
    planner = state.planner()
    sample = state.sample()
    problem = planner.problem(sample, state.downrange if length is None else length)
    unit = planner._unit(sample)
    xr, yr = planner.cfg.threshold.to_runway(sample.x, sample.y)
    final = final_length(float(xr), float(yr), planner.cfg.final_length)
    right, left = hc.turn_branches(problem.psi0)
    branches = []
    for name, psi0 in (("right", right), ("left", left)):
        seed = hc.ApproachProblem(problem.x0, problem.y0, psi0, problem.rf, problem.nodes, problem.kappa0)
        result = hc.solve(seed, hc.HomotopyOptions(steps=planner.cfg.steps), record=True)
        branches.append(Branch(name, psi0, unit, result, final))
    return branches


def replay(state: EnvelopeState, bound: FeasibilityBound, plot: str | None) -> int:
    """Re-plan one state in this process; print the plan, its check and the homotopy's record of each branch."""
    from . import envelope_report

    warm_worker()  # the plan's solve_time without the kernels' loading
    plan, record = plan_state(state)
    branches = alpha_paths(state, plan.downrange if state.energy is not None and plan.flyable else None)
    print(envelope_report.replay_text(state, record, bound, plan, branches))
    if plot:
        from .envelope_figures import alpha_path_figure

        alpha_path_figure(plot, state, branches)
        print(f"alpha paths: {plot}")
    return 0


def replay_command(spec: SweepSpec, bound: str, state_id: int) -> str:
    """The one command that re-plans state ``state_id`` of this sweep."""
    extra = ["--bound", bound] if bound != default_bound(spec.energy is not None) else []
    return " ".join([PROG, "--replay-state", str(state_id), *spec.options(), *extra])


# ------------------------------------------------------------------------------ CLI
class _Parser(argparse.ArgumentParser):
    """Usage errors as :class:`UsageError` (one line, exit code 2, no usage text)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def _range_option(p: argparse.ArgumentParser, d: Dimension) -> None:
    lo, hi = d.limits
    p.add_argument(d.option, nargs="+", type=float, metavar="V", dest=d.name,
                   help=f"{d.help} [{d.unit}]: LOW HIGH, or one value (default {d.low:g} {d.high:g}; "
                        f"within [{lo:g}, {hi:g}])")


def parse_args(args: list[str] | None) -> argparse.Namespace:
    """The command line of ``homotopy_guidance_envelope``."""
    paragraphs = __doc__.split("\n\n")
    p = _Parser(prog=PROG, description=" ".join(paragraphs[i] for i in (0, 2, 3)), epilog=paragraphs[-1])
    p.add_argument("--states", type=int, default=DEFAULT_STATES, help=f"states sampled (default {DEFAULT_STATES})")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"seed, >= 0 (default {DEFAULT_SEED})")
    for d in DIMENSIONS:
        _range_option(p, d)
    p.add_argument("--bound", help=f"feasibility bound by name (default {DEFAULT_BOUND}, with --energy {ENERGY_BOUND})")
    _energy_options(p)
    p.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)),
                   help="LocalCluster worker processes, one thread each (default: the cores)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler to use instead of a LocalCluster")
    p.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK, help=f"states per task (default {DEFAULT_CHUNK})")
    p.add_argument("--report", help="write the markdown report there, and its figures next to it (<stem>_*.png)")
    p.add_argument("--json", default=DEFAULT_JSON, help=f"summary JSON (default {DEFAULT_JSON})")
    p.add_argument("--results", help=f"per-chunk results, JSON lines (default: the JSON path with {RESULTS_SUFFIX})")
    p.add_argument("--resume", action="store_true", help="continue the sweep of the results file")
    p.add_argument("--scaling", action="store_true",
                   help="first time the same sample on 1 worker (1 -> N ratio; not with --energy)")
    p.add_argument("--stop-after-chunks", type=int, default=0, metavar="K",
                   help="for tests: stop as Ctrl-C would once K chunks are recorded")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    replay_group = p.add_mutually_exclusive_group()
    replay_group.add_argument("--replay-state", type=int, metavar="ID", help="re-plan state ID of the sweep, verbosely")
    replay_group.add_argument("--replay-json", metavar="FILE", help="re-plan the state in FILE (JSON), verbosely")
    p.add_argument("--plot", metavar="FILE", help="replay: write the homotopy's alpha paths there (PNG)")
    return p.parse_args(args)


def _energy_options(p: argparse.ArgumentParser) -> None:
    ratio, reserve = BY_FIELD["glide_ratio"], BY_FIELD["reserve"]
    p.add_argument("--energy", action="store_true",
                   help="the energy-aware envelope: each state gets the height whose wings-level glide is its "
                        "downrange over the arrival height, planned in glide mode (the node's energy defaults)")
    p.add_argument("--glide-ratio", type=float, metavar="E0",
                   help=f"--energy: E0, the wings-level glide ratio (default {ratio.default:g}; within "
                        f"[{ratio.low:g}, {ratio.high:g}])")
    p.add_argument("--reserve", type=float, nargs="+", metavar="R",
                   help=f"--energy: glide.reserve [m], one or several: the same states once per reserve (default "
                        f"{reserve.default:g}; within [{reserve.low:g}, {reserve.high:g}])")


def _in_schema(field_name: str, option: str, value: float) -> float:
    """``value`` if within the node's range of the parameter ``field_name``, else UsageError."""
    p = BY_FIELD[field_name]
    if not p.low <= value <= p.high:
        raise UsageError(f"{option} {value:g}: needs {p.low:g} <= value <= {p.high:g} [{p.unit}]")
    return value


def energies_from(ns: argparse.Namespace, spec: SweepSpec) -> list[Energy]:
    """One energy setting per ``--reserve`` with --energy, in the order given; none without (UsageError for a
    value out of the node's range, a repeated reserve, or a bank limit not above the planning margin)."""
    if not ns.energy:
        if ns.glide_ratio is not None or ns.reserve is not None:
            raise UsageError("--glide-ratio and --reserve go with --energy")
        return []
    ratio = _in_schema("glide_ratio", "--glide-ratio", default("glide_ratio") if ns.glide_ratio is None
                       else ns.glide_ratio)
    reserves = [_in_schema("reserve", "--reserve", r) for r in ns.reserve or [default("reserve")]]
    if len(set(reserves)) < len(reserves):
        raise UsageError(f"--reserve values must differ, got {' '.join(map(_number_text, reserves))}")
    margin = math.degrees(default("planning_margin"))
    if not spec.range_of("max_bank")[0] > margin:
        raise UsageError(f"--energy plans {margin:g} deg inside the bank limit (limits.planning_margin): "
                         f"--max-bank must be above {margin:g} deg")
    return [Energy(ratio, r) for r in reserves]


def reference_index(specs: Sequence[SweepSpec]) -> int:
    """The spec the report details: the node's default reserve if swept, else the first."""
    reserves = [s.energy.reserve if s.energy else math.nan for s in specs]
    return reserves.index(default("reserve")) if default("reserve") in reserves else 0


def spec_from(ns: argparse.Namespace) -> SweepSpec:
    """The sweep's spec from the options (UsageError for a bad count, seed or range)."""
    if ns.states < 1:
        raise UsageError(f"--states must be >= 1, got {ns.states}")
    if ns.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {ns.seed}")
    ranges = []
    for d in DIMENSIONS:
        given = getattr(ns, d.name) or [d.low, d.high]
        if len(given) > 2:
            raise UsageError(f"{d.option} takes LOW HIGH or one value, got {len(given)} values")
        lo, hi = given[0], given[-1]
        if not (d.limits[0] <= lo <= hi <= d.limits[1]):
            raise UsageError(f"{d.option} {lo:g} {hi:g}: needs {d.limits[0]:g} <= LOW <= HIGH <= {d.limits[1]:g} "
                             f"[{d.unit}]")
        ranges.append((float(lo), float(hi)))
    return SweepSpec(ns.seed, ns.states, tuple(ranges))


def _check_options(ns: argparse.Namespace, specs: Sequence[SweepSpec]) -> None:
    """UsageError for options that do not go together or outputs that cannot be written."""
    if ns.workers < 1 or ns.chunk_size < 1 or ns.stop_after_chunks < 0:
        raise UsageError("--workers and --chunk-size must be >= 1, --stop-after-chunks >= 0")
    if ns.scaling and (ns.scheduler or ns.resume or ns.workers < 2 or ns.energy):
        raise UsageError("--scaling times a fresh fixed-downrange sweep on LocalClusters: needs --workers >= 2, "
                         "no --scheduler, no --resume, no --energy")
    if ns.plot and ns.replay_state is None and not ns.replay_json:
        raise UsageError("--plot goes with --replay-state or --replay-json")
    results = [(path, "--results") for path in results_paths(ns, specs)]
    outputs = [(ns.json, "--json"), *results, (ns.report, "--report")]
    try:
        for path, option in outputs:
            if path:
                check_output_path(path, option, overwrite=True)
        if ns.report:
            check_report_path(figure_paths(ns.report)["maps"], "--report")
    except OutputError as err:
        raise UsageError(str(err)) from err


def results_path(ns: argparse.Namespace) -> Path:
    return Path(ns.results) if ns.results else Path(ns.json).with_suffix(RESULTS_SUFFIX)


def results_paths(ns: argparse.Namespace, specs: Sequence[SweepSpec]) -> list[Path]:
    """Each spec's results file: :func:`results_path` for one, else one per reserve named after it
    (build/envelope/energy.results.jsonl -> build/envelope/energy.results.reserve-20m.jsonl, ...)."""
    path = results_path(ns)
    if len(specs) == 1:
        return [path]
    return [path.with_name(f"{path.stem}.reserve-{_number_text(s.energy.reserve)}m{path.suffix}") for s in specs]


def figure_paths(report: str, energy: bool = False) -> dict[str, Path]:
    """The report's figures: next to it, named after it (docs/envelope.md -> docs/envelope_maps.png, ...);
    an --energy report's has the reserve trade-off too (``reserves``)."""
    p = Path(report)
    names = ("maps", "margin", "reserves") if energy else ("maps", "margin")
    return {name: p.with_name(f"{p.stem}_{name}.png") for name in names}


def main(args: list[str] | None = None) -> int:
    """Console script ``homotopy_guidance_envelope``."""
    argv = sys.argv[1:] if args is None else list(args)
    try:
        ns = parse_args(argv)
        if ns.replay_json:
            state = _state_file(ns.replay_json)
            return replay(state, _bound(ns, state.energy is not None), ns.plot)
        bound = _bound(ns, ns.energy)
        spec = spec_from(ns)
        specs = [replace(spec, energy=energy) for energy in energies_from(ns, spec)] or [spec]
        if ns.replay_state is not None:
            if ns.replay_state < 0 or len(specs) > 1:
                raise UsageError(f"--replay-state takes an id >= 0 (got {ns.replay_state}) and one --reserve")
            return replay(specs[0].state(ns.replay_state), bound, ns.plot)
        _check_options(ns, specs)
        return run(ns, specs, bound, argv)
    except UsageError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return EXIT_USAGE


def _bound(ns: argparse.Namespace, energy: bool) -> FeasibilityBound:
    """The bound named by ``--bound`` or the mode's default (UsageError for the energy bound without energy)."""
    name = ns.bound or default_bound(energy)
    if name == ENERGY_BOUND and not energy:
        raise UsageError(f"the {ENERGY_BOUND} bound labels the states of an --energy sweep")
    return bound_named(name)


def _state_file(path: str) -> EnvelopeState:
    try:
        return EnvelopeState.from_json(json.loads(Path(path).read_text()))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise UsageError(f"cannot read the state {path}: {err}") from err


def run(ns: argparse.Namespace, specs: Sequence[SweepSpec], bound: FeasibilityBound, argv: list[str]) -> int:
    """The sweeps of ``specs`` (one, or one per reserve; resumed if asked) on one cluster, then the summary,
    the JSON and the report; the exit code."""
    machine = {"cpus": os.cpu_count(), "load_average_1min": os.getloadavg()[0]}  # before this run's own load
    options = ClusterOptions(ns.workers, ns.scheduler, ns.chunk_size, ns.stop_after_chunks)
    recorders = [Recorder(path, spec, ns.resume) for spec, path in zip(specs, results_paths(ns, specs), strict=True)]
    for recorder in recorders if ns.resume and not ns.quiet else ():
        print(f"{PROG}: resuming: {len(recorder.done)} of {recorder.spec.states} states in {recorder.path}",
              file=sys.stderr)
    scaling = measure_scaling(specs[0], options, ns.quiet) if ns.scaling else None
    jobs = [Job(r.spec, [i for i in range(r.spec.states) if i not in r.done], r) for r in recorders]
    try:
        throughput = timed_sweep(jobs, options, Progress(sum(len(job.todo) for job in jobs), not ns.quiet))
    except (KeyboardInterrupt, SweepStoppedError):
        done, states = sum(len(r.done) for r in recorders), sum(r.spec.states for r in recorders)
        print(f"\n{PROG}: interrupted: {done} of {states} states done, kept in "
              f"{', '.join(str(r.path) for r in recorders)}; the same command with --resume continues", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        for recorder in recorders:
            recorder.close()
    records = [[r.done[i] for i in range(r.spec.states)] for r in recorders]
    code = ", ".join(sorted({r.code for r in recorders}))
    info = _run_info(ns, argv, machine, throughput, code)
    if scaling is not None:
        info["scaling"] = _scaling_info(scaling, throughput, records[0], code)
    return _report(ns, specs, bound, records, info)


def _run_info(ns: argparse.Namespace, argv: list[str], machine: dict[str, Any], throughput: Throughput,
              code: str) -> dict[str, Any]:
    """How the sweep ran: command, code, cluster, machine, throughput."""
    return {"command": " ".join([PROG, *argv]), "code": code, "cluster": ns.scheduler or "LocalCluster",
            "chunk_size": ns.chunk_size, "throughput": throughput.to_json(), "machine": machine}


def _scaling_info(scaling: tuple[Throughput, _Collector], many: Throughput, records: list[dict[str, Any]],
                  code: str) -> dict[str, Any]:
    """The 1 -> N worker speedup, and whether both runs gave the same per-state results (and code)."""
    one, collector = scaling
    differing = [a["id"] for a, b in zip(comparable(collector.records), comparable(records), strict=True) if a != b]
    return {"one": one.to_json(), "many": many.to_json(),
            "speedup": one.seconds / many.seconds if many.seconds > 0 else math.nan,
            "same_results": not differing, "differing_ids": differing[:MAX_DIFFERING],
            "same_code": collector.code == code}


def _report(ns: argparse.Namespace, specs: Sequence[SweepSpec], bound: FeasibilityBound,
            records: list[list[dict[str, Any]]], info: dict[str, Any]) -> int:
    """Label, summarise and report each spec's records: the reference spec's in full (:func:`reference_index`),
    with the reserve trade-off of all of them in an --energy run; the exit code."""
    from . import envelope_report

    labels = [[bound.label(EnvelopeState.from_json(r)) for r in recs] for recs in records]
    summaries = [envelope_report.summarise(spec, bound, recs, labs, info)
                 for spec, recs, labs in zip(specs, records, labels, strict=True)]
    main, energy = reference_index(specs), specs[0].energy is not None
    summary = envelope_report.with_reserves(summaries[main], summaries) if energy else summaries[main]
    Path(ns.json).parent.mkdir(parents=True, exist_ok=True)
    Path(ns.json).write_text(json.dumps(envelope_report.json_safe(summary), indent=1) + "\n")
    if ns.report:
        from .envelope_figures import write_figures

        figures = figure_paths(ns.report, energy)
        write_figures(figures, specs[main], records[main], labels[main], summary.get("reserves", ()))
        Path(ns.report).write_text(envelope_report.markdown(summary, figures, Path(ns.report).parent, ns.json))
    print(envelope_report.summary_text(summary, ns.json, ns.report))
    return EXIT_FALSE_OK if any(s["false_ok"]["count"] for s in summaries) else 0


if __name__ == "__main__":
    # run the package's module, not a second copy named __main__ (one bound registry, one Label class)
    from homotopy_guidance.envelope import main as package_main

    sys.exit(package_main())
