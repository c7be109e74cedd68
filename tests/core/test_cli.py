"""The homotopy-core command line: in-process through main() and as ``python -m``."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

import homotopy_core
from homotopy_core.cli import _angle, main
from homotopy_core.launch import linear_tangent_optimum
from homotopy_core.problem import MIN_NODES

SEED_FIG1 = ["approach", "--x0", "-1", "--y0", "-0.5", "--psi0", "3pi/4", "--rf", "2"]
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
    assert record["linear_solves"] == homotopy_core.linear_solve_count()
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


def test_approach_text_summary(capsys) -> None:
    assert main([*SEED_FIG1, "--nodes", "50", "--steps", "10"]) == 0
    out = capsys.readouterr().out
    for word in ("SUCCESS", "cost J", "residual", "bc error", "linear solves = 42", "time", "kappa"):
        assert word in out
    assert len([line for line in out.splitlines() if line.startswith("      ")]) >= 5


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
