"""The figures of Seiya Ueno, "Numerical Methods for Trajectory Optimization of Aircraft" (Fig. 1-3,
5-7; "Ueno, Fig. N" in their titles) and the CLI's plots, as PNG files.

Figures are drawn on :class:`matplotlib.figure.Figure` objects (Agg canvas, no screen
and no pyplot state). Every quantity is nondimensional, as in the paper: lengths in units
of the approach problem's reference length, the launch problem in units of unit thrust
acceleration and unit final time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import scipy.integrate
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from .approach.homotopy import solve_approach, straight_line_guess
from .approach.layout import X, Y, split
from .approach.problem import ApproachProblem
from .direct.launch import ALTITUDE, LaunchResult, linear_tangent_optimum, solve_launch
from .result import ApproachResult

DPI = 130
PAPER_START = (-1.0, -0.5, 3.0 * math.pi / 4.0)
"""(x0, y0, psi0) of the paper's Fig. 1-3."""
FIG2_DOWNRANGES = (1.5, 2.0, 2.5, 3.0)
FIG3_HEADINGS = ((3.0 * math.pi / 4.0, "3π/4"), (-5.0 * math.pi / 4.0, "−5π/4"))
FIG7_STEP1_TARGETS = (0.6, 0.7, 0.8, 0.9)
HEADING_ARROW = 0.35
"""Length of the initial-heading arrow, nondimensional."""
RUNWAY_LENGTH = 0.4
"""Length of the runway drawn beyond the threshold, nondimensional."""
LENGTH_LABEL = "{} (nondimensional length)"
OUTSIDE_RIGHT = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "fontsize": "small"}
"""Legend placement beside the axes, clear of the paths."""
ALPHA_MAP = colormaps["viridis"]
TURN_NAMES = {1: "left", -1: "right", 0: "no"}
"""Names of :attr:`ApproachResult.turn_direction`."""


def figure_format_error(path: str | Path) -> str:
    """Why matplotlib cannot write a figure to ``path`` by its extension ('' if it can; none: PNG)."""
    from matplotlib.backend_bases import FigureCanvasBase

    supported = FigureCanvasBase.get_supported_filetypes()
    extension = Path(path).suffix.lower().lstrip(".")
    if extension and extension not in supported:
        return f"unsupported figure format {extension!r} in {str(path)!r} (supported: {', '.join(sorted(supported))})"
    return ""


def _axes_path(ax: Axes, title: str) -> None:
    """Equal-aspect axes of a horizontal path, with labels and grid."""
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(LENGTH_LABEL.format("x (east)"))
    ax.set_ylabel(LENGTH_LABEL.format("y (north)"))
    ax.set_title(title)
    ax.grid(True, alpha=0.3)


def _grid_and_legend(axes: Sequence[Axes], loc: str) -> None:
    """The light grid and a small legend at ``loc`` on each of ``axes`` (the figures with side-by-side panels)."""
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc=loc, fontsize="small")


def _draw_start_and_threshold(ax: Axes, x0: float, y0: float, psi0: float) -> None:
    """Initial position with its heading arrow, threshold at the origin with the runway (+x)."""
    ax.annotate(
        "",
        xy=(x0 + HEADING_ARROW * math.cos(psi0), y0 + HEADING_ARROW * math.sin(psi0)),
        xytext=(x0, y0),
        arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.8},
        zorder=5,
    )
    ax.plot([x0], [y0], "o", color="tab:red", label="start, initial heading ψ0", zorder=5)
    ax.plot([0.0, RUNWAY_LENGTH], [0.0, 0.0], "-", color="0.3", lw=4, solid_capstyle="butt")
    ax.plot([0.0], [0.0], "s", color="0.1", label="threshold (runway along +x)", zorder=5)


def _alpha_colorbar(fig: Figure, ax: Axes, alpha_max: float = 1.0) -> None:
    """Colorbar of the homotopy parameter."""
    mappable = ScalarMappable(Normalize(0.0, alpha_max), ALPHA_MAP)
    fig.colorbar(mappable, ax=ax, label="homotopy parameter α", shrink=0.85)


def figure_1(path: Path) -> ApproachResult:
    """The paper's Fig. 1: the path over alpha from the straight line (alpha = 0) to the optimum."""
    x0, y0, psi0 = PAPER_START
    result = solve_approach(x0, y0, psi0, 2.0, record=True)
    fig = Figure(figsize=(7.5, 6.0))
    ax = fig.add_subplot()
    alphas = np.linspace(0.0, 1.0, len(result.history))
    for alpha, (x, y) in zip(alphas[1:-1], result.history[1:-1], strict=True):
        ax.plot(x, y, color=ALPHA_MAP(alpha), lw=0.9)
    ax.plot(*result.history[0], "k--", lw=1.5, label="α = 0: initial guess (straight line)")
    ax.plot(*result.history[-1], color="tab:orange", lw=2.5, label=f"α = 1: optimum, J = {result.cost:.3f}")
    _draw_start_and_threshold(ax, x0, y0, psi0)
    _axes_path(ax, "Ueno, Fig. 1: path over the homotopy, (x0, y0) = (−1, −0.5), ψ0 = 3π/4, rF = 2")
    _alpha_colorbar(fig, ax)
    ax.legend(loc="lower left", fontsize="small")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    return result


def figure_2(path: Path) -> list[ApproachResult]:
    """The paper's Fig. 2: optima for several downranges rF from the same straight-line guess."""
    x0, y0, psi0 = PAPER_START
    results = [solve_approach(x0, y0, psi0, rf) for rf in FIG2_DOWNRANGES]
    guess_x, guess_y = _guess_path(ApproachProblem(x0, y0, psi0, FIG2_DOWNRANGES[0]))
    fig = Figure(figsize=(7.5, 6.0))
    ax = fig.add_subplot()
    ax.plot(guess_x, guess_y, "k--", lw=1.5, label="initial guess (all rF)")
    for rf, result in zip(FIG2_DOWNRANGES, results, strict=True):
        ax.plot(result.x, result.y, lw=2, label=f"optimum, rF = {rf:g}, J = {result.cost:.2f}")
    _draw_start_and_threshold(ax, x0, y0, psi0)
    _axes_path(ax, "Ueno, Fig. 2: optimal paths for several downranges rF\n(dashed: initial guess, solid: optima)")
    ax.legend(**OUTSIDE_RIGHT)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    return results


def _guess_path(problem: ApproachProblem) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of the straight-line initial guess, each shape (nodes + 1,)."""
    nodes, _ = split(straight_line_guess(problem), problem.nodes)
    return nodes[:, X], nodes[:, Y]


def figure_3(path: Path) -> list[ApproachResult]:
    """The paper's Fig. 3: the same initial heading taken as 3 pi/4 (right turn) and -5 pi/4 (left turn)."""
    x0, y0, _ = PAPER_START
    results = [solve_approach(x0, y0, psi0, 3.0) for psi0, _ in FIG3_HEADINGS]
    guess_x, guess_y = _guess_path(ApproachProblem(x0, y0, FIG3_HEADINGS[0][0], 3.0))
    fig = Figure(figsize=(7.5, 6.0))
    ax = fig.add_subplot()
    ax.plot(guess_x, guess_y, "k--", lw=1.5, label="initial guess (both)")
    for (_, name), result in zip(FIG3_HEADINGS, results, strict=True):
        turn = TURN_NAMES[result.turn_direction]
        ax.plot(result.x, result.y, lw=2, label=f"ψ0 = {name} ({turn} turn), J = {result.cost:.2f}")
    _draw_start_and_threshold(ax, x0, y0, FIG3_HEADINGS[0][0])
    _axes_path(ax, "Ueno, Fig. 3: minimum curvature-rate paths\nψ0 = 3π/4 vs −5π/4 (the same heading), rF = 3")
    ax.legend(**OUTSIDE_RIGHT)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    return results


def _linear_tangent_trajectory(samples: int = 401) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) over t of the analytic optimum tan(theta) = c (1 - t), each shape (samples,)."""
    c, _ = linear_tangent_optimum(ALTITUDE)
    t = np.linspace(0.0, 1.0, samples)
    theta = np.arctan(c * (1.0 - t))
    vx = scipy.integrate.cumulative_trapezoid(np.cos(theta), t, initial=0.0)
    vy = scipy.integrate.cumulative_trapezoid(np.sin(theta), t, initial=0.0)
    return (
        scipy.integrate.cumulative_trapezoid(vx, t, initial=0.0),
        scipy.integrate.cumulative_trapezoid(vy, t, initial=0.0),
    )


def _axes_launch(ax: Axes, title: str) -> None:
    """Equal-aspect axes of a launch trajectory."""
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("horizontal distance x (nondimensional)")
    ax.set_ylabel("altitude y (nondimensional)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)


def _launch_family(ax: Axes, history: np.ndarray, alphas: np.ndarray, every: int) -> None:
    """Thin trajectories y(x) of ``history`` (shape (k, 5, N + 1)) coloured by alpha."""
    for alpha, nodes in zip(alphas[every:-1:every], history[every:-1:every], strict=True):
        ax.plot(nodes[0], nodes[1], color=ALPHA_MAP(alpha / alphas.max()), lw=0.9)


def figure_5(path: Path, result: LaunchResult) -> None:
    """The paper's Fig. 5: STEP-1 trajectories over alpha (J1 = 0.8) from the crude guess."""
    history = result.step1_history
    alphas = np.linspace(0.0, 1.0, len(history))
    fig = Figure(figsize=(7.5, 5.0))
    ax = fig.add_subplot()
    _launch_family(ax, history, alphas, every=5)
    ax.plot(history[0, 0], history[0, 1], "k--", lw=1.5, label="α = 0: initial guess")
    ax.plot(history[-1, 0], history[-1, 1], color="tab:orange", lw=2.5, label="α = 1: vx(1) = 0.8 on the constraints")
    _axes_launch(ax, "Ueno, Fig. 5: launch, STEP-1 trajectories over α (J1 = 0.8)")
    _alpha_colorbar(fig, ax)
    ax.legend(loc="upper left", fontsize="small")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")


def figure_6(path: Path, result: LaunchResult) -> None:
    """The paper's Fig. 6: STEP-2 trajectories over alpha (J1 = 1.0) up to the extrapolated fold."""
    history, alphas = result.step2_history, result.step2_alpha
    fig = Figure(figsize=(7.5, 5.0))
    ax = fig.add_subplot()
    picks = np.searchsorted(alphas, np.arange(0.1, result.alpha, 0.1))
    for k in picks:
        ax.plot(history[k, 0], history[k, 1], color=ALPHA_MAP(alphas[k] / result.alpha), lw=0.9)
    ax.plot(history[0, 0], history[0, 1], "k--", lw=1.5, label="α = 0: STEP-1 result, vx(1) = 0.8")
    ax.plot(
        result.x,
        result.y,
        color="tab:orange",
        lw=2.5,
        label=f"α* = {result.alpha:.3f} (extrapolated): optimum, vx(1) = {result.cost:.4f}",
    )
    _, j_star = linear_tangent_optimum(ALTITUDE)
    ax.plot(
        *_linear_tangent_trajectory(), ":", color="tab:red", lw=2, label=f"linear tangent law, vx(1) = {j_star:.4f}"
    )
    _axes_launch(ax, "Ueno, Fig. 6: launch, STEP-2 trajectories over α (J1 = 1.0)")
    _alpha_colorbar(fig, ax, result.alpha)
    ax.legend(loc="upper left", fontsize="small")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")


def figure_7(path: Path, nodes: int = 50) -> list[LaunchResult]:
    """The paper's Fig. 7: log det(A A^T) over STEP-2 for several STEP-1 targets J1."""
    results = [solve_launch(nodes=nodes, j1_step1=j1, record=True) for j1 in FIG7_STEP1_TARGETS]
    fig = Figure(figsize=(11.0, 4.5))
    ax_alpha, ax_cost = fig.subplots(1, 2, sharey=True)
    for j1, result in zip(FIG7_STEP1_TARGETS, results, strict=True):
        alpha, log_det, _ = result.determinant_history.T
        (line,) = ax_alpha.plot(
            alpha, log_det / math.log(10.0), lw=1.8, label=f"STEP-1 J1 = {j1:g}: α* = {result.alpha:.3f}"
        )
        ax_alpha.axvline(result.alpha, color=line.get_color(), ls=":", lw=1)
        ax_cost.plot(
            j1 + (1.0 - j1) * alpha,
            log_det / math.log(10.0),
            lw=1.8,
            color=line.get_color(),
            label=f"J1 = {j1:g}: J* = {result.cost:.4f}",
        )
    ax_alpha.set_xlabel("homotopy parameter α of STEP-2")
    ax_alpha.set_ylabel("log10 det(A Aᵀ)")
    ax_alpha.set_title("against α (dotted: extrapolated singular α*)")
    ax_cost.set_xlabel("vx(1) on the STEP-2 path (nondimensional)")
    ax_cost.set_title("against the cost: one path for every J1")
    _grid_and_legend((ax_alpha, ax_cost), "lower left")
    fig.suptitle("Ueno, Fig. 7: determinant of the matrix inverted in Eq. 30 (STEP-2, J1 = 1.0)")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    return results


def plot_approach(results: ApproachResult | Sequence[ApproachResult], path: Path | str) -> None:
    """Plan plot: path with start heading and threshold; curvature and its rate over r."""
    results = [results] if isinstance(results, ApproachResult) else list(results)
    fig = Figure(figsize=(12.0, 5.5))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.2, 1.0))
    ax_path, ax_kappa, ax_u = fig.add_subplot(grid[:, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    for result in results:
        turn = TURN_NAMES[result.turn_direction]
        label = f"ψ0 = {result.psi0:.3f} rad ({turn} turn): {result.status.name}, J = {result.cost:.3f}"
        (line,) = ax_path.plot(result.x, result.y, lw=2, label=label)
        ax_kappa.plot(result.r, result.kappa, color=line.get_color())
        ax_u.plot(result.r, result.u, color=line.get_color())
    first = results[0]
    _draw_start_and_threshold(ax_path, float(first.x[0]), float(first.y[0]), first.psi0)
    _axes_path(ax_path, f"Approach plan, rF = {first.rf:g}")
    ax_path.legend(loc="upper left", bbox_to_anchor=(0.0, -0.12), fontsize="small")
    ax_kappa.set_ylabel("curvature κ (1 / length)")
    ax_u.set_ylabel("curvature rate u (1 / length²)")
    ax_u.set_xlabel(LENGTH_LABEL.format("downrange r"))
    for ax in (ax_kappa, ax_u):
        ax.grid(True, alpha=0.3)
    ax_kappa.set_title("curvature and its rate (all nondimensional)")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")


def plot_launch(result: LaunchResult, path: Path | str) -> None:
    """Launch plot: optimal trajectory and thrust angle against the linear tangent law."""
    c, j_star = linear_tangent_optimum(ALTITUDE)
    fig = Figure(figsize=(12.0, 4.5))
    ax_path, ax_theta = fig.subplots(1, 2)
    ax_path.plot(result.x, result.y, color="tab:orange", lw=2.5, label=f"direct homotopy, vx(1) = {result.cost:.4f}")
    ax_path.plot(
        *_linear_tangent_trajectory(), ":", color="tab:red", lw=2, label=f"linear tangent law, vx(1) = {j_star:.4f}"
    )
    _axes_launch(ax_path, f"Launch: optimum at α* = {result.alpha:.4f} ({result.status.name})")
    ax_theta.plot(result.t, np.degrees(result.theta), "o", ms=3, color="tab:orange", label="direct homotopy (nodes)")
    ax_theta.plot(
        result.t,
        np.degrees(np.arctan(c * (1.0 - result.t))),
        ":",
        color="tab:red",
        lw=2,
        label=f"tan θ = {c:.4f} (1 − t)",
    )
    ax_theta.set_xlabel("time t (nondimensional)")
    ax_theta.set_ylabel("thrust angle θ (deg)")
    ax_theta.set_title("thrust angle")
    _grid_and_legend((ax_path, ax_theta), "best")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")


def write_all(out_dir: Path | str) -> dict[str, bool]:
    """Write every figure of the paper into ``out_dir``; returns ``{file name: all solves converged}``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    launch = solve_launch(record=True)
    written = {
        "fig1_homotopy_paths.png": [figure_1(out / "fig1_homotopy_paths.png")],
        "fig2_downranges.png": figure_2(out / "fig2_downranges.png"),
        "fig3_turn_directions.png": figure_3(out / "fig3_turn_directions.png"),
        "fig7_determinant.png": figure_7(out / "fig7_determinant.png"),
    }
    figure_5(out / "fig5_launch_step1.png", launch)
    figure_6(out / "fig6_launch_step2.png", launch)
    written["fig5_launch_step1.png"] = written["fig6_launch_step2.png"] = [launch]
    return {name: all(result.converged for result in results) for name, results in written.items()}
