"""The homotopy-core command line: in-process through main() and as ``python -m``."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

import homotopy_core
from homotopy_core.approach.problem import MIN_NODES
from homotopy_core.cli import _angle, approach_figure, approach_plans, join_negative_values, main, parse_args
from homotopy_core.direct.launch import linear_tangent_optimum

SEED_FIG1 = ["approach", "--units", "nondimensional", "--x0", "-1", "--y0", "-0.5", "--psi0", "3pi/4", "--rf", "2"]
"""The paper's Fig. 1 case, nondimensional."""
METRES = ["approach", "--x0", "-3000", "--y0", "2000", "--rf", "9000"]
"""4 km abeam-ish, 9 km to fly (m); a heading option is added by each test."""
GRAVITY = 9.80665
MIN_PNG_BYTES = 20_000
SEED_FIGURES = {
    "fig1_homotopy_paths.png",
    "fig2_downranges.png",
    "fig3_turn_directions.png",
    "fig5_launch_step1.png",
    "fig6_launch_step2.png",
    "fig7_determinant.png",
}


def _run_json(capsys, argv: list[str]) -> tuple[int, dict]:
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


def _assert_png(path: Path) -> None:
    """A PNG file of a real drawing: magic bytes, size, and not a blank canvas."""
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > MIN_PNG_BYTES
    pixels = imread(path)
    assert pixels.shape[0] > 300 and pixels.shape[1] > 300
    assert np.std(pixels[..., :3]) > 0.05


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("3pi/4", 3 * math.pi / 4),
        ("-5*pi/4", -5 * math.pi / 4),
        ("pi", math.pi),
        ("-pi/2", -math.pi / 2),
        ("2.5", 2.5),
        ("-1e-3", -1e-3),
    ],
)
def test_angle_argument(text: str, value: float) -> None:
    assert _angle(text) == pytest.approx(value)


def test_approach_json(capsys) -> None:
    code, record = _run_json(capsys, [*SEED_FIG1, "--json"])
    assert code == 0
    assert record["converged"] is True and record["status"] == "SUCCESS"
    assert record["units"]["x"].startswith("L") and record["length_scale_m"] is None and record["airspeed"] is None
    assert record["max_bank_deg"] is None and record["time_to_threshold_s"] is None
    assert record["net_turn_deg"] == pytest.approx(-135.0) and record["psi0_deg"] == pytest.approx(135.0)
    assert 80 <= record["linear_solves"] <= record["linear_solve_bound"] == homotopy_core.linear_solve_count()
    assert record["bc_error_max"] <= 1e-8 and len(record["bc_error"]) == 8
    assert record["residual_norm"] <= 1e-8 and record["time_s"] > 0
    assert record["cost"] == pytest.approx(24.65, abs=0.01)
    assert record["psi0"] == pytest.approx(3 * math.pi / 4)
    trajectory = record["trajectory"]
    assert set(trajectory) == {"r", "x", "y", "psi", "kappa", "u"}
    assert len(trajectory["x"]) == 101
    assert trajectory["x"][0] == pytest.approx(-1.0) and abs(trajectory["x"][-1]) < 1e-8


def test_approach_both_turns_json(capsys) -> None:
    argv = ["approach", "--x0", "-1", "--y0", "-0.5", "--psi0", "3pi/4", "--rf", "3", "--turn", "both", "--json"]
    code, record = _run_json(capsys, argv)
    assert code == 0
    assert set(record) == {"right", "left"}
    assert record["right"]["turn_direction"] == -1 and record["left"]["turn_direction"] == 1
    assert record["left"]["psi0"] == pytest.approx(-5 * math.pi / 4)
    assert record["right"]["cost"] < record["left"]["cost"]


def _table(out: str) -> tuple[list[str], list[list[float]]]:
    """(headers, rows) of the printed trajectory table; a row whose numbers ran together fails here."""
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.split()[:2] in (["r", "[m]"], ["r", "[L]"]))
    headers = re.findall(r"\S+ \[[^\]]+\]", lines[start])
    rows = [line.split() for line in lines[start + 1 :] if line.startswith("  ") and line.strip()]
    for row in rows:
        assert len(row) == len(headers), f"columns run together: {row}"
    return headers, [[float(cell) for cell in row] for row in rows]


def test_approach_text_summary(capsys) -> None:
    assert main([*SEED_FIG1, "--nodes", "50", "--steps", "10"]) == 0
    out = capsys.readouterr().out
    for word in ("SUCCESS", "cost J", "1/L^3", "residual", "bc error", "linear solves = ", "(at most 46)", "time",
                 "right turn, 135.0 deg net", "nondimensional unit of length"):
        assert word in out
    headers, rows = _table(out)
    assert headers == ["r [L]", "x [L]", "y [L]", "psi [deg]", "kappa [1/L]"]
    assert len(rows) == 6 and rows[0][:4] == [0.0, -1.0, -0.5, 135.0] and rows[-1][0] == 2.0


def test_metres_table_keeps_columns_apart_and_shows_bank(capsys) -> None:
    """The table of a metres plan: numbers such as 0.0 and -3000.0 never touch; bank in degrees."""
    assert main([*METRES, "--psi0-deg", "180", "--airspeed", "65"]) == 0
    out = capsys.readouterr().out
    headers, rows = _table(out)
    assert headers == ["r [m]", "x [m]", "y [m]", "psi [deg]", "kappa [1/m]", "bank [deg]"]
    assert rows[0][:4] == [0.0, -3000.0, 2000.0, 180.0] and rows[-1][:3] == [9000.0, 0.0, 0.0]
    for row in rows:  # REP-103: bank = -atan(kappa V^2 / g), shown in degrees
        assert row[5] == pytest.approx(-math.degrees(math.atan(row[4] * 65.0**2 / GRAVITY)), abs=0.01)
    assert "right turn, 180.0 deg net" in out and "time to the threshold = 138.5 s" in out
    assert re.search(r"max bank = \d+\.\d deg at 65 m/s", out) and "1/m^3" in out
    assert "nondimensional unit" not in out


def test_metres_are_the_nondimensional_problem_scaled(capsys) -> None:
    """--units m solves the problem scaled by the distance to the threshold and prints it in metres."""
    _, metres = _run_json(capsys, [*METRES, "--psi0", "-pi/2", "--json"])
    scale = math.hypot(3000.0, 2000.0)
    nondim = ["approach", "--units", "nondimensional", f"--x0={-3000 / scale!r}", f"--y0={2000 / scale!r}",
              "--psi0=-pi/2", f"--rf={9000 / scale!r}", "--json"]
    _, reference = _run_json(capsys, nondim)
    assert metres["status"] == reference["status"] == "SUCCESS"
    assert metres["length_scale_m"] == pytest.approx(scale) and metres["units"]["kappa"] == "1/m"
    for name, power in (("r", 1), ("x", 1), ("y", 1), ("kappa", -1), ("u", -2)):
        expected = np.asarray(reference["trajectory"][name]) * scale**power
        assert np.allclose(metres["trajectory"][name], expected, rtol=1e-9, atol=1e-9 * scale**power)
    assert metres["trajectory"]["psi"] == reference["trajectory"]["psi"]
    assert metres["cost"] == pytest.approx(reference["cost"] / scale**3, rel=1e-12)


@pytest.mark.parametrize(
    ("heading", "psi0"),
    [
        (["--psi0", "-pi/2"], -math.pi / 2),
        (["--psi0", "-5pi/4"], -5 * math.pi / 4),
        (["--psi0=-5*pi/4"], -5 * math.pi / 4),
        (["--psi0", "-1.5"], -1.5),
        (["--psi0-deg", "-225"], -5 * math.pi / 4),
        (["--psi0-deg", "135"], 3 * math.pi / 4),
    ],
)
def test_negative_and_degree_headings(capsys, heading: list[str], psi0: float) -> None:
    code, record = _run_json(capsys, [*METRES, *heading, "--nodes", "20", "--steps", "5", "--json"])
    assert code == 0 and record["psi0"] == pytest.approx(psi0, abs=1e-15)
    assert record["turn_direction"] == (1 if psi0 < 0 else -1)


def test_join_negative_values_leaves_options_alone() -> None:
    assert join_negative_values(["--psi0", "-pi/2", "--x0", "-3e3"]) == ["--psi0=-pi/2", "--x0=-3e3"]
    assert join_negative_values(["--psi0", "--rf", "2"]) == ["--psi0", "--rf", "2"]
    assert join_negative_values(["--psi0", "-h"]) == ["--psi0", "-h"]
    assert join_negative_values(["--nodes", "-5", "--psi0"]) == ["--nodes", "-5", "--psi0"]


def test_degrees_and_radians_give_the_same_plan(capsys) -> None:
    _, degrees = _run_json(capsys, [*METRES, "--psi0-deg", "135", "--json"])
    _, radians = _run_json(capsys, [*METRES, "--psi0", "3pi/4", "--json"])
    degrees.pop("time_s"), radians.pop("time_s")
    assert degrees == radians


def test_airspeed_gives_bank_and_time_to_threshold(capsys) -> None:
    code, record = _run_json(capsys, [*METRES, "--psi0", "-pi/2", "--airspeed", "65", "--json"])
    assert code == 0 and record["airspeed"] == 65.0
    kappa, bank = np.asarray(record["trajectory"]["kappa"]), np.asarray(record["trajectory"]["bank"])
    assert np.allclose(np.tan(bank), -kappa * 65.0**2 / GRAVITY, rtol=1e-12, atol=1e-15)
    assert record["max_bank_deg"] == pytest.approx(math.degrees(np.max(np.abs(bank))))
    assert 5.0 < record["max_bank_deg"] < 60.0
    assert record["time_to_threshold_s"] == pytest.approx(9000.0 / 65.0)


def test_initial_bank_in_degrees(capsys) -> None:
    """--bank0-deg -20 (REP-103: left wing down) starts the path in a left turn at that bank."""
    code, record = _run_json(capsys, [*METRES, "--psi0", "1", "--airspeed", "60", "--bank0-deg", "-20", "--json"])
    assert code == 0
    assert record["trajectory"]["bank"][0] == pytest.approx(math.radians(-20.0), abs=1e-12)
    assert record["trajectory"]["kappa"][0] == pytest.approx(GRAVITY * math.tan(math.radians(20.0)) / 60.0**2)


def test_infeasible_text_gives_status_and_reason_not_a_table(capsys) -> None:
    assert main([*METRES[:-1], "3000", "--psi0-deg", "180", "--airspeed", "65"]) == 1
    out = capsys.readouterr().out
    assert "approach plan (given): INFEASIBLE" in out
    assert "reason: infeasible problem: downrange 3000 is not longer than the distance 3605.55 to the threshold" in out
    assert "nan" not in out.lower() and "[m]" not in out and "cost" not in out
    assert len(out.splitlines()) == 3


def test_help_gives_units_and_cites_the_paper(capsys) -> None:
    assert main(["approach", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split("options:", 1)[1].split())
    for option, unit in (("--x0 LENGTH", "(m"), ("--y0 LENGTH", "(m"), ("--rf LENGTH", "(m)"), ("--psi0 RAD", "rad"),
                         ("--psi0-deg DEG", "degrees"), ("--kappa0 CURVATURE", "1/m"), ("--bank0-deg DEG", "deg"),
                         ("--airspeed M/S", "m/s"), ("--nodes N", "count"), ("--steps STEPS", "count")):
        described = text.split(f" {option} ", 1)[1][:120]
        assert unit in described, (option, described)
    for argv in (["--help"], ["approach", "--help"], ["launch", "--help"], ["figures", "--help"]):
        assert main(argv) == 0
        shown = " ".join(capsys.readouterr().out.split())
        assert "seed" not in shown.lower()
        assert 'Seiya Ueno, "Numerical Methods for Trajectory Optimization of Aircraft"' in shown


@pytest.mark.parametrize(
    ("units", "length"), [(["--units", "m"], "(m)"), (["--units", "nondimensional"], "(nondimensional length)")]
)
def test_plot_labels_say_the_unit(units: list[str], length: str) -> None:
    args = parse_args([*METRES, *units, "--psi0", "3pi/4", "--nodes", "20", "--steps", "5"])
    fig = approach_figure(approach_plans(args), args)
    path_axes, curvature_axes, rate_axes = fig.axes
    for label in (path_axes.get_xlabel(), path_axes.get_ylabel(), rate_axes.get_xlabel()):
        assert label.endswith(length), label
    assert curvature_axes.get_ylabel().endswith("(1/m)" if length == "(m)" else "(1/L)")
    texts = [fig.get_suptitle(), *(ax.get_title() for ax in fig.axes), *(ax.get_ylabel() for ax in fig.axes)]
    assert ("nondimensional" in " ".join(texts + [path_axes.get_xlabel()])) == (length != "(m)")
    assert "Seiya Ueno" in fig.get_suptitle() and "seed" not in " ".join(texts).lower()


def test_plot_with_airspeed_draws_bank_in_degrees() -> None:
    args = parse_args([*METRES, "--psi0", "3pi/4", "--airspeed", "65", "--turn", "both", "--nodes", "20",
                       "--steps", "5"])
    fig = approach_figure(approach_plans(args), args)
    _, bank_axes, rate_axes = fig.axes
    assert bank_axes.get_ylabel().startswith("bank angle") and "deg" in bank_axes.get_ylabel()
    assert rate_axes.get_ylabel() == "roll rate (deg/s)" and len(bank_axes.get_lines()) == 2


def test_infeasible_approach_exits_1_with_strict_json(capsys) -> None:
    code, record = _run_json(capsys, ["approach", "--x0", "-1", "--y0", "-0.5", "--psi0", "0", "--rf", "1", "--json"])
    assert code == 1
    assert record["converged"] is False and record["status"] == "INFEASIBLE"
    assert record["cost"] is None  # NaN is not JSON


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["approach"],
        ["approach", "--x0", "-1", "--y0", "0", "--psi0", "north", "--rf", "2"],
        [*SEED_FIG1, "--nodes", "0"],
        [*SEED_FIG1, "--turn", "sideways"],
        [*SEED_FIG1, "--units", "feet"],
        ["launch", "--nodes", "x"],
        ["figures"],
        ["fly"],
    ],
)
def test_usage_errors_exit_2(capsys, argv: list[str]) -> None:
    assert main(argv) == 2
    assert "error" in capsys.readouterr().err


def _usage_error(capsys, argv: list[str]) -> str:
    """The error line of a usage error (exit 2, nothing on stdout, no traceback)."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "Traceback" not in captured.err
    return captured.err.strip().splitlines()[-1]


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        ([*METRES, "--psi0", "1", "--psi0-deg", "60"], "argument --psi0-deg: not allowed with argument --psi0"),
        ([*METRES], "one of the arguments --psi0 --psi0-deg is required"),
        ([*METRES, "--psi0", "-north"], "argument --psi0: not an angle in rad: '-north'"),
        ([*METRES, "--psi0", "1", "--airspeed", "0"], "argument --airspeed: must be positive"),
        ([*METRES, "--psi0", "1", "--bank0-deg", "10"], "argument --bank0-deg: needs --airspeed"),
        ([*METRES, "--psi0", "1", "--airspeed", "60", "--bank0-deg", "-90"], "within (-90, 90) deg"),
        ([*METRES, "--psi0", "1", "--kappa0", "0", "--airspeed", "60", "--bank0-deg", "5"], "not allowed with"),
        ([*METRES, "--units", "nondimensional", "--psi0", "1", "--airspeed", "60"], "needs lengths in metres"),
    ],
)
def test_option_combination_errors(capsys, argv: list[str], expected: str) -> None:
    line = _usage_error(capsys, argv)
    assert line.startswith("homotopy-core approach: error: ") and expected in line


@pytest.mark.parametrize("angle", ["pi/0", "3pi/0.0", "-5*pi/00"])
def test_angle_division_by_zero_is_usage_error(capsys, angle: str) -> None:
    argv = ["approach", "--x0", "-1", "--y0", "-0.5", f"--psi0={angle}", "--rf", "2"]
    line = _usage_error(capsys, argv)
    assert "argument --psi0" in line and "division by zero" in line


def _seed_with(option: str, value: str) -> list[str]:
    """SEED_FIG1 (with --kappa0 0) with one option's value replaced, as ``option=value`` (may be negative)."""
    argv = [*SEED_FIG1, "--kappa0", "0"]
    index = argv.index(option)
    return [*argv[:index], f"{option}={value}", *argv[index + 2 :]]


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--x0", "nan"),
        ("--y0", "inf"),
        ("--psi0", "nan"),
        ("--psi0", "-inf"),
        pytest.param("--psi0", "9" * 400 + "pi", id="--psi0-huge_pi"),
        ("--rf", "inf"),
        ("--rf", "1e400"),
        ("--kappa0", "-inf"),
    ],
)
def test_non_finite_numbers_are_usage_errors(capsys, tmp_path: Path, option: str, value: str) -> None:
    plot = tmp_path / "plan.png"
    line = _usage_error(capsys, [*_seed_with(option, value), "--plot", str(plot)])
    assert f"argument {option}" in line and "finite" in line
    assert not plot.exists()


@pytest.mark.parametrize("nodes", [str(MIN_NODES - 1), "2"])
def test_nodes_below_solver_minimum_is_usage_error(capsys, nodes: str) -> None:
    line = _usage_error(capsys, [*SEED_FIG1, "--nodes", nodes])
    assert "argument --nodes" in line and str(MIN_NODES) in line


def test_nodes_at_solver_minimum_runs(capsys) -> None:
    code, record = _run_json(capsys, [*SEED_FIG1, "--nodes", str(MIN_NODES), "--steps", "2", "--json"])
    assert code in (0, 1) and len(record["trajectory"]["x"]) == MIN_NODES + 1


@pytest.mark.parametrize("command", [SEED_FIG1, ["launch", "--nodes", "10"]])
def test_unsupported_plot_format_is_usage_error_before_solving(capsys, tmp_path: Path, command: list[str]) -> None:
    plot = tmp_path / "out.xyz"
    line = _usage_error(capsys, [*command, "--plot", str(plot)])
    assert "argument --plot" in line and "xyz" in line and "png" in line
    assert not plot.exists()


@pytest.mark.parametrize("name", ["plan.PNG", "plan.svg", "plan"])
def test_supported_plot_formats_are_accepted(tmp_path: Path, name: str) -> None:
    assert main([*SEED_FIG1, "--nodes", "20", "--steps", "5", "--plot", str(tmp_path / name)]) == 0
    assert {path.suffix.lower() for path in tmp_path.iterdir()} == {Path(name).suffix.lower() or ".png"}


def test_both_turns_times_are_per_turn(capsys) -> None:
    """Each turn reports its own solve's time (before, both got half of the pair's)."""
    argv = ["approach", "--x0", "-1", "--y0", "-0.5", "--psi0", "3pi/4", "--rf", "3", "--turn", "both", "--json"]
    code, record = _run_json(capsys, [*argv, "--nodes", "20", "--steps", "5"])
    assert code == 0
    right, left = record["right"]["time_s"], record["left"]["time_s"]
    assert right > 0.0 and left > 0.0 and right != left


def test_help_exits_0(capsys) -> None:
    assert main(["--help"]) == 0
    assert "approach" in capsys.readouterr().out


def test_unwritable_plot_exits_2(capsys, tmp_path: Path) -> None:
    assert main([*SEED_FIG1, "--plot", str(tmp_path / "missing" / "plan.png")]) == 2
    assert "error" in capsys.readouterr().err


def test_launch_json(capsys) -> None:
    code, record = _run_json(capsys, ["launch", "--json"])
    _, j_star = linear_tangent_optimum()
    assert code == 0 and record["status"] == "SUCCESS"
    assert record["alpha"] == pytest.approx(0.682, abs=1e-3)
    assert record["analytic_cost"] == pytest.approx(j_star)
    assert abs(record["cost_error"]) < 3e-5 and record["cost"] == pytest.approx(record["cost_on_path"], abs=2e-6)
    assert record["linear_solves"] == 445 and record["constraint_norm"] <= 1e-8
    assert len(record["trajectory"]["theta"]) == 51


def test_plots_are_written(tmp_path: Path) -> None:
    assert main([*SEED_FIG1, "--turn", "both", "--plot", str(tmp_path / "plan.png")]) == 0
    assert main(["launch", "--nodes", "30", "--plot", str(tmp_path / "launch.png")]) == 0
    _assert_png(tmp_path / "plan.png")
    _assert_png(tmp_path / "launch.png")


def test_figures_writes_every_seed_figure(capsys, tmp_path: Path) -> None:
    assert main(["figures", "--out", str(tmp_path / "figs")]) == 0
    assert {path.name for path in (tmp_path / "figs").iterdir()} == SEED_FIGURES
    for name in SEED_FIGURES:
        _assert_png(tmp_path / "figs" / name)
    assert len(capsys.readouterr().out.splitlines()) == len(SEED_FIGURES)


def _module_run(*argv: str) -> subprocess.CompletedProcess:
    package_root = Path(homotopy_core.__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(package_root), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, "-m", "homotopy_core.cli", *argv]
    return subprocess.run(command, capture_output=True, text=True, env=env, timeout=300, check=False)


def test_module_entry_point() -> None:
    done = _module_run(*SEED_FIG1, "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["status"] == "SUCCESS"
    usage = _module_run("approach", "--x0", "1")
    assert usage.returncode == 2 and "required" in usage.stderr
    infeasible = _module_run("approach", "--x0", "3", "--y0", "0", "--psi0", "0", "--rf", "2")
    assert infeasible.returncode == 1 and "INFEASIBLE" in infeasible.stdout
