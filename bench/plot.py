"""The benchmark's figure: time per seed case and solver, and time against N."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from harness import by_solver, pooled
from report import Report
from scaling import slope
from solvers import SOLVERS
from targets import TARGET_MEDIAN

if TYPE_CHECKING:
    from matplotlib.axes import Axes

COLOURS = {"homotopy": "tab:blue", "ipopt": "tab:orange", "solve_bvp": "tab:green"}


def plot(report: Report, path: Path) -> None:
    """Left: median (bar) and p99 (tick) per seed case and the envelope; right: time vs N, log-log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(13, 5))
    _cases_panel(ax0, report)
    _scaling_panel(ax1, report)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _cases_panel(ax: Axes, report: Report) -> None:
    """Median (bar) and p99 (tick) of each solver per seed case and over the envelope pooled, and the target."""
    groups = [r.case.name for r in by_solver(report.seed, "homotopy")] + ["envelope (pooled)"]
    width = 0.27
    for i, solver in enumerate(SOLVERS):
        timings = [r.timing for r in by_solver(report.seed, solver)] + [pooled(by_solver(report.envelope, solver))]
        xs = np.arange(len(groups)) + (i - 1) * width
        med = [1e3 * t.median for t in timings]
        p99 = [1e3 * t.p99 for t in timings]
        ax.bar(xs, med, width, color=COLOURS[solver], label=f"{solver} median")
        ax.scatter(xs, p99, marker="_", s=200, color="k", zorder=3, label="p99" if i == 0 else None)
    ax.axhline(1e3 * TARGET_MEDIAN, color="r", ls="--", lw=1, label=f"{1e3 * TARGET_MEDIAN:g} ms target")
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(groups)), groups, rotation=25, ha="right")
    ax.set_ylabel("wall time per solve [ms]")
    ax.set_title("N = 100 (solve_bvp adaptive), same process")
    ax.legend(fontsize=8)


def _scaling_panel(ax: Axes, report: Report) -> None:
    """Wall and CPU medians of homotopy and IPOPT against N on Fig. 1, log-log, with a line linear in N."""
    import matplotlib.ticker

    nodes = np.array([r.nodes for r in report.scaling])
    for attr, label in (("homotopy", "homotopy"), ("ipopt", "CasADi + IPOPT")):
        colour = COLOURS[attr]
        t = np.array([1e3 * getattr(r, attr).median for r in report.scaling])
        ax.loglog(nodes, t, "o-", color=colour, label=f"{label} wall (slope {slope(report.scaling, attr):.2f})")
        c = np.array([1e3 * getattr(r, attr).cpu_median for r in report.scaling])
        ax.loglog(
            nodes,
            c,
            "s--",
            color=colour,
            alpha=0.6,
            label=f"{label} CPU (slope {slope(report.scaling, attr, cpu=True):.2f})",
        )
    ax.loglog(nodes, 1e3 * report.scaling[0].homotopy.median * nodes / nodes[0], "k:", label="linear in N")
    ax.set_xlabel("intervals N")
    ax.set_ylabel("median time per solve [ms] (wall: solid, CPU: dashed)")
    ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xticks(nodes)
    ax.set_title("Scaling on Fig. 1")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
