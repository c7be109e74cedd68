"""Command line of homotopy_core: ``homotopy-core {approach,launch,figures}``.

The methods are those of Seiya Ueno, "Numerical Methods for Trajectory Optimization of
Aircraft": the indirect homotopy method on the approach problem (``approach``), the direct
method on the launch problem (``launch``); ``figures`` redraws the paper's Fig. 1-3 and 5-7.

``approach`` takes lengths in metres (``--units m``, the default): the runway threshold at the
origin, the landing direction +x, y to the left of it; the heading counter-clockwise from +x,
in rad (``--psi0``: a number or ``[k][*]pi[/m]``, negative ones too: ``--psi0 -pi/2``) or in
degrees (``--psi0-deg``). It solves the problem scaled by the distance to the threshold (as the
guidance node does) and prints and plots it in metres; ``--units nondimensional`` solves the
numbers as given (the paper's examples). ``--airspeed`` (m/s) adds the bank angle of a level
coordinated turn, ``tan(phi) = -kappa V**2 / g`` (REP-103: right wing down positive, so a left
turn banks negative), and the time to the threshold, downrange / airspeed. ``launch`` and
``figures`` are nondimensional, as in the paper.

Exit status: 0 when every solve converged, 1 when one did not, 2 for usage errors.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from . import (
    ApproachProblem,
    ApproachResult,
    bank_angle,
    bank_rate,
    curvature_from_bank,
    linear_tangent_optimum,
    solve_approach,
    solve_launch,
    turn_branches,
    warm_up,
)
from .approach.problem import MIN_NODES
from .figures import TURN_NAMES, figure_format_error, plot_launch, write_all

EXIT_CONVERGED, EXIT_NOT_CONVERGED, EXIT_USAGE = 0, 1, 2
SUMMARY_ROWS = 6
"""Rows of the trajectory printed in the human-readable summary."""
COLUMN_GAP = "  "
"""Between two columns of a printed table: numbers never run together."""
ANGLE_PATTERN = re.compile(r"^\s*([+-]?)\s*(\d*\.?\d*)\s*\*?\s*pi\s*(?:/\s*(\d*\.?\d+))?\s*$", re.IGNORECASE)
METHOD = 'Seiya Ueno, "Numerical Methods for Trajectory Optimization of Aircraft"'
"""The paper whose methods the solvers implement (cited in the help and the figure titles)."""
UNITS = ("m", "nondimensional")
LENGTH_UNIT = {"m": "m", "nondimensional": "L"}
"""Length unit of each ``--units`` in the table headers (L: the nondimensional unit of length)."""
VALUE_OPTIONS = frozenset({"--x0", "--y0", "--psi0", "--psi0-deg", "--rf", "--kappa0", "--bank0-deg", "--airspeed"})
"""Options whose value may start with '-' (see :func:`join_negative_values`)."""
PLOT_MARK = 0.12
"""Heading arrow length in the plot, as a fraction of the problem's size (the larger of distance and rF)."""
PLOT_RUNWAY = 0.15
"""Runway length drawn beyond the threshold, as a fraction of the problem's size."""
PLOT_DPI = 130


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


def _positive_float(text: str) -> float:
    """A finite number above zero (an airspeed in m/s)."""
    value = _finite_float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return value


def _pi_multiple(sign: str, factor: str, divisor: str | None) -> float:
    """``[-][factor]*pi[/divisor]`` in rad from the groups of ANGLE_PATTERN; raises ZeroDivisionError."""
    value = (float(factor) if factor else 1.0) * math.pi / (float(divisor) if divisor else 1.0)
    return -value if sign == "-" else value


def _angle(text: str) -> float:
    """Finite angle in rad: a number, or ``[-][k][*]pi[/m]`` such as ``3pi/4`` or ``-5*pi/4`` (no eval)."""
    match = ANGLE_PATTERN.match(text)
    try:
        value = _pi_multiple(*match.groups()) if match else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an angle in rad: {text!r} (e.g. 2.356, 3pi/4 or -pi/2)") from None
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


def join_negative_values(argv: Sequence[str]) -> list[str]:
    """``argv`` with ``--psi0 -pi/2`` written as ``--psi0=-pi/2`` for every option of VALUE_OPTIONS.

    argparse takes a token starting with '-' for an option unless it is a plain negative number, so
    ``--psi0 -pi/2`` or ``--psi0 -5pi/4`` would fail with "expected one argument". A token after
    such an option that starts with a single '-' (not ``-h``, the only short option) is its value.
    """
    joined: list[str] = []
    tokens = list(argv)
    i = 0
    while i < len(tokens):
        token = tokens[i]
        following = tokens[i + 1] if i + 1 < len(tokens) else ""
        if token in VALUE_OPTIONS and following.startswith("-") and not following.startswith("--") \
                and following != "-h":
            joined.append(f"{token}={following}")
            i += 2
        else:
            joined.append(token)
            i += 1
    return joined


APPROACH_DESCRIPTION = f"""\
Minimum curvature-rate path of a given length from an initial position and heading to the
runway threshold, by the homotopy method of
{METHOD} (sections 3-4).

Frame: the threshold at the origin, landing along +x, y to the left of the landing direction;
headings counter-clockwise from +x (0: flying along the runway in the landing direction, 90 deg:
towards +y, 180 deg: against the landing direction). Lengths in metres unless
--units nondimensional. Bank angles follow REP-103: right wing down positive."""
APPROACH_EPILOG = """\
examples:
  homotopy-core approach --x0 -3000 --y0 2000 --psi0-deg 180 --rf 9000 --airspeed 65
  homotopy-core approach --x0 -3000 --y0 2000 --psi0 -pi/2 --rf 9000 --turn both --plot plan.png
  homotopy-core approach --units nondimensional --x0 -1 --y0 -0.5 --psi0 3pi/4 --rf 2   (the paper's Fig. 1)"""


def _parser() -> argparse.ArgumentParser:
    """Argument parser with the approach, launch and figures subcommands."""
    parser = argparse.ArgumentParser(
        prog="homotopy-core",
        description=f"Emergency-approach and launch trajectory optimisation by the methods of {METHOD}.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    approach = commands.add_parser(
        "approach",
        help=f"plan an emergency approach ({METHOD}, sections 3-4)",
        description=APPROACH_DESCRIPTION,
        epilog=APPROACH_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    approach.add_argument(
        "--units", choices=UNITS, default="m",
        help="unit of the lengths --x0, --y0, --rf, --kappa0 (default m: metres; nondimensional: as in the paper)",
    )
    approach.add_argument("--x0", type=_finite_float, required=True, metavar="LENGTH",
                          help="initial position along the landing direction (m, see --units; negative: before the "
                          "threshold)")
    approach.add_argument("--y0", type=_finite_float, required=True, metavar="LENGTH",
                          help="initial position across it (m; positive: left of the landing direction)")
    heading = approach.add_mutually_exclusive_group(required=True)
    heading.add_argument("--psi0", type=_angle, metavar="RAD",
                         help="initial heading in rad, counter-clockwise from the landing direction +x: a number "
                         "or [k][*]pi[/m], e.g. 3pi/4 or -pi/2; its 2 pi branch chooses the turn: [0, 2 pi) right, "
                         "[-2 pi, 0) left")
    heading.add_argument("--psi0-deg", type=_finite_float, metavar="DEG",
                         help="the same in degrees, e.g. 135 or -225 ([0, 360) right, [-360, 0) left)")
    approach.add_argument("--rf", type=_finite_float, required=True, metavar="LENGTH",
                          help="downrange: the path length to fly to the threshold (m), longer than the distance")
    start_turn = approach.add_mutually_exclusive_group()
    start_turn.add_argument("--kappa0", type=_finite_float, metavar="CURVATURE",
                            help="initial curvature (1/m, positive: turning left; default 0: wings level)")
    start_turn.add_argument("--bank0-deg", type=_finite_float, metavar="DEG",
                            help="initial bank angle in deg (REP-103: right wing down positive; needs --airspeed)")
    approach.add_argument("--airspeed", type=_positive_float, metavar="M/S",
                          help="true airspeed (m/s): shows the bank angle (deg, tan phi = -kappa V^2 / g) and the "
                          "time to the threshold (s, downrange / airspeed); needs --units m")
    approach.add_argument("--nodes", type=_approach_nodes, default=100, metavar="N",
                          help=f"intervals N of the discretisation (count, at least {MIN_NODES}; default 100)")
    approach.add_argument("--steps", type=_positive_int, default=20,
                          help="RK4 steps over the homotopy parameter alpha (count; default 20)")
    approach.add_argument("--turn", choices=("given", "both"), default="given",
                          help="given: the heading as given; both: the right and the left turn (the paper's Fig. 3)")
    approach.set_defaults(check=lambda args: _check_approach(args, approach))
    launch_help = f"optimal launch by the direct method ({METHOD}, section 5; nondimensional)"
    launch = commands.add_parser("launch", help=launch_help, description=launch_help)
    launch.add_argument("--nodes", type=_positive_int, default=50, metavar="N",
                        help="intervals N of the discretisation (count; default 50)")
    for command in (approach, launch):
        command.add_argument("--json", action="store_true", help="print the result as JSON")
        command.add_argument(
            "--plot", type=_plot_file, metavar="FILE", help="write a plot of the result (format from the extension)"
        )
    figures_help = f"write Fig. 1-3 and 5-7 of {METHOD} as PNG files"
    figures = commands.add_parser("figures", help=figures_help, description=figures_help)
    figures.add_argument("--out", required=True, metavar="DIR", help="output directory")
    return parser


def _check_approach(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Usage errors across options (exit 2 through ``parser.error``, ``parser`` the approach subcommand's)."""
    if args.airspeed is not None and args.units != "m":
        parser.error("argument --airspeed: needs lengths in metres (--units m) for the bank angle")
    if args.bank0_deg is not None and args.airspeed is None:
        parser.error("argument --bank0-deg: needs --airspeed (the bank of a turn depends on the speed)")
    if args.bank0_deg is not None and not abs(args.bank0_deg) < 90.0:
        parser.error(f"argument --bank0-deg: must be within (-90, 90) deg, got {args.bank0_deg:g}")


@dataclass(frozen=True)
class Plan:
    """One approach solve, in the units of the command line (lengths m or nondimensional).

    ``result`` is the solver's (nondimensional) solution, ``scale`` the length of its unit in the
    command line's unit (the distance to the threshold in m for ``--units m``, 1 otherwise).
    """

    result: ApproachResult
    scale: float
    seconds: float
    """Wall time of the solve (s)."""
    airspeed: float | None
    """m/s, or None."""

    @property
    def r(self) -> np.ndarray:
        """Downrange (length unit)."""
        return self.result.r * self.scale

    @property
    def x(self) -> np.ndarray:
        return self.result.x * self.scale

    @property
    def y(self) -> np.ndarray:
        return self.result.y * self.scale

    @property
    def kappa(self) -> np.ndarray:
        """Curvature (1/length unit)."""
        return self.result.kappa / self.scale

    @property
    def u(self) -> np.ndarray:
        """Curvature rate d kappa / d r (1/length unit**2)."""
        return self.result.u / self.scale**2

    @property
    def cost(self) -> float:
        """J = integral of u**2 / 2 dr (1/length unit**3)."""
        return self.result.cost / self.scale**3

    @property
    def bank(self) -> np.ndarray | None:
        """REP-103 bank angle (rad) of a level coordinated turn at the airspeed; None without one."""
        return None if self.airspeed is None else np.asarray(bank_angle(self.kappa, self.airspeed))

    @property
    def bank_rate(self) -> np.ndarray | None:
        """Roll rate (rad/s) flying the path at the airspeed; None without one."""
        return None if self.airspeed is None else np.asarray(bank_rate(self.kappa, self.u, self.airspeed))

    @property
    def net_turn_deg(self) -> float:
        """Heading change from the start to the threshold (deg, positive: left), psi(rF) = 0."""
        return -math.degrees(self.result.psi0)

    @property
    def max_bank_deg(self) -> float:
        """Largest |bank| (deg); NaN without an airspeed or a path."""
        bank = self.bank
        if bank is None or not np.all(np.isfinite(bank)):
            return math.nan
        return math.degrees(float(np.max(np.abs(bank))))

    @property
    def time_to_threshold(self) -> float:
        """Flight time along the path at the airspeed (s): downrange / airspeed; NaN without one."""
        return math.nan if self.airspeed is None else float(self.r[-1]) / self.airspeed


def _initial_curvature(args: argparse.Namespace) -> float:
    """--kappa0 (1/length unit), or the curvature of --bank0-deg at --airspeed (1/m), or 0."""
    if args.bank0_deg is not None:
        return float(curvature_from_bank(math.radians(args.bank0_deg), args.airspeed))
    return 0.0 if args.kappa0 is None else args.kappa0


def _solve(args: argparse.Namespace, psi0: float) -> Plan:
    """One timed solve at heading ``psi0`` (rad); in metres, scaled by the distance to the threshold.

    Data the solver refuses at once (invalid, infeasible) are passed unscaled, so that the reason
    it gives names the lengths as the user gave them.
    """
    kappa0 = _initial_curvature(args)
    scale = 1.0
    if args.units == "m":
        problem = ApproachProblem(args.x0, args.y0, psi0, args.rf, args.nodes, kappa0)
        if not (problem.invalid_reason() or problem.infeasible_reason()):
            scale = problem.distance if problem.distance > 0.0 else args.rf
    start = time.perf_counter()
    result = solve_approach(args.x0 / scale, args.y0 / scale, psi0, args.rf / scale, nodes=args.nodes,
                            steps=args.steps, kappa0=kappa0 * scale)
    return Plan(result, scale, time.perf_counter() - start, args.airspeed)


def approach_plans(args: argparse.Namespace) -> dict[str, Plan]:
    """One plan per turn, each solve timed on its own.

    Keys are ``given`` for ``--turn given``, else ``right`` and ``left`` (the 2 pi branches of
    :func:`~homotopy_core.turn_branches`, as :func:`~homotopy_core.solve_both_turns`).
    """
    psi0 = args.psi0 if args.psi0 is not None else math.radians(args.psi0_deg)
    if args.turn == "given":
        headings = {"given": psi0}
    else:
        headings = dict(zip(("right", "left"), turn_branches(psi0), strict=True))
    return {turn: _solve(args, heading) for turn, heading in headings.items()}


def _units_record(units: str) -> dict[str, str]:
    """The unit of each quantity of an approach record (trajectory arrays by their names)."""
    length = LENGTH_UNIT[units] if units == "m" else "L (nondimensional)"
    return {"r": length, "x": length, "y": length, "psi": "rad", "kappa": f"1/{length}", "u": f"1/{length}^2",
            "bank": "rad (REP-103: right wing down positive)", "cost": f"1/{length}^3", "psi0": "rad",
            "psi0_deg": "deg", "net_turn_deg": "deg (positive: left)", "airspeed": "m/s", "max_bank_deg": "deg",
            "time_to_threshold_s": "s", "time_s": "s", "length_scale_m": "m",
            "residual_norm": "nondimensional (the solver's scaled problem)",
            "bc_error": "nondimensional (the solver's scaled problem)"}


def _approach_record(plan: Plan, units: str) -> dict[str, Any]:
    """JSON-ready summary of an approach plan, with its full trajectory in the command line's units."""
    result = plan.result
    trajectory = {name: getattr(plan, name).tolist() for name in ("r", "x", "y", "kappa", "u")}
    trajectory["psi"] = result.psi.tolist()
    if plan.bank is not None:
        trajectory["bank"] = plan.bank.tolist()
    return {
        "converged": result.converged,
        "status": result.status.name,
        "message": result.message,
        "units": _units_record(units),
        "length_scale_m": plan.scale if units == "m" else None,
        "cost": plan.cost,
        "residual_norm": result.residual_norm,
        "bc_error": result.bc_error.tolist(),
        "bc_error_max": float(np.max(np.abs(result.bc_error))),
        "linear_solves": result.linear_solves,
        "linear_solve_bound": result.linear_solve_bound,
        "time_s": plan.seconds,
        "psi0": result.psi0,
        "psi0_deg": math.degrees(result.psi0),
        "turn_direction": result.turn_direction,
        "net_turn_deg": plan.net_turn_deg,
        "airspeed": plan.airspeed,
        "max_bank_deg": plan.max_bank_deg,
        "time_to_threshold_s": plan.time_to_threshold,
        "trajectory": trajectory,
    }


def _json_safe(value: Any) -> Any:
    """``value`` with non-finite floats replaced by None (strict JSON has no NaN)."""
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_json_safe(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _number(value: float, spec: str) -> str:
    """``value`` formatted by ``spec``, without the sign of a value that shows as zero ("-0.0")."""
    text = format(value, spec)
    return text[1:] if text.startswith("-") and not text.strip("-0.e+") else text


def _table(columns: Sequence[tuple[str, np.ndarray, str]]) -> list[str]:
    """SUMMARY_ROWS evenly spaced rows of (header, values, format) columns, right-aligned.

    Each column is as wide as its widest entry and columns are separated by COLUMN_GAP, so two
    numbers never touch (``-3000.0`` after ``0.0`` stays two numbers).
    """
    count = len(columns[0][1])
    picks = np.unique(np.linspace(0, count - 1, SUMMARY_ROWS).round().astype(int))
    cells = [[header, *(_number(float(values[k]), spec) for k in picks)] for header, values, spec in columns]
    widths = [max(len(cell) for cell in column) for column in cells]
    rows = zip(*cells, strict=True)
    return ["  " + COLUMN_GAP.join(cell.rjust(width) for cell, width in zip(row, widths, strict=True)) for row in rows]


def _approach_table(plan: Plan, units: str) -> list[str]:
    """The printed trajectory rows: downrange, position, heading (deg), curvature and bank (deg)."""
    length, spec = LENGTH_UNIT[units], (".1f" if units == "m" else ".5f")
    columns = [(f"r [{length}]", plan.r, spec), (f"x [{length}]", plan.x, spec), (f"y [{length}]", plan.y, spec),
               ("psi [deg]", np.degrees(plan.result.psi), ".2f"), (f"kappa [1/{length}]", plan.kappa, ".4e")]
    if plan.bank is not None:
        columns.append(("bank [deg]", np.degrees(plan.bank), ".2f"))
    return _table(columns)


def _turn_text(plan: Plan) -> str:
    """'right turn, 135.0 deg net' from the heading branch (the path ends at heading 0)."""
    net = plan.net_turn_deg
    name = TURN_NAMES[plan.result.turn_direction]
    return "no net turn" if net == 0.0 else f"{name} turn, {abs(net):.1f} deg net"


def _print_approach(plans: dict[str, Plan], units: str) -> None:
    """Human-readable approach summary, one block per solved turn; a failed solve: status and reason only."""
    length = LENGTH_UNIT[units]
    for turn, plan in plans.items():
        result = plan.result
        counts = (f"  linear solves = {result.linear_solves} (at most {result.linear_solve_bound})   "
                  f"time = {1e3 * plan.seconds:.2f} ms")
        if not result.converged:
            print(f"approach plan ({turn}): {result.status.name}")
            print(f"  reason: {result.message}")
            print(f"{counts}   (no path to show: exit status {EXIT_NOT_CONVERGED})")
            continue
        print(f"approach plan ({turn}): {result.status.name} - {result.message}")
        unit_note = "" if units == "m" else " (L: the nondimensional unit of length)"
        print(f"  {_turn_text(plan)} (psi0 = {math.degrees(result.psi0):.2f} deg = {result.psi0:.6f} rad), "
              f"downrange {plan.r[-1]:g} {length}{unit_note}")
        if plan.airspeed is not None:
            print(f"  max bank = {plan.max_bank_deg:.1f} deg at {plan.airspeed:g} m/s   "
                  f"time to the threshold = {plan.time_to_threshold:.1f} s")
        elif units == "m":
            print("  (--airspeed M/S shows the bank angle and the time to the threshold)")
        scaled = f" (of the solver's problem scaled by L = {plan.scale:.6g} m)" if units == "m" else ""
        print(f"  cost J = {plan.cost:.6g} 1/{length}^3   residual = {result.residual_norm:.3e}   "
              f"max bc error = {np.max(np.abs(result.bc_error)):.3e}{scaled}")
        print(counts)
        print("\n".join(_approach_table(plan, units)))


def approach_figure(plans: dict[str, Plan], args: argparse.Namespace) -> Figure:
    """Plan plot in the command line's units: the path with the start heading and the threshold;
    the bank angle and roll rate over the downrange with --airspeed, else curvature and its rate."""
    metres = args.units == "m"
    length = "m" if metres else "nondimensional length"
    unit = LENGTH_UNIT[args.units]
    fig = Figure(figsize=(12.0, 5.8))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.2, 1.0))
    ax_path, ax_top, ax_bottom = fig.add_subplot(grid[:, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    first = next(iter(plans.values()))
    for turn, plan in plans.items():
        result = plan.result
        detail = f"J = {plan.cost:.3g} 1/{unit}³" if result.converged else result.message
        label = f"{turn}: ψ0 = {math.degrees(result.psi0):.1f}° ({_turn_text(plan)}), {result.status.name}, {detail}"
        (line,) = ax_path.plot(plan.x, plan.y, lw=2, label=label)
        if plan.airspeed is not None:
            ax_top.plot(plan.r, np.degrees(plan.bank), color=line.get_color())
            ax_bottom.plot(plan.r, np.degrees(plan.bank_rate), color=line.get_color())
        else:
            ax_top.plot(plan.r, plan.kappa, color=line.get_color())
            ax_bottom.plot(plan.r, plan.u, color=line.get_color())
    size = max(math.hypot(args.x0, args.y0), abs(args.rf))
    psi0 = first.result.psi0
    ax_path.annotate("", xy=(args.x0 + PLOT_MARK * size * math.cos(psi0), args.y0 + PLOT_MARK * size * math.sin(psi0)),
                     xytext=(args.x0, args.y0), arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.8},
                     zorder=5)
    ax_path.plot([args.x0], [args.y0], "o", color="tab:red", label="start, initial heading ψ0", zorder=5)
    ax_path.plot([0.0, PLOT_RUNWAY * size], [0.0, 0.0], "-", color="0.3", lw=4, solid_capstyle="butt")
    ax_path.plot([0.0], [0.0], "s", color="0.1", label="threshold (landing along +x)", zorder=5)
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel(f"x along the landing direction ({length})")
    ax_path.set_ylabel(f"y, left of the landing direction ({length})")
    ax_path.set_title(f"Approach plan, downrange rF = {args.rf:g} {unit}")
    ax_path.legend(loc="upper left", bbox_to_anchor=(0.0, -0.12), fontsize="small")
    if first.airspeed is not None:
        ax_top.set_ylabel("bank angle φ (deg, REP-103)")
        ax_bottom.set_ylabel("roll rate (deg/s)")
        ax_top.set_title(f"bank and roll rate at {first.airspeed:g} m/s (tan φ = −κ V² / g)")
    else:
        ax_top.set_ylabel(f"curvature κ (1/{unit})")
        ax_bottom.set_ylabel(f"curvature rate u (1/{unit}²)")
        ax_top.set_title("curvature and its rate" + ("" if metres else " (all nondimensional)"))
    ax_bottom.set_xlabel(f"downrange r ({length})")
    for ax in (ax_path, ax_top, ax_bottom):
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"Minimum curvature-rate approach by the homotopy method of {METHOD}", fontsize="medium")
    return fig


def _run_approach(args: argparse.Namespace) -> int:
    """The approach subcommand."""
    warm_up(args.nodes)
    plans = approach_plans(args)
    if args.json:
        records = {turn: _approach_record(plan, args.units) for turn, plan in plans.items()}
        print(json.dumps(_json_safe(records["given"] if args.turn == "given" else records), indent=2))
    else:
        _print_approach(plans, args.units)
    if args.plot:
        approach_figure(plans, args).savefig(args.plot, dpi=PLOT_DPI, bbox_inches="tight")
    return EXIT_CONVERGED if all(plan.result.converged for plan in plans.values()) else EXIT_NOT_CONVERGED


def _timed(solve: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, float]:
    """(result, wall seconds) of one call."""
    start = time.perf_counter()
    result = solve(*args, **kwargs)
    return result, time.perf_counter() - start


def _run_launch(args: argparse.Namespace) -> int:
    """The launch subcommand (nondimensional, as in the paper)."""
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
            f"time = {1e3 * seconds:.1f} ms   (all nondimensional; theta in rad)"
        )
        if len(result.t):
            print("\n".join(_table([(name, getattr(result, name), ".5f") for name in names])))
    if args.plot and len(result.t):
        plot_launch(result, args.plot)
    return EXIT_CONVERGED if result.converged else EXIT_NOT_CONVERGED


def _run_figures(args: argparse.Namespace) -> int:
    """The figures subcommand."""
    converged = write_all(args.out)
    for name, ok in converged.items():
        print(f"{args.out}/{name}" + ("" if ok else "  (a solve did not converge)"))
    return EXIT_CONVERGED if all(converged.values()) else EXIT_NOT_CONVERGED


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """The parsed command line (``--psi0 -pi/2`` accepted); SystemExit(2) for a usage error, as argparse."""
    args = _parser().parse_args(join_negative_values(argv))
    if hasattr(args, "check"):
        args.check(args)
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``homotopy-core`` console script; returns the exit status."""
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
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
