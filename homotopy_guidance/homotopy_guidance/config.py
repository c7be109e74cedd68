"""Validated configurations built from the parameter schema (:mod:`homotopy_guidance.params`).

:class:`GuidanceConfig` is what the planner needs, :class:`Settings` adds the node-level
timers. Their defaults, types, ranges and choices are the schema's; here are only the rules
that tie several parameters together.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from .frames import GeodeticPoint, RunwayFrame, geodetic_to_enu, runway_course_in_frame
from .params import BY_FIELD, PARAMS, RUNWAY_BOTH, RUNWAY_GEODETIC, RUNWAY_LOCAL, ParamError, checked, default


@dataclass(frozen=True)
class GuidanceConfig:
    """The planner's parameters (units: m, rad, s; see the schema for each field's parameter)."""

    frame_id: str = default("frame_id")
    runway_x: float = default("runway_x")
    runway_y: float = default("runway_y")
    runway_course: float = default("runway_course")
    runway_elevation: float = default("runway_elevation")
    arrival_height: float = default("arrival_height")
    runway_latitude: float = default("runway_latitude")
    runway_longitude: float = default("runway_longitude")
    runway_heading_deg: float = default("runway_heading_deg")
    frame_origin_latitude: float = default("frame_origin_latitude")
    frame_origin_longitude: float = default("frame_origin_longitude")
    downrange_mode: str = default("downrange_mode")
    downrange_length: float = default("downrange_length")
    glide_ratio: float = default("glide_ratio")
    induced_share: float = default("induced_share")
    reserve: float = default("reserve")
    gust_reserve: float = default("gust_reserve")
    estimate_weight: float = default("estimate_weight")
    worse_time_constant: float = default("worse_time_constant")
    better_time_constant: float = default("better_time_constant")
    l1_period: float = default("l1_period")
    l1_damping: float = default("l1_damping")
    max_correction: float = default("max_correction")
    capture_time: float = default("capture_time")
    branch_hysteresis: float = default("branch_hysteresis")
    wind_source: str = default("wind_source")
    wind_east: float = default("wind_east")
    wind_north: float = default("wind_north")
    wind_timeout: float = default("wind_timeout")
    wind_hold: float = default("wind_hold")
    wind_time_constant: float = default("wind_time_constant")
    wind_replan_change: float = default("wind_replan_change")
    final_length: float = default("final_length")
    final_min_height: float = default("final_min_height")
    max_bank: float = default("max_bank")
    max_roll_rate: float = default("max_roll_rate")
    planning_margin: float = default("planning_margin")
    command_margin: float = default("command_margin")
    turn: str = default("turn")
    nodes: int = default("nodes")
    steps: int = default("steps")
    airspeed: float = default("airspeed")
    """Overrides the measured speed when > 0 (m/s)."""
    envelope_radius: float = default("envelope_radius")
    """Largest accepted distance from the threshold (m)."""
    replan_deviation: float = default("replan_deviation")
    """Distance from the plan (m) that triggers a replan."""

    def invalid_reason(self) -> str:
        """Why this parameter set cannot be used, or '' if it is consistent."""
        for f in fields(self):
            reason = BY_FIELD[f.name].check(getattr(self, f.name))
            if reason:
                return reason
        for name in ("planning_margin", "command_margin"):
            if not getattr(self, name) < self.max_bank:
                return f"limits.{name} {getattr(self, name):g} rad must be below limits.max_bank {self.max_bank:g} rad"
        return self._runway_reason()

    @property
    def planning_bank(self) -> float:
        """The bank limit plans are made with [rad]: ``max_bank - planning_margin``."""
        return self.max_bank - self.planning_margin

    @property
    def command_bank(self) -> float:
        """The bank limit of the commands [rad]: ``max_bank - command_margin``."""
        return self.max_bank - self.command_margin

    def _runway_reason(self) -> str:
        given = [name for name in RUNWAY_GEODETIC if math.isfinite(getattr(self, name))]
        if not given:
            return ""
        if any(getattr(self, name) != default(name) for name in RUNWAY_LOCAL):
            return RUNWAY_BOTH
        missing = [BY_FIELD[name].name for name in RUNWAY_GEODETIC if name not in given]
        return f"the geodetic runway needs {', '.join(missing)} as well" if missing else ""

    @property
    def geodetic(self) -> bool:
        """Whether the threshold is given by latitude, longitude and true heading."""
        return math.isfinite(self.runway_latitude)

    @functools.cached_property
    def threshold(self) -> RunwayFrame:
        """The runway frame in ``frame_id``: the threshold and the landing course (from the geodetic
        parameters if given)."""
        if not self.geodetic:
            return RunwayFrame(self.runway_x, self.runway_y, self.runway_course)
        origin = GeodeticPoint(self.frame_origin_latitude, self.frame_origin_longitude)
        threshold = GeodeticPoint(self.runway_latitude, self.runway_longitude)
        east, north, _ = geodetic_to_enu(threshold, origin)
        return RunwayFrame(east, north, runway_course_in_frame(threshold, self.runway_heading_deg, origin))


GEOMETRY_FIELDS = (
    "runway_x", "runway_y", "runway_course", "runway_elevation", *RUNWAY_GEODETIC, "arrival_height", "downrange_mode",
    "downrange_length", "glide_ratio", "induced_share", "reserve", "final_length",
)
"""GuidanceConfig fields that say where a plan ends and how long it is: changing one obsoletes the plan in force."""


def same_geometry(a: GuidanceConfig, b: GuidanceConfig) -> bool:
    """Whether plans made under ``a`` still lead where ``b`` wants to go (GEOMETRY_FIELDS equal)."""
    return all(getattr(a, name) == getattr(b, name) or _both_unset(a, b, name) for name in GEOMETRY_FIELDS)


def _both_unset(a: GuidanceConfig, b: GuidanceConfig, name: str) -> bool:
    va, vb = getattr(a, name), getattr(b, name)
    return isinstance(va, float) and isinstance(vb, float) and math.isnan(va) and math.isnan(vb)


@dataclass(frozen=True)
class Settings:
    """Every parameter, validated together: the guidance configuration and the node's own settings."""

    guidance: GuidanceConfig
    command_rate: float = default("command_rate")
    replan_period: float = default("replan_period")
    input_timeout: float = default("input_timeout")
    autostart: bool = default("autostart")

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> Settings:
        """From a value for every parameter name (not validated: see :func:`settings_from`)."""
        guidance = GuidanceConfig(**{p.field: values[p.name] for p in PARAMS if not p.node})
        return cls(guidance, **{p.field: values[p.name] for p in PARAMS if p.node})

    def invalid_reason(self) -> str:
        """Why these settings cannot be used, or ''."""
        reason = self.guidance.invalid_reason()
        if reason:
            return reason
        for name in ("command_rate", "replan_period", "input_timeout", "autostart"):
            reason = BY_FIELD[name].check(getattr(self, name))
            if reason:
                return reason
        if not self.input_timeout >= 2.0 / self.command_rate:
            return (f"input_timeout {self.input_timeout:g} s must span at least two command periods "
                    f"(2 / command_rate = {2.0 / self.command_rate:g} s)")
        return ""


def settings_from(values: Mapping[str, Any]) -> Settings:
    """Validated Settings from parameter values on top of the defaults (unknown names are left out).

    ParamError for a value of the wrong type or out of range, and for an inconsistent set.
    """
    settings = Settings.from_values(checked(values))
    reason = settings.invalid_reason()
    if reason:
        raise ParamError(f"invalid parameters: {reason}")
    return settings
