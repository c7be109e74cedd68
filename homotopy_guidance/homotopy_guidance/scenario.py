"""Closed-loop scenarios: an initial state, the aircraft, the air and sensors, and the guidance node's parameters.

A scenario file (``scenarios/*.yaml``) has two sections: ``scenario`` and the node's ROS 2
parameters (``homotopy_guidance: ros__parameters``), so that it is also the params file of its
recorded point-mass flight (``homotopy_guidance_replay --params``). The parameters are checked by
the schema (:mod:`homotopy_guidance.params`) when the scenario is loaded, like the node checks them.

``scenario`` holds (units m, rad, s, m/s; ENU, REP-103 headings counter-clockwise from east):

- ``description``, ``initial`` (``x``, ``y``, ``altitude``, ``heading`` = the ground track,
  ``airspeed``, optional ``bank``) and ``expect`` (e.g. ``{turn: right}``);
- ``aircraft``: ``point_mass`` (``bank_lag``, ``max_roll_rate``, ``induced_share``) and ``jsbsim``, one entry per
  JSBSim model flown, ``{airspeed: best-glide true airspeed, glide_ratio: measured straight glide
  ratio}``: a JSBSim flight starts at and holds that airspeed, and the guidance plans in glide mode
  at that glide ratio (:meth:`Scenario.in_glide`);
- ``wind`` (optional): ``{east: .., north: ..}``, the air mass's constant velocity (m/s, blowing
  toward), and ``gust_rms`` (m/s, sigma of each horizontal component; 0: none) and ``gust_seed`` of
  seeded Dryden turbulence on top (:class:`homotopy_guidance.aircraft.DrydenGusts`);
- ``sensors`` (optional): the state the node is given, ``position_m``, ``heading_deg``,
  ``speed_ms``, ``bank_deg`` (1-sigma white Gaussian noise on each ENU axis, the track, the
  airspeed, the bank), ``latency_s`` (age of the state when it is published) and ``seed``; and the
  wind it is given on the ``wind`` topic, of the same state (same stamp and latency): the wind at
  the aircraft (constant and gust) low-passed over ``wind_lag_s`` (first order; 0: as it is), plus
  ``wind_bias_east`` and ``wind_bias_north`` (m/s) and white Gaussian noise of ``wind_noise_ms``
  (1 sigma, each ENU axis; its own stream of ``seed``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from .aircraft import Gusts, InitialState, PointMassParameters
from .config import Settings, settings_from
from .params import BY_FIELD, ParamError, check_names_and_values, section_values

SCENARIO_DIR = Path(__file__).parent / "scenarios"
POINT_MASS_DEFAULTS = {"bank_lag": 0.5, "max_roll_rate": math.radians(15.0), "induced_share": 0.65}
"""The point mass's roll response and the induced share of its drag (f, the height a bank costs) when a
scenario's ``aircraft.point_mass`` section does not set them. f is not the guidance's
``glide.induced_share`` (0.5) on purpose: the planner's turn model is an estimate of the aircraft's."""


class ScenarioError(Exception):
    """A scenario that cannot be used, with the reason for a person (CLI exit code 2)."""


@dataclass(frozen=True)
class ModelEntry:
    """A JSBSim model's engine-out glide as a scenario gives it (``aircraft.jsbsim.<model>``)."""

    airspeed: float
    """Best-glide true airspeed (m/s): the start's airspeed and the one the autopilot holds."""
    glide_ratio: float
    """Straight glide ratio measured at that speed: the guidance's ``glide_ratio``."""


@dataclass(frozen=True)
class Sensors:
    """What the node is given of the flown state (``sensors`` section; all 0: the true state)."""

    position_m: float = 0.0
    """1-sigma noise on x, y and z (m)."""
    heading_deg: float = 0.0
    """1-sigma noise on the ground track (deg)."""
    speed_ms: float = 0.0
    """1-sigma noise on the airspeed (m/s)."""
    bank_deg: float = 0.0
    """1-sigma noise on the bank (deg)."""
    latency_s: float = 0.0
    """Age of a state when it is published (s; rounded to whole command periods)."""
    seed: int = 0
    """Seed of the noise (numpy's default generator)."""
    wind_bias_east: float = 0.0
    """Error of the wind the node is given, east (m/s)."""
    wind_bias_north: float = 0.0
    """Error of the wind the node is given, north (m/s)."""
    wind_noise_ms: float = 0.0
    """1-sigma noise on each axis of the wind the node is given (m/s)."""
    wind_lag_s: float = 0.0
    """Time constant of the low-pass on the wind the node is given (s; 0: the wind at the aircraft)."""

    @property
    def perfect(self) -> bool:
        """No noise and no latency: the node gets the flown state."""
        return not any((self.position_m, self.heading_deg, self.speed_ms, self.bank_deg, self.latency_s))

    @property
    def true_wind(self) -> bool:
        """No bias, noise or lag on the wind: the node gets the wind at the aircraft."""
        return not any((self.wind_bias_east, self.wind_bias_north, self.wind_noise_ms, self.wind_lag_s))

    def invalid_reason(self) -> str:
        """Why these settings cannot be used (a negative sigma, latency, lag or seed), or ''."""
        signed = ("wind_bias_east", "wind_bias_north")
        negative = {f.name: getattr(self, f.name) for f in fields(self)
                    if f.name not in signed and getattr(self, f.name) < 0}
        return f"sensor noise, latency, lag and seed must be >= 0: {negative}" if negative else ""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (module docstring)."""

    name: str
    description: str
    initial: InitialState
    settings: Settings
    """The node's parameters, validated."""
    values: dict[str, Any]
    """The node's parameter values as given in the file (what the spawned node is given)."""
    point_mass_options: dict[str, float] = field(default_factory=dict)
    jsbsim: dict[str, ModelEntry] = field(default_factory=dict)
    wind: tuple[float, float] = (0.0, 0.0)
    """(east, north) constant velocity of the air mass (m/s, blowing toward)."""
    gusts: Gusts = field(default_factory=Gusts)
    """Turbulence on top of the constant wind."""
    sensors: Sensors = field(default_factory=Sensors)
    expect: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    warning: str = ""
    """About unknown parameter names outside the node's prefixes (ignored)."""

    @property
    def windy(self) -> bool:
        """Whether the air moves (a constant wind or gusts): the still-air planner does not plan for it."""
        return any(self.wind) or self.gusts.rms > 0.0

    def point_mass(self) -> PointMassParameters:
        """The point mass: glides (at the guidance's glide ratio) when the guidance plans a glide."""
        g = self.settings.guidance
        options = {**POINT_MASS_DEFAULTS, **self.point_mass_options}
        return PointMassParameters(airspeed=self.initial.airspeed, bank_lag=float(options["bank_lag"]),
                                   max_roll_rate=float(options["max_roll_rate"]),
                                   glide_ratio=g.glide_ratio if g.downrange_mode == "glide" else 0.0,
                                   induced_share=float(options["induced_share"]))

    def with_initial(self, initial: InitialState) -> Scenario:
        """The same guidance and aircraft from another initial state (a custom scenario)."""
        return replace(self, name="custom", description="initial state from the command line", initial=initial)

    def in_glide(self, glide_ratio: float) -> tuple[Scenario, dict[str, Any]]:
        """The scenario with the guidance planning an engine-out glide at ``glide_ratio`` (``downrange.mode``
        glide), and the parameters set for it (schema names)."""
        changed = {BY_FIELD["downrange_mode"].name: "glide", BY_FIELD["glide_ratio"].name: float(glide_ratio)}
        values = {**self.values, **changed}
        try:
            settings = settings_from(values)
        except ParamError as err:
            raise ScenarioError(f"{self.name}: glide ratio {glide_ratio}: {err}") from err
        return replace(self, values=values, settings=settings), changed


def scenario_names() -> list[str]:
    """The bundled scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def scenario_path(name: str) -> Path:
    """A bundled scenario's file by name, or the path of a scenario YAML file."""
    path = Path(name) if name.endswith((".yaml", ".yml")) else SCENARIO_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ScenarioError(f"no scenario {name!r} (bundled: {', '.join(scenario_names())})")
    return path


def _numbers(section: Any, keys: tuple[str, ...], what: str, required: bool = False) -> dict[str, float]:
    """The numbers of a mapping with only ``keys`` (all of them if ``required``); ValueError otherwise."""
    section = section or {}
    if not isinstance(section, Mapping):
        raise ValueError(f"{what} must be a mapping, not {section!r}")
    unknown = sorted(set(section) - set(keys))
    missing = sorted(set(keys) - set(section)) if required else []
    if unknown or missing:
        raise ValueError(f"{what}: " + "; ".join(([f"unknown key(s) {', '.join(map(str, unknown))} (known: "
                                                   f"{', '.join(keys)})"] if unknown else [])
                                                 + ([f"missing {', '.join(missing)}"] if missing else [])))
    values = {k: float(v) for k, v in section.items()}
    if not all(math.isfinite(v) for v in values.values()):
        raise ValueError(f"{what}: not finite: {values}")
    return values


def _aircraft(section: Any) -> tuple[dict[str, float], dict[str, ModelEntry]]:
    """(point-mass options, JSBSim entries) of the ``aircraft`` section."""
    section = section or {}
    if not isinstance(section, Mapping) or set(section) - {"point_mass", "jsbsim"}:
        raise ValueError(f"aircraft: the keys are point_mass and jsbsim, not {sorted(section)}")
    point_mass = _numbers(section.get("point_mass"), tuple(POINT_MASS_DEFAULTS), "aircraft.point_mass")
    entries = {}
    for model, entry in (section.get("jsbsim") or {}).items():
        e = _numbers(entry, ("airspeed", "glide_ratio"), f"aircraft.jsbsim.{model}", required=True)
        if not (e["airspeed"] > 0.0 and e["glide_ratio"] > 0.0):
            raise ValueError(f"aircraft.jsbsim.{model}: airspeed and glide_ratio must be > 0, got {e}")
        entries[str(model)] = ModelEntry(**e)
    return point_mass, entries


def _sensors(section: Any) -> Sensors:
    values = _numbers(section, tuple(f.name for f in fields(Sensors)), "sensors")
    sensors = Sensors(**{k: int(v) if k == "seed" else v for k, v in values.items()})
    if sensors.invalid_reason():
        raise ValueError(f"sensors: {sensors.invalid_reason()}")
    return sensors


def _wind(section: Any) -> tuple[tuple[float, float], Gusts]:
    """(constant wind, gusts) of the ``wind`` section."""
    w = _numbers(section, ("east", "north", "gust_rms", "gust_seed"), "wind")
    gusts = Gusts(w.get("gust_rms", 0.0), int(w.get("gust_seed", 0)))
    if gusts.rms < 0.0 or gusts.seed < 0:
        raise ValueError(f"wind: gust_rms and gust_seed must be >= 0, got {gusts}")
    return (w.get("east", 0.0), w.get("north", 0.0)), gusts


def load_scenario(name: str) -> Scenario:
    """A bundled scenario by name, or a scenario YAML file by path; ScenarioError if it cannot be used."""
    path = scenario_path(name)
    try:
        data = yaml.safe_load(path.read_text())
        sc = data["scenario"]
        i = sc["initial"]
        initial = InitialState(float(i["x"]), float(i["y"]), float(i["altitude"]), float(i["heading"]),
                               float(i["airspeed"]), float(i.get("bank", 0.0)))
        point_mass, jsbsim = _aircraft(sc.get("aircraft"))
        wind, gusts = _wind(sc.get("wind"))
        sensors = _sensors(sc.get("sensors"))
        values = section_values(data)
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as err:
        raise ScenarioError(f"{path}: not a scenario ({type(err).__name__}: {err})") from err
    try:
        warning = check_names_and_values(values, str(path))
        settings = settings_from(values)
    except ParamError as err:
        raise ScenarioError(str(err)) from err
    return Scenario(name=path.stem, description=str(sc.get("description", "")).strip(), initial=initial,
                    settings=settings, values=values, point_mass_options=point_mass, jsbsim=jsbsim,
                    wind=wind, gusts=gusts, sensors=sensors,
                    expect=dict(sc.get("expect") or {}), path=path, warning=warning)
