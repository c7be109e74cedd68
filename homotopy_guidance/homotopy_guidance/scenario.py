"""Closed-loop scenarios: an initial state, the aircraft, and the guidance node's parameters.

A scenario file (``scenarios/*.yaml``) has two sections: ``scenario`` (``description``,
``initial`` state, ``aircraft`` options, ``expect``ed outcome) and the node's ROS 2 parameters
(``homotopy_guidance: ros__parameters``), so that it is also the params file of its recorded
flight (``homotopy_guidance_replay --params``). The parameters are checked by the schema
(:mod:`homotopy_guidance.params`) when the scenario is loaded, like the node checks them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from .aircraft import InitialState, PointMassParameters
from .config import Settings, settings_from
from .params import ParamError, check_names_and_values, section_values

SCENARIO_DIR = Path(__file__).parent / "scenarios"
POINT_MASS_DEFAULTS = {"bank_lag": 0.5, "max_roll_rate": math.radians(15.0)}
"""The point mass's roll response when a scenario's ``aircraft`` section does not set it."""


class ScenarioError(Exception):
    """A scenario that cannot be used, with the reason for a person (CLI exit code 2)."""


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
    aircraft: dict[str, float] = field(default_factory=dict)
    expect: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    warning: str = ""
    """About unknown parameter names outside the node's prefixes (ignored)."""

    def point_mass(self) -> PointMassParameters:
        """The point mass: glides (at the guidance's glide ratio) when the guidance plans a glide."""
        g = self.settings.guidance
        options = {**POINT_MASS_DEFAULTS, **self.aircraft}
        return PointMassParameters(airspeed=self.initial.airspeed, bank_lag=float(options["bank_lag"]),
                                   max_roll_rate=float(options["max_roll_rate"]),
                                   glide_ratio=g.glide_ratio if g.downrange_mode == "glide" else 0.0)

    def with_initial(self, initial: InitialState) -> Scenario:
        """The same guidance and aircraft from another initial state (a custom scenario)."""
        return replace(self, name="custom", description="initial state from the command line", initial=initial)


def scenario_names() -> list[str]:
    """The bundled scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def scenario_path(name: str) -> Path:
    """A bundled scenario's file by name, or the path of a scenario YAML file."""
    path = Path(name) if name.endswith((".yaml", ".yml")) else SCENARIO_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ScenarioError(f"no scenario {name!r} (bundled: {', '.join(scenario_names())})")
    return path


def load_scenario(name: str) -> Scenario:
    """A bundled scenario by name, or a scenario YAML file by path; ScenarioError if it cannot be used."""
    path = scenario_path(name)
    try:
        data = yaml.safe_load(path.read_text())
        sc = data["scenario"]
        i = sc["initial"]
        initial = InitialState(float(i["x"]), float(i["y"]), float(i["altitude"]), float(i["heading"]),
                               float(i["airspeed"]), float(i.get("bank", 0.0)))
        aircraft = {k: float(v) for k, v in (sc.get("aircraft") or {}).items()}
        values = section_values(data)
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as err:
        raise ScenarioError(f"{path}: not a scenario ({err!r})") from err
    try:
        warning = check_names_and_values(values, str(path))
        settings = settings_from(values)
    except ParamError as err:
        raise ScenarioError(str(err)) from err
    return Scenario(name=path.stem, description=str(sc.get("description", "")).strip(), initial=initial,
                    settings=settings, values=values, aircraft=aircraft, expect=dict(sc.get("expect") or {}),
                    path=path, warning=warning)
