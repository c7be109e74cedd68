"""The parameter schema (homotopy_guidance.params, no ROS): one declaration per parameter, and
everything that knows a parameter derived from it: the node's descriptors, the configuration's
validation, the params files in the tree, the docs table, the node's --help and its start-up check."""

import math
import re
import subprocess
from pathlib import Path

import pytest
from ros_helpers import resolve_command

from homotopy_guidance.config import GuidanceConfig, Settings, same_geometry, settings_from
from homotopy_guidance.frames import GeodeticPoint, geodetic_to_enu, runway_course_in_frame
from homotopy_guidance.node import descriptor
from homotopy_guidance.params import (
    BY_NAME,
    PARAMS,
    ParamError,
    check_names_and_values,
    checked,
    load_params_file,
    markdown_table,
    unknown,
    write_params_file,
)

REPO = Path(__file__).resolve().parents[2]
PARAMS_FILES = [REPO / "homotopy_guidance" / "config" / "guidance.yaml",
                *sorted((REPO / "homotopy_guidance" / "homotopy_guidance" / "scenarios").glob("*.yaml"))]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
GEODETIC = {"runway.latitude": 47.46, "runway.longitude": 8.55, "runway.heading_deg": 280.0,
            "frame_origin.latitude": 47.45, "frame_origin.longitude": 8.50}


def test_each_parameter_is_declared_once_with_a_config_field():
    names = [p.name for p in PARAMS]
    assert len(names) == len(set(names)) and all(p.field for p in PARAMS)
    guidance_fields = {p.field for p in PARAMS if not p.node}
    assert guidance_fields == set(GuidanceConfig.__dataclass_fields__)
    assert {p.field for p in PARAMS if p.node} == set(Settings.__dataclass_fields__) - {"guidance"}
    for p in PARAMS:
        assert p.check(p.default) == "", p.name  # every default is valid
        assert p.unit is not None and p.description


@pytest.mark.parametrize("p", PARAMS, ids=lambda p: p.name)
def test_the_node_descriptor_comes_from_the_schema(p):
    d = descriptor(p)
    assert d.description.startswith(p.description) and d.read_only == p.read_only
    assert bool(d.additional_constraints) == (not p.live)
    if p.type_name == "integer" and p.low is not None:
        r = d.integer_range[0]
        assert (r.from_value, r.to_value) == (p.low, p.high)
    elif p.type_name == "double" and p.low is not None and not p.optional:
        r = d.floating_point_range[0]
        assert (r.from_value, r.to_value) == (p.low, p.high)
    else:
        assert not d.integer_range and not d.floating_point_range


@pytest.mark.parametrize("path", PARAMS_FILES, ids=lambda p: p.name)
def test_every_params_file_in_the_tree_is_valid_with_known_names(path):
    values = load_params_file(path)
    assert check_names_and_values(values, str(path)) == ""
    assert settings_from(values).invalid_reason() == ""


def test_the_deployed_params_file_holds_the_schema_defaults():
    """The installed guidance.yaml is what a stack starts from: every value in it is the schema's
    default (an engine-out glide), so the file and the docs' table cannot drift apart."""
    values = load_params_file(PARAMS_FILES[0])
    assert values["downrange.mode"] == "glide"
    different = {name: v for name, v in values.items() if v != BY_NAME[name].default}
    assert not different, f"guidance.yaml differs from the schema's defaults: {different}"


def test_the_docs_table_is_the_schema():
    """Wherever the docs hold the parameter table, it is the one the schema generates."""
    expected = markdown_table()
    header = expected.splitlines()[0]
    found = [(path, path.read_text()) for path in DOCS if header in path.read_text()]
    assert found, f"no parameter table ({header}) in {[str(p) for p in DOCS]}"
    for path, text in found:
        start = text.index(header)
        table = text[start:].split("\n\n", 1)[0].rstrip("\n")
        assert table == expected, f"{path}: the parameter table differs from `python -m homotopy_guidance.params`"


def test_values_are_checked_by_type_range_and_choice():
    assert checked({"runway.x": 5})["runway.x"] == 5.0 and isinstance(checked({"runway.x": 5})["runway.x"], float)
    problems = {
        ("runway.x", "east"): "must be a number", ("solver.nodes", 100.5): "must be an integer",
        ("solver.nodes", True): "must be an integer", ("autostart", 1): "must be a boolean",
        ("turn", "sideways"): "is not one of", ("frame_id", ""): "must not be empty",
        ("limits.max_bank", 1.4): "out of its range [0.01, 1.39]", ("glide_ratio", math.inf): "out of its range",
        ("runway.latitude", 91.0): "out of its range", ("runway.x", math.nan): "out of its range",
    }
    for (name, value), words in problems.items():
        assert words in BY_NAME[name].check(value), (name, value)
        with pytest.raises(ParamError, match="invalid parameters"):
            checked({name: value})
    assert BY_NAME["runway.latitude"].check(math.nan) == ""  # an optional double: NaN is "not given"


def test_one_range_per_parameter():
    """limits.max_bank was (0, 80 deg) in the planner but [0.01, 1.39] rad in the node: one range now."""
    assert GuidanceConfig(max_bank=1.39).invalid_reason() == ""
    assert "max_bank" in GuidanceConfig(max_bank=1.395).invalid_reason()
    assert "max_bank" in GuidanceConfig(max_bank=0.005).invalid_reason()
    assert "downrange.length" in GuidanceConfig(downrange_length=0.5).invalid_reason()


def test_unknown_names_typos_and_foreign():
    typos, foreign = unknown(["runway.heading", "limits.max_bnak", "controller.gain", "use_sim_time", "turn"])
    assert typos == ["limits.max_bnak (did you mean limits.max_bank?)",
                     "runway.heading (did you mean runway.heading_deg?)"]
    assert foreign == ["controller.gain"]
    with pytest.raises(ParamError, match="runway.heading"):
        check_names_and_values({"runway.heading": 1.0}, "test")
    assert "controller.gain" in check_names_and_values({"controller.gain": 1.0}, "test")


def test_the_runway_by_latitude_and_longitude():
    cfg = settings_from(GEODETIC).guidance
    assert cfg.invalid_reason() == "" and cfg.geodetic
    origin, threshold = GeodeticPoint(47.45, 8.50), GeodeticPoint(47.46, 8.55)
    east, north, _ = geodetic_to_enu(threshold, origin)
    assert (cfg.threshold.x, cfg.threshold.y) == (east, north) and 3700.0 < east < 3800.0 and 1100.0 < north < 1120.0
    assert cfg.threshold.course == runway_course_in_frame(threshold, 280.0, origin)
    assert math.isclose(cfg.threshold.course, math.radians(90.0 - 280.0) + 2 * math.pi, abs_tol=math.radians(0.1))
    assert not same_geometry(cfg, settings_from({}).guidance)


@pytest.mark.parametrize(("values", "words"), [
    ({**GEODETIC, "runway.x": 100.0}, "not both"),
    ({**GEODETIC, "runway.course": 1.0}, "not both"),
    ({k: v for k, v in GEODETIC.items() if k != "frame_origin.longitude"}, "frame_origin.longitude as well"),
    ({"runway.latitude": 47.0}, "runway.longitude, runway.heading_deg, frame_origin.latitude"),
])
def test_exactly_one_way_of_giving_the_runway(values, words):
    with pytest.raises(ParamError, match=re.escape(words)):
        settings_from(values)


def test_params_file_round_trip(tmp_path):
    values = {**load_params_file(PARAMS_FILES[0]), "runway.x": 12, "autostart": False}
    path = write_params_file(values, tmp_path / "p.yaml")
    back = load_params_file(path)
    assert back["runway.x"] == 12.0 and isinstance(back["runway.x"], float)
    assert "autostart" not in back  # read only: set on the command line, not in a file the tools write
    assert settings_from(back) == settings_from({k: v for k, v in values.items() if k != "autostart"})


def run_node(ros_env: dict, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([*resolve_command("homotopy_guidance_node", ros_env), *args], env=ros_env,
                          capture_output=True, text=True, timeout=timeout, check=False)


def test_node_help_prints_the_schema_and_exits(ros_env):
    proc = run_node(ros_env, "--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: homotopy_guidance_node")
    assert "Numerical Methods for Trajectory Optimization of Aircraft" in proc.stdout
    for p in PARAMS:
        assert f"  {p.name} ({p.type_name}" in proc.stdout, p.name


def test_node_refuses_a_typo_at_start_up(ros_env):
    """``-p runway.heading:=1.0`` (meant: runway.course) used to start active with course 0, without a word."""
    proc = run_node(ros_env, "--ros-args", "-p", "runway.heading:=1.0", "-p", "autostart:=false")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    out = proc.stdout + proc.stderr
    assert "unknown parameter name(s): runway.heading (did you mean runway.heading_deg?)" in out, out
