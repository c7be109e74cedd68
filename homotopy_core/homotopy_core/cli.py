"""Command line of homotopy_core: ``homotopy-core {approach,launch,figures}``.

Exit status: 0 when every solve converged, 1 when one did not, 2 for usage errors.
All quantities are nondimensional (see :mod:`homotopy_core.figures`).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from collections.abc import Sequence

import numpy as np

from . import warm_up
from .approach import solve_approach, turn_branches
from .figures import TURN_NAMES, figure_format_error, plot_approach, plot_launch, write_all
from .launch import linear_tangent_optimum, solve_launch
from .problem import MIN_NODES
from .result import ApproachResult

EXIT_CONVERGED, EXIT_NOT_CONVERGED, EXIT_USAGE = 0, 1, 2
SUMMARY_ROWS = 6
"""Rows of the trajectory printed in the human-readable summary."""
ANGLE_PATTERN = re.compile(r"^\s*([+-]?)\s*(\d*\.?\d*)\s*\*?\s*pi\s*(?:/\s*(\d*\.?\d+))?\s*$", re.IGNORECASE)


def _finite(value: float, text: str) -> float:
    """``value`` (parsed from ``text``), or a usage error when it is nan or infinite."""
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def _finite_float(text: str) -> float:
    """A finite real number argument (not nan or inf)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    return _finite(value, text)


def _pi_multiple(sign: str, factor: str, divisor: str | None) -> float:
    """``[-][factor]*pi[/divisor]`` in rad from the groups of ANGLE_PATTERN; raises ZeroDivisionError."""
    value = (float(factor) if factor else 1.0) * math.pi / (float(divisor) if divisor else 1.0)
    return -value if sign == "-" else value


def _angle(text: str) -> float:
    """Finite angle in rad: a number, or ``[-][k][*]pi[/m]`` such as ``3pi/4`` or ``-5*pi/4``."""
    match = ANGLE_PATTERN.match(text)
    try:
        value = _pi_multiple(*match.groups()) if match else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an angle in rad: {text!r} (e.g. 2.356 or 3pi/4)") from None
    except ZeroDivisionError:
        raise argparse.ArgumentTypeError(f"division by zero in angle {text!r}") from None
    return _finite(value, text)


def _positive_int(text: str) -> int:
    """A positive integer argument."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be positive, got {value}")
    return value


def _approach_nodes(text: str) -> int:
    """Intervals N of an approach solve: an integer of at least the solver's MIN_NODES."""
    value = _positive_int(text)
    if value < MIN_NODES:
        raise argparse.ArgumentTypeError(f"must be at least {MIN_NODES} (the solver's minimum), got {value}")
    return value


def _plot_file(text: str) -> str:
    """A plot file name whose extension matplotlib can write (none: PNG, ``.png`` appended)."""
    reason = figure_format_error(text)
    if reason:
        raise argparse.ArgumentTypeError(reason)
    return text


def _parser() -> argparse.ArgumentParser:
    """Argument parser with the approach, launch and figures subcommands."""
    parser = argparse.ArgumentParser(prog="homotopy-core", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    approach = commands.add_parser("approach", help="plan an emergency approach (seed sections 3-4)")
    approach.add_argument("--x0", type=_finite_float, required=True, help="initial x, threshold at the origin")
    approach.add_argument("--y0", type=_finite_float, required=True, help="initial y")
    approach.add_argument(
        "--psi0",
        type=_angle,
        required=True,
        help="initial heading in rad, e.g. 3pi/4 (write --psi0=-5pi/4 when negative)",
    )
    approach.add_argument("--rf", type=_finite_float, required=True, help="path length to the threshold")
    approach.add_argument(
        "--kappa0", type=_finite_float, default=0.0, help="initial curvature (default 0: wings level)"
    )
    approach.add_argument(
        "--nodes", type=_approach_nodes, default=100, help=f"intervals N, at least {MIN_NODES} (default 100)"
    )
    approach.add_argument("--steps", type=_positive_int, default=20, help="RK4 steps over alpha (default 20)")
    approach.add_argument(
        "--turn",
        choices=("given", "both"),
        default="given",
        help="solve psi0 as given, or both turn directions (seed Fig. 3)",
    )
    launch = commands.add_parser("launch", help="optimal launch by the direct method (seed section 5)")
    launch.add_argument("--nodes", type=_positive_int, default=50, help="intervals N (default 50)")
    for command in (approach, launch):
        command.add_argument("--json", action="store_true", help="print the result as JSON")
        command.add_argument(
            "--plot", type=_plot_file, metavar="FILE", help="write a plot of the result (format from the extension)"
        )
    figures = commands.add_parser("figures", help="write the seed's Fig. 1-3 and 5-7 as PNG files")
    figures.add_argument("--out", required=True, metavar="DIR", help="output directory")
    return parser


def _approach_record(result: ApproachResult, seconds: float) -> dict:
    """JSON-ready summary of an approach plan, with its full trajectory."""
    return {
        "converged": result.converged,
        "status": result.status.name,
        "message": result.message,
        "cost": result.cost,
        "residual_norm": result.residual_norm,
        "bc_error": result.bc_error.tolist(),
        "bc_error_max": float(np.max(np.abs(result.bc_error))),
        "linear_solves": result.linear_solves,
        "time_s": seconds,
        "psi0": result.psi0,
        "turn_direction": result.turn_direction,
        "trajectory": {name: getattr(result, name).tolist() for name in ("r", "x", "y", "psi", "kappa", "u")},
    }


def _json_safe(value):
    """``value`` with non-finite floats replaced by None (strict JSON has no NaN)."""
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_json_safe(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _rows(record: dict, names: Sequence[str]) -> list[str]:
    """A few evenly spaced rows of the trajectory, as aligned text."""
    columns = [np.asarray(record["trajectory"][name]) for name in names]
    picks = np.unique(np.linspace(0, len(columns[0]) - 1, SUMMARY_ROWS).round().astype(int))
    lines = ["  " + "".join(f"{name:>11}" for name in names)]
    lines += ["  " + "".join(f"{column[k]:11.5f}" for column in columns) for k in picks]
    return lines


def _print_approach(records: dict[str, dict]) -> None:
    """Human-readable approach summary, one block per solved turn."""
    for turn, record in records.items():
        print(f"approach plan ({turn}): {record['status']} - {record['message']}")
        print(
            f"  cost J = {record['cost']:.6g}   residual = {record['residual_norm']:.3e}   "
            f"max bc error = {record['bc_error_max']:.3e}"
        )
        turn_name = TURN_NAMES[record["turn_direction"]]
        print(
            f"  linear solves = {record['linear_solves']}   time = {1e3 * record['time_s']:.2f} ms   "
            f"psi0 = {record['psi0']:.6f} rad ({turn_name} turn)"
        )
        print("\n".join(_rows(record, ("r", "x", "y", "psi", "kappa"))))


def _timed(solve, *args, **kwargs):
    """(result, wall seconds) of one call."""
    start = time.perf_counter()
    result = solve(*args, **kwargs)
    return result, time.perf_counter() - start


def _solve_turns(args: argparse.Namespace) -> dict[str, tuple[ApproachResult, float]]:
    """(result, wall seconds) per turn, each solve timed on its own.

    Keys are ``given`` for ``--turn given``, else ``right`` and ``left`` (the 2 pi branches of
    :func:`~homotopy_core.approach.turn_branches`, as :func:`~homotopy_core.approach.solve_both_turns`).
    """
    if args.turn == "given":
        headings = {"given": args.psi0}
    else:
        headings = dict(zip(("right", "left"), turn_branches(args.psi0), strict=True))
    options = {"nodes": args.nodes, "steps": args.steps, "kappa0": args.kappa0}
    return {turn: _timed(solve_approach, args.x0, args.y0, psi0, args.rf, **options) for turn, psi0 in headings.items()}


def _run_approach(args: argparse.Namespace) -> int:
    """The approach subcommand."""
    warm_up(args.nodes)
    solved = _solve_turns(args)
    results = {turn: result for turn, (result, _) in solved.items()}
    records = {turn: _approach_record(result, seconds) for turn, (result, seconds) in solved.items()}
    if args.json:
        print(json.dumps(_json_safe(records["given"] if args.turn == "given" else records), indent=2))
    else:
        _print_approach(records)
    if args.plot:
        plot_approach(list(results.values()), args.plot)
    return EXIT_CONVERGED if all(result.converged for result in results.values()) else EXIT_NOT_CONVERGED


def _run_launch(args: argparse.Namespace) -> int:
    """The launch subcommand."""
    result, seconds = _timed(solve_launch, nodes=args.nodes)
    _, j_star = linear_tangent_optimum()
    names = ("t", "x", "y", "vx", "vy", "theta")
    record = {
        "converged": result.converged,
        "status": result.status.name,
        "message": result.message,
        "cost": result.cost,
        "cost_on_path": result.cost_on_path,
        "alpha": result.alpha,
        "analytic_cost": j_star,
        "cost_error": result.cost - j_star,
        "constraint_norm": result.constraint_norm,
        "linear_solves": result.linear_solves,
        "time_s": seconds,
        "trajectory": {name: getattr(result, name).tolist() for name in names},
    }
    if args.json:
        print(json.dumps(_json_safe(record), indent=2))
    else:
        print(f"launch (direct method): {record['status']} - {record['message']}")
        print(
            f"  vx(1) = {result.cost:.6f} (on the path {result.cost_on_path:.6f}, linear tangent law "
            f"{j_star:.6f})   singular alpha = {result.alpha:.6f}"
        )
        print(
            f"  constraint norm = {result.constraint_norm:.3e}   linear solves = {result.linear_solves}   "
            f"time = {1e3 * seconds:.1f} ms"
        )
        print("\n".join(_rows(record, names)))
    if args.plot and len(result.t):
        plot_launch(result, args.plot)
    return EXIT_CONVERGED if result.converged else EXIT_NOT_CONVERGED


def _run_figures(args: argparse.Namespace) -> int:
    """The figures subcommand."""
    converged = write_all(args.out)
    for name, ok in converged.items():
        print(f"{args.out}/{name}" + ("" if ok else "  (a solve did not converge)"))
    return EXIT_CONVERGED if all(converged.values()) else EXIT_NOT_CONVERGED


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``homotopy-core`` console script; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # argparse exits after --help (0) or a usage error (2)
        return EXIT_USAGE if exc.code else EXIT_CONVERGED
    runners = {"approach": _run_approach, "launch": _run_launch, "figures": _run_figures}
    try:
        return runners[args.command](args)
    except OSError as exc:
        print(f"homotopy-core: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
