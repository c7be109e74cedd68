"""The node's parameters, each declared once (no ROS import).

Everything that knows a parameter comes from :data:`PARAMS`: the node's rclpy
``ParameterDescriptor``s (:mod:`homotopy_guidance.node`), the validation of a configuration
(:mod:`homotopy_guidance.config`), the checks of a params file by the replay and the sim, the
checks of ``config/guidance.yaml`` and of the scenario files, ``homotopy_guidance_node --help``
and the parameter table of the docs (``python -m homotopy_guidance.params`` prints it; a test
compares it with the docs).

The rules (those of ROS 2 parameters): a value has the type of the declared default (an
integer is accepted for a double, nothing else converts), and lies in the declared range or
among the declared choices. A name that is no parameter is *unknown*: under one of the node's
own prefixes (``runway.``, ``limits.``, ...) it can only be a typo, and the node refuses to start
(exit code 2, with the likely meant name); any other name (e.g. another node's parameter in a
shared ``/**`` section) gets a warning, and is ignored, as ROS does.
"""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

Value = bool | int | float | str

NODE_NAME = "homotopy_guidance"
ROS_PARAMS = ("use_sim_time",)
"""Parameters every ROS node has: known, not part of the schema."""
UNSET = math.nan
"""Default of an optional double (the geodetic runway): NaN means not given."""


class ParamError(ValueError):
    """A parameter value or set that cannot be used, with the reason for a person."""


@dataclass(frozen=True)
class Param:
    """One node parameter."""

    name: str
    """ROS name (dotted)."""
    default: Value
    """Default value; its type is the parameter's (bool, int, float = double, str)."""
    unit: str
    """SI unit, '-' for a ratio, '' for a non-number."""
    description: str
    low: float | None = None
    high: float | None = None
    """Closed range of a number (None: any finite value, or NaN for an optional double)."""
    choices: tuple[str, ...] = ()
    """Allowed values of a string ('' : any non-empty string)."""
    field: str = ""
    """Field of :class:`~homotopy_guidance.config.GuidanceConfig` or, with ``node``,
    of :class:`~homotopy_guidance.config.Settings` that it fills."""
    node: bool = False
    """True: a node-level setting (timers, start-up), not part of the guidance configuration."""
    live: bool = True
    """False: can only be changed while the node is unconfigured (cleanup, set, configure)."""
    read_only: bool = False

    @property
    def type_name(self) -> str:
        """ROS parameter type: bool, integer, double or string."""
        return {bool: "bool", int: "integer", float: "double", str: "string"}[type(self.default)]

    @property
    def optional(self) -> bool:
        """An optional double: NaN (its default) means not given."""
        return isinstance(self.default, float) and math.isnan(self.default)

    def check(self, value: Any) -> str:
        """Why ``value`` cannot be this parameter's, or ''."""
        kinds = {"bool": "a boolean (true or false)", "integer": "an integer", "double": "a number",
                 "string": "a string"}
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        ok = {"bool": isinstance(value, bool), "integer": number and isinstance(value, int), "double": number,
              "string": isinstance(value, str)}[self.type_name]
        if not ok:
            return f"{self.name} must be {kinds[self.type_name]}, not {value!r} ({type(value).__name__})"
        if self.choices and value not in self.choices:
            return f"{self.name} = {value!r} is not one of {', '.join(self.choices)}"
        if self.type_name == "string" and not value:
            return f"{self.name} must not be empty"
        if number and not (self.optional and math.isnan(value)) and not self._in_range(value):
            return f"{self.name} = {value!r} is out of its range {self.range_text()}"
        return ""

    def _in_range(self, value: float) -> bool:
        if self.low is None:
            return math.isfinite(value)
        return self.low <= value <= self.high

    def coerce(self, value: Value) -> Value:
        """A checked value in the parameter's own type (an integer for a double becomes a float)."""
        return float(value) if self.type_name == "double" else value

    def range_text(self) -> str:
        """The range or the choices, as the docs print them ('' if none)."""
        if self.choices:
            return ", ".join(f"`{c}`" for c in self.choices)
        if self.low is None:
            return ""
        return f"[{self.low:g}, {self.high:g}]"


PARAMS: tuple[Param, ...] = (
    Param("frame_id", "map", "", "ENU frame of the inputs and outputs", field="frame_id", live=False),
    Param("runway.x", 0.0, "m", "threshold east coordinate in frame_id", -1e7, 1e7, field="runway_x"),
    Param("runway.y", 0.0, "m", "threshold north coordinate in frame_id", -1e7, 1e7, field="runway_y"),
    Param("runway.course", 0.0, "rad", "landing direction, ENU yaw (counter-clockwise from east)",
          -2.0 * math.pi, 2.0 * math.pi, field="runway_course"),
    Param("runway.elevation", 0.0, "m", "threshold elevation, same datum as the position's z", -1000.0, 10000.0,
          field="runway_elevation"),
    Param("runway.latitude", UNSET, "deg", "threshold latitude (WGS-84); with runway.longitude, runway.heading_deg "
          "and frame_origin.*, instead of runway.x / runway.y / runway.course", -90.0, 90.0,
          field="runway_latitude"),
    Param("runway.longitude", UNSET, "deg", "threshold longitude (WGS-84)", -180.0, 180.0, field="runway_longitude"),
    Param("runway.heading_deg", UNSET, "deg", "landing direction, true heading (clockwise from north)", 0.0, 360.0,
          field="runway_heading_deg"),
    Param("frame_origin.latitude", UNSET, "deg", "latitude (WGS-84) of frame_id's origin (its tangent plane)",
          -90.0, 90.0, field="frame_origin_latitude"),
    Param("frame_origin.longitude", UNSET, "deg", "longitude (WGS-84) of frame_id's origin", -180.0, 180.0,
          field="frame_origin_longitude"),
    Param("runway.arrival_height", 15.0, "m", "height above the threshold at which a gliding plan arrives over it",
          0.0, 1000.0, field="arrival_height"),
    Param("downrange.mode", "glide", "", "glide: the path length spends the height (energy planning: glide_ratio, "
          "glide.*, runway.arrival_height); fixed: downrange.length for the first plan, then what remains of the "
          "plan in force (tests, and stacks that compute their own energy)", choices=("glide", "fixed"),
          field="downrange_mode"),
    Param("downrange.length", 6000.0, "m", "path length of the first plan in fixed mode", 1.0, 500000.0,
          field="downrange_length"),
    Param("glide_ratio", 9.0, "-", "E0: still-air, wings-level glide ratio at the airspeed flown; set it per "
          "aircraft (a light single glides at 9-10)", 1.0, 100.0, field="glide_ratio"),
    Param("glide.induced_share", 0.5, "-", "f: induced share of the drag; a bank phi costs E0 / (1 + f tan^2 phi)",
          0.0, 1.0, field="induced_share"),
    Param("glide.reserve", 10.0, "m", "height kept for model error and path following, not spent on path length",
          0.0, 1000.0, field="reserve"),
    Param("glide.gust_reserve", 4.0, "-", "k: plans keep k V sigma_g / g more reserve, sigma_g the gusts' rms in "
          "the wind topic (the kinetic energy height of a k-sigma gust; 0: none)", 0.0, 10.0, field="gust_reserve"),
    Param("glide.estimate_weight", 1.0, "-", "w: plans use glide_ratio + w (estimate - glide_ratio), the estimate "
          "of E0 from the flown descent (0: the parameter only)", 0.0, 1.0, field="estimate_weight"),
    Param("glide.worse_time_constant", 5.0, "s", "time constant with which the estimate adopts a worse glide",
          0.1, 10000.0, field="worse_time_constant"),
    Param("glide.better_time_constant", 120.0, "s", "time constant with which the estimate adopts a better glide "
          "(arriving high is recoverable, short is not)", 0.1, 10000.0, field="better_time_constant"),
    Param("guidance.l1_period", 14.0, "s", "T: period of the path following's error response (L1 law)",
          1.0, 600.0, field="l1_period"),
    Param("guidance.l1_damping", 0.9, "-", "zeta: damping ratio of the path following's error response",
          0.1, 5.0, field="l1_damping"),
    Param("guidance.max_correction", math.radians(10.0), "rad", "largest bank the path following adds to the "
          "plan's", 0.001, 1.39, field="max_correction"),
    Param("guidance.capture_time", 30.0, "s", "no replan within this flight time of the threshold, nor on the "
          "plan's final: the plan in force and the path following carry the aircraft in", 0.0, 3600.0,
          field="capture_time"),
    Param("guidance.branch_hysteresis", 0.2, "-", "a replan changes turn direction only if that cuts the cost by "
          "more than this share (or the direction in force has no verified plan)", 0.0, 1.0,
          field="branch_hysteresis"),
    Param("wind.source", "topic", "", "topic: the wind topic's estimate (the parameters while it has none, or "
          "after wind.timeout + wind.hold without one); parameter: wind.east / wind.north only",
          choices=("topic", "parameter"), field="wind_source"),
    Param("wind.east", 0.0, "m/s", "air-mass velocity east (blowing toward): the wind plans are made in when "
          "the topic gives none", -100.0, 100.0, field="wind_east"),
    Param("wind.north", 0.0, "m/s", "air-mass velocity north (blowing toward)", -100.0, 100.0, field="wind_north"),
    Param("wind.timeout", 5.0, "s", "a wind estimate older than this is old: held for wind.hold, then the "
          "parameters", 0.01, 3600.0, field="wind_timeout"),
    Param("wind.hold", 10.0, "s", "how long an old wind estimate is still planned with", 0.0, 3600.0,
          field="wind_hold"),
    Param("wind.time_constant", 20.0, "s", "plans use the wind topic's mean over this time constant (gusts "
          "are not planned for; its scatter is their rms); 0: the latest estimate", 0.0, 3600.0,
          field="wind_time_constant"),
    Param("wind.replan_change", 2.0, "m/s", "a change of the wind by more than this since the plan in force "
          "was made triggers a replan", 0.01, 100.0, field="wind_replan_change"),
    Param("final.length", 500.0, "m", "stabilised final: the plan ends this far before the threshold on the "
          "centreline, then flies it straight and wings level", 0.0, 20000.0, field="final_length"),
    Param("final.min_height", 60.0, "m", "below this height above the runway no new plan (and so no turn) is made",
          0.0, 2000.0, field="final_min_height"),
    Param("limits.max_bank", math.radians(30.0), "rad", "largest bank angle of a plan and of a command", 0.01, 1.39,
          field="max_bank"),
    Param("limits.max_roll_rate", math.radians(10.0), "rad/s", "largest roll rate of a plan and of a command",
          0.001, 3.0, field="max_roll_rate"),
    Param("limits.planning_margin", math.radians(5.0), "rad", "plans bank at most limits.max_bank minus this, so "
          "that the path following has room to correct", 0.0, 0.5, field="planning_margin"),
    Param("limits.command_margin", math.radians(2.5), "rad", "commands bank at most limits.max_bank minus this, so "
          "that the autopilot's overshoot (in gusts) stays within limits.max_bank", 0.0, 0.5, field="command_margin"),
    Param("turn", "auto", "", "auto: solve both turn directions, take the lowest-cost plan within the limits",
          choices=("auto", "left", "right"), field="turn"),
    Param("solver.nodes", 100, "-", "discretisation nodes N", 4, 2000, field="nodes", live=False),
    Param("solver.steps", 10, "-", "RK4 steps over alpha of each homotopy solve (the paper: 20)", 1, 1000,
          field="steps"),
    Param("command_rate", 20.0, "Hz", "bank_command rate", 1.0, 500.0, field="command_rate", node=True, live=False),
    Param("replan_period", 1.0, "s", "replan from the latest state this long after the last plan", 0.01, 600.0,
          field="replan_period", node=True),
    Param("input_timeout", 1.0, "s", "input older than this is STALE (wings level); at least 2 / command_rate",
          0.01, 600.0, field="input_timeout", node=True),
    Param("airspeed", 0.0, "m/s", "airspeed for the bank conversion; 0 = the measured one", 0.0, 400.0,
          field="airspeed"),
    Param("envelope.radius", 50000.0, "m", "largest accepted distance from the threshold", 10.0, 1e7,
          field="envelope_radius"),
    Param("replan_deviation", 30.0, "m", "distance from the plan in force that triggers an immediate replan",
          0.1, 1e5, field="replan_deviation"),
    Param("autostart", True, "", "configure and activate at start-up", field="autostart", node=True, live=False,
          read_only=True),
)
BY_NAME: dict[str, Param] = {p.name: p for p in PARAMS}
BY_FIELD: dict[str, Param] = {p.field: p for p in PARAMS}
PREFIXES = tuple(sorted({p.name.split(".")[0] + "." for p in PARAMS if "." in p.name}))
"""The node's own name prefixes: an unknown name under one of them is a typo."""
RUNWAY_LOCAL = ("runway_x", "runway_y", "runway_course")
RUNWAY_GEODETIC = ("runway_latitude", "runway_longitude", "runway_heading_deg", "frame_origin_latitude",
                   "frame_origin_longitude")
"""Config fields of the two ways of giving the threshold (exactly one is allowed)."""
RUNWAY_BOTH = ("give the runway either as runway.x / runway.y / runway.course or as runway.latitude / "
               "runway.longitude / runway.heading_deg with frame_origin.latitude / frame_origin.longitude, not both")


def default(field: str) -> Value:
    """Default value of the parameter that fills config field ``field``."""
    return BY_FIELD[field].default


# ------------------------------------------------------------------------------ values
def unknown(names: Iterable[str]) -> tuple[list[str], list[str]]:
    """(typos, foreign): unknown names under the node's prefixes and the others, each with the likely meant name."""
    typos, foreign = [], []
    for name in sorted(set(names) - set(BY_NAME) - set(ROS_PARAMS)):
        close = difflib.get_close_matches(name, list(BY_NAME), n=1)
        text = f"{name} (did you mean {close[0]}?)" if close else name
        (typos if name.startswith(PREFIXES) else foreign).append(text)
    return typos, foreign


def unknown_problem(names: Iterable[str], source: str) -> tuple[str, str]:
    """(error, warning) about the unknown names of ``source`` ('' for none); see the module docstring."""
    typos, foreign = unknown(names)
    error = f"{source}: unknown parameter name(s): {', '.join(typos)}" if typos else ""
    warning = f"{source}: unknown parameter name(s), ignored: {', '.join(foreign)}" if foreign else ""
    return error, warning


def check_names_and_values(values: Mapping[str, Any], source: str) -> str:
    """Every problem of a params file's values at once (typos, types, ranges), raised as one ParamError;
    returns the warning about foreign unknown names ('' for none)."""
    error, warning = unknown_problem(values, source)
    problems = [error] if error else []
    try:
        checked(values)
    except ParamError as err:
        problems.append(f"{source}: {err}")
    if problems:
        raise ParamError("; ".join(problems))
    return warning


def checked(values: Mapping[str, Any]) -> dict[str, Value]:
    """Every parameter's value: the defaults with the known names of ``values`` on top (types coerced).

    ParamError with every type or range problem; unknown names are left out (see :func:`unknown`).
    """
    merged = {p.name: p.default for p in PARAMS}
    problems = []
    for name, value in values.items():
        p = BY_NAME.get(name)
        if p is None:
            continue
        problem = p.check(value)
        if problem:
            problems.append(problem)
        else:
            merged[name] = p.coerce(value)
    if problems:
        raise ParamError(f"invalid parameters: {'; '.join(problems)}")
    return merged


# ------------------------------------------------------------------------------ params files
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


def section_values(data: Any) -> dict[str, Any]:
    """The node's parameters in a parsed params file: ``/**``, then its own name's section on top."""
    values: dict[str, Any] = {}
    for node_name in ("/**", NODE_NAME, f"/{NODE_NAME}"):
        section = data.get(node_name, {}) if isinstance(data, dict) else {}
        values.update(flatten(section.get("ros__parameters", {}) if isinstance(section, dict) else {}))
    return values


def load_params_file(path: str | Path) -> dict[str, Any]:
    """The node's parameter values in a ROS 2 params file (ParamError if unreadable or without any)."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as err:
        raise ParamError(f"cannot read the params file {path}: {err}") from err
    values = section_values(data)
    if not values:
        raise ParamError(f"{path}: no {NODE_NAME} ros__parameters")
    return values


def write_params_file(values: Mapping[str, Any], path: str | Path) -> Path:
    """A clean ROS 2 params file for the node: known names only, typed like the schema, under ``/**``.

    ``/**`` applies whatever namespace the node is started in; read-only parameters are left out.
    """
    import yaml

    typed = {name: BY_NAME[name].coerce(v) for name, v in values.items() if name in BY_NAME
             and not BY_NAME[name].read_only}
    path = Path(path)
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": typed}}, sort_keys=True))
    return path


# ------------------------------------------------------------------------------ texts
def markdown_table() -> str:
    """The parameter table of the docs."""
    lines = ["| name | type | default | unit | range | change while configured | meaning |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for p in PARAMS:
        live = "read only" if p.read_only else ("yes" if p.live else "no")
        lines.append(f"| `{p.name}` | {p.type_name} | {_default_text(p)} | {p.unit} | {p.range_text()} | {live} "
                     f"| {p.description} |")
    return "\n".join(lines)


def _default_text(p: Param) -> str:
    if p.optional:
        return "unset (NaN)"
    if isinstance(p.default, bool):
        return str(p.default).lower()
    if isinstance(p.default, str):
        return f"`{p.default}`"
    return f"{p.default:.6g}"


def _live_text(p: Param) -> str:
    return " (read only)" if p.read_only else "" if p.live else " (only while unconfigured)"


def help_text() -> str:
    """The parameter list of ``homotopy_guidance_node --help``."""
    rows = []
    for p in PARAMS:
        unit = f" [{p.unit}]" if p.unit and p.unit != "-" else ""
        rng = f" {p.range_text()}" if p.range_text() else ""
        rows.append(f"  {p.name} ({p.type_name}, default {_default_text(p).strip('`')}{rng}){unit}\n"
                    f"      {p.description}{_live_text(p)}")
    return "\n".join(rows)


if __name__ == "__main__":
    sys.stdout.write(markdown_table() + "\n")
