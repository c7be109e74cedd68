"""Figures of an envelope sweep: coverage maps, path margin, an --energy run's reserve trade-off, and a
replayed state's alpha paths (PNG).

Drawn on :class:`matplotlib.figure.Figure` objects (Agg canvas, no pyplot state), as the other
figures of the project. Runway frame; angles in degrees, lengths in km.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from .envelope import BoundResult, Branch, EnvelopeState, Label, SweepSpec
from .envelope_report import COVERAGE_BAR, METHOD, Columns

DPI = 120
AIRSPEED_BANDS = 2
RATIO_BANDS = 3
PER_CELL = 6.0
"""Feasible states wanted per map cell on average: sets the cell size."""
CELL_COUNTS = (4, 6, 8, 9, 10, 12, 15, 18, 20, 24)
"""Cells per 360 deg axis to choose from (whole-degree cells: 90 ... 15 deg)."""
COVERAGE_MAP = colormaps["RdYlGn"].with_extremes(bad="0.85")
ALPHA_MAP = colormaps["viridis"]
HIST_BINS = 40
LABEL_COLOURS = (("feasible", "tab:green"), ("marginal", "tab:orange"), ("infeasible", "0.5"))
OUTCOMES = (
    ("OK and verified", "tab:green"),
    ("not OK, feasible", "tab:red"),
    ("not OK, marginal", "tab:orange"),
    ("not OK, infeasible", "0.6"),
    ("false OK", "black"),
)


def write_figures(paths: dict[str, Path], spec: SweepSpec, records: Sequence[dict[str, Any]],
                  labels: Sequence[BoundResult], reserves: Sequence[dict[str, Any]] = ()) -> None:
    """The report's figures: ``paths['maps']`` and ``paths['margin']``; with ``paths['reserves']``, the trade-off
    of the ``reserves`` rows (:func:`homotopy_guidance.envelope_report.reserve_rows`)."""
    cols = Columns.of(records, labels)
    maps_figure(paths["maps"], spec, cols)
    margin_figure(paths["margin"], cols, "downrange" if spec.energy is None else "L")
    if "reserves" in paths:
        reserve_figure(paths["reserves"], reserves)


def _bands(low: float, high: float, n: int) -> list[tuple[float, float]]:
    """n equal bands of [low, high] (one if the range is a single value)."""
    if high <= low:
        return [(low, high)]
    edges = np.linspace(low, high, n + 1)
    return list(zip(edges[:-1], edges[1:], strict=True))


def _in_band(values: np.ndarray, band: tuple[float, float], last: bool) -> np.ndarray:
    lo, hi = band
    return (values >= lo) & ((values <= hi) if last else (values < hi))


def _cells(feasible_per_panel: float) -> int:
    """Cells per axis so that a cell holds about PER_CELL feasible states."""
    wanted = math.sqrt(max(feasible_per_panel, 1.0) / PER_CELL)
    return min(CELL_COUNTS, key=lambda c: abs(c - wanted))


def _panel(ax: Axes, cols: Columns, mask: np.ndarray, edges: np.ndarray, title: str) -> None:
    """One bearing x heading map: coverage of the feasible states in ``mask``, failures and false OKs marked."""
    feasible = mask & cols.where(Label.FEASIBLE)
    total, _, _ = np.histogram2d(cols.bearing[feasible], cols.heading[feasible], bins=(edges, edges))
    good, _, _ = np.histogram2d(cols.bearing[feasible & cols.ok], cols.heading[feasible & cols.ok],
                                bins=(edges, edges))
    with np.errstate(invalid="ignore", divide="ignore"):
        coverage = np.where(total > 0, good / total, np.nan)
    ax.pcolormesh(edges, edges, coverage.T, cmap=COVERAGE_MAP, vmin=0.0, vmax=1.0)
    failed = feasible & ~cols.ok
    ax.scatter(cols.bearing[failed], cols.heading[failed], marker="x", s=18, c="tab:red", linewidths=1.0)
    false_ok = mask & cols.false_ok
    ax.scatter(cols.bearing[false_ok], cols.heading[false_ok], marker="*", s=60, c="black")
    k, n = int(np.sum(feasible & cols.ok)), int(np.sum(feasible))
    ax.set_title(f"{title}\n{k}/{n} feasible covered" + (f" ({100.0 * k / n:.1f} %)" if n else ""), fontsize="small")
    ax.set_xlim(-180, 180)
    ax.set_ylim(-180, 180)
    ax.set_xticks(range(-180, 181, 90))
    ax.set_yticks(range(-180, 181, 90))
    ax.set_aspect("equal")


def maps_figure(path: Path | str, spec: SweepSpec, cols: Columns) -> None:
    """Bearing x heading coverage maps, one per airspeed band (rows) and downrange-ratio band (columns)."""
    speeds = _bands(*spec.range_of("airspeed"), AIRSPEED_BANDS)
    ratios = _bands(*spec.range_of("downrange_ratio"), RATIO_BANDS)
    cells = _cells(np.sum(cols.where(Label.FEASIBLE)) / (len(speeds) * len(ratios)))
    ratio = "downrange/distance" if spec.energy is None else "E0 (z - arrival)/distance"
    edges = np.linspace(-180.0, 180.0, cells + 1)
    fig = Figure(figsize=(4.0 * len(ratios) + 1.2, 4.0 * len(speeds) + 1.4), dpi=DPI, layout="constrained")
    axes = fig.subplots(len(speeds), len(ratios), squeeze=False, sharex=True, sharey=True)
    for i, sband in enumerate(speeds):
        for j, rband in enumerate(ratios):
            mask = _in_band(cols.airspeed, sband, i == len(speeds) - 1) & _in_band(cols.ratio, rband,
                                                                                     j == len(ratios) - 1)
            _panel(axes[i, j], cols, mask, edges,
                   f"airspeed {sband[0]:.0f}-{sband[1]:.0f} m/s, {ratio} {rband[0]:.2f}-{rband[1]:.2f}")
    for ax in axes[-1, :]:
        ax.set_xlabel("bearing from the threshold (deg)")
    for ax in axes[:, 0]:
        ax.set_ylabel("aircraft heading (deg)")
    bar = fig.colorbar(ScalarMappable(Normalize(0.0, 1.0), COVERAGE_MAP), ax=axes, shrink=0.8)
    bar.set_label("coverage of feasible states (OK and verified)")
    fig.suptitle(f"Where the homotopy guidance (method: {METHOD}) gives a verified plan\n"
                 "runway frame, angles counter-clockwise from the landing course (bearing 180 deg: approach side, "
                 "heading 0: landing direction)\n"
                 f"{int(np.sum(cols.where(Label.FEASIBLE)))} feasible of {cols.ids.size} states, "
                 f"{360 // cells} deg cells (grey: no feasible state); x: feasible, no verified OK plan; "
                 "*: false OK", fontsize="medium")
    fig.savefig(path)


def _outcome_masks(cols: Columns) -> list[np.ndarray]:
    not_ok = ~cols.ok & ~cols.false_ok
    return [cols.ok, not_ok & cols.where(Label.FEASIBLE), not_ok & cols.where(Label.MARGINAL),
            not_ok & cols.where(Label.INFEASIBLE), cols.false_ok]


def _bins(values: np.ndarray, anchor: float) -> np.ndarray:
    """About HIST_BINS equal bins over the finite values, one edge at ``anchor`` (D: no bin straddles it)."""
    finite = values[np.isfinite(values)]
    low, high = (float(finite.min()), float(finite.max())) if finite.size else (anchor - 1.0, anchor + 1.0)
    width = max(high - low, 1e-9) / HIST_BINS
    return anchor + width * np.arange(math.floor((low - anchor) / width), math.ceil((high - anchor) / width) + 1)


def _stacked(ax: Axes, values: np.ndarray, masks: list[np.ndarray], bins: np.ndarray) -> None:
    data = [values[m & np.isfinite(values)] for m in masks]
    ax.hist(data, bins=bins, stacked=True, color=[c for _, c in OUTCOMES],
            label=[f"{name} ({d.size})" for (name, _), d in zip(OUTCOMES, data, strict=True)])
    ax.grid(True, alpha=0.3)
    ax.set_ylabel("states")


def margin_figure(path: Path | str, cols: Columns, length: str = "downrange") -> None:
    """Histograms of the path margin ``length`` - D (km) and ``length`` / D, stacked by outcome (``length``: the
    downrange, or an --energy sweep's glide length available L)."""
    masks = _outcome_masks(cols)
    fig = Figure(figsize=(12.0, 4.6), dpi=DPI, layout="constrained")
    ax_m, ax_r = fig.subplots(1, 2)
    margin_km = cols.margin / 1e3
    _stacked(ax_m, margin_km, masks, _bins(margin_km, 0.0))
    ax_m.axvline(0.0, color="black", lw=1.0, ls="--")
    ax_m.set_xlabel(f"path margin: {length} - D (km); left of the dashed line: below D")
    _stacked(ax_r, cols.margin_ratio, masks, _bins(cols.margin_ratio, 1.0))
    ax_r.axvline(1.0, color="black", lw=1.0, ls="--")
    ax_r.set_xlabel(f"{length} / D")
    ax_r.legend(fontsize="small")
    fig.suptitle(f"Path margin of the homotopy guidance's plans (method: {METHOD}); D: the bound's shortest path",
                 fontsize="medium")
    fig.savefig(path)


def reserve_figure(path: Path | str, rows: Sequence[dict[str, Any]]) -> None:
    """The reserve trade-off of an --energy run: states by label and "short by" plans, and the coverage of the
    feasible states with its 95 % Wilson interval, against the reserve."""
    rows = sorted(rows, key=lambda r: r["reserve"])
    reserve = np.array([r["reserve"] for r in rows], dtype=float)
    fig = Figure(figsize=(12.0, 4.6), dpi=DPI, layout="constrained")
    ax_n, ax_c = fig.subplots(1, 2)
    for label, colour in LABEL_COLOURS:
        ax_n.plot(reserve, [r["labels"][label] for r in rows], marker="o", color=colour, label=f"{label} (bound)")
    ax_n.plot(reserve, [r["short_of_energy"]["total"] for r in rows], marker="s", ls="--", color="tab:red",
              label='INFEASIBLE "short by" (planner)')
    ax_n.set_ylabel("states")
    ax_n.legend(fontsize="small")
    cover = 100.0 * np.array([r["coverage"]["fraction"] for r in rows], dtype=float)
    low, high = (100.0 * np.array([r["coverage"]["wilson95"][k] for r in rows], dtype=float) for k in (0, 1))
    error = np.maximum([cover - low, high - cover], 0.0)  # the interval's rounding at 0 or 100 %
    ax_c.errorbar(reserve, cover, yerr=error, marker="o", capsize=4, color="tab:green",
                  label="coverage of feasible states (95 % Wilson)")
    ax_c.axhline(100.0 * COVERAGE_BAR, color="black", lw=1.0, ls="--", label=f"bar {COVERAGE_BAR:.1%}")
    ax_c.set_ylabel("coverage (%)")
    ax_c.legend(fontsize="small", loc="lower left")
    for ax in (ax_n, ax_c):
        ax.set_xlabel("reserve (m of height, glide.reserve)")
        ax.set_xticks(reserve)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"Reserve against coverage of the homotopy guidance in glide mode (method: {METHOD})\n"
                 f"the same {rows[0]['states'] if rows else 0} states at each reserve, labelled by the energy-aware "
                 "bound", fontsize="medium")
    fig.savefig(path)


def _branch_axes(ax: Axes, branch: Branch, state: EnvelopeState) -> None:
    history = branch.result.history
    scale, shift = branch.distance / 1e3, branch.final / 1e3  # the final point's frame -> the runway frame
    steps = history.shape[0] - 1 if history is not None else 0
    for k in range(steps + 1):
        ax.plot(history[k, 0] * scale - shift, history[k, 1] * scale, color=ALPHA_MAP(k / max(steps, 1)), lw=1.0)
    if branch.result.converged:
        ax.plot(branch.result.x * scale - shift, branch.result.y * scale, color="black", lw=1.6, label="solution")
    x0, y0, arrow = state.x / 1e3, state.y / 1e3, 0.08 * scale
    ax.annotate("", xy=(x0 + arrow * math.cos(state.heading), y0 + arrow * math.sin(state.heading)), xytext=(x0, y0),
                arrowprops={"arrowstyle": "->", "color": "tab:blue"})
    ax.plot([0.0, 0.1 * scale], [0.0, 0.0], color="0.3", lw=4.0, solid_capstyle="butt", label="runway")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x along the landing course (km)")
    ax.set_ylabel("y (km)")
    r = branch.result
    ax.set_title(f"{branch.name} turn, psi0 {math.degrees(branch.psi0):.1f} deg: {r.status.name}, "
                 f"|f| {r.residual_norm:.2g}", fontsize="small")


def alpha_path_figure(path: Path | str, state: EnvelopeState, branches: Sequence[Branch]) -> None:
    """The homotopy's path at every RK4 step (colour: alpha) of each turn branch of a replayed state."""
    fig = Figure(figsize=(6.0 * len(branches) + 1.0, 5.4), dpi=DPI, layout="constrained")
    axes = fig.subplots(1, len(branches), squeeze=False)[0]
    for ax, branch in zip(axes, branches, strict=True):
        _branch_axes(ax, branch, state)
    axes[0].legend(fontsize="small")
    bar = fig.colorbar(ScalarMappable(Normalize(0.0, 1.0), ALPHA_MAP), ax=list(axes), shrink=0.8)
    bar.set_label("homotopy parameter alpha")
    fig.suptitle(f"Homotopy alpha path of envelope state {state.id} (method: {METHOD})\n"
                 f"distance {state.distance:.0f} m, {'downrange' if state.energy is None else 'glide length L'} "
                 f"{state.downrange:.0f} m, airspeed "
                 f"{state.airspeed:.1f} m/s, bank0 {math.degrees(state.bank0):.1f} deg", fontsize="medium")
    fig.savefig(path)
