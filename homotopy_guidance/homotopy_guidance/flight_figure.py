"""The figure of a flight (replay and sim reports): track and plans over the runway, bank angles vs time."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .config import GuidanceConfig
from .params import BY_FIELD
from .planner import Plan, StateSample

BankLine = tuple[str, np.ndarray, np.ndarray, dict[str, Any]]
"""(label, time [s], bank [rad], matplotlib line options) of one bank-angle series."""


def draw_runway(ax: Any, cfg: GuidanceConfig, scale: float) -> None:  # noqa: ANN401 -- matplotlib Axes
    """Threshold marker and an arrow along the landing course."""
    threshold = cfg.threshold
    end = threshold.to_enu(0.25 * scale, 0.0)
    ax.plot([threshold.x, end[0]], [threshold.y, end[1]], color="0.3", linewidth=5, solid_capstyle="butt",
            label="runway")
    left, right = threshold.to_enu(0.0, 0.04 * scale), threshold.to_enu(0.0, -0.04 * scale)
    ax.plot([left[0], right[0]], [left[1], right[1]], color="red", linewidth=2, label="threshold")
    ax.annotate("", xy=threshold.to_enu(0.2 * scale, 0.0), xytext=threshold.to_enu(-0.12 * scale, 0.0),
                arrowprops={"arrowstyle": "->", "color": "red", "linewidth": 1.5})


def plot_plans(ax: Any, plans: list[Plan], states: list[StateSample]) -> None:  # noqa: ANN401
    """The aircraft track and every plan in force (the latest bold)."""
    shown = [p for p in plans if p.ok and len(p.x)]
    for i, p in enumerate(shown):
        last = i == len(shown) - 1
        ax.plot(p.x, p.y, color="tab:blue", alpha=0.9 if last else 0.25, linewidth=1.6 if last else 0.8,
                label="plan (latest)" if last else ("plans" if i == 0 else None))
    if states:
        ax.plot([s.x for s in states], [s.y for s in states], color="black", linewidth=1.2, label="track")
        ax.plot(states[0].x, states[0].y, "o", color="black", markersize=4)


def flight_figure(path: str | Path, cfg: GuidanceConfig, states: list[StateSample], plans: list[Plan],
                  title: str, bank: list[BankLine], bank_title: str) -> None:
    """PNG of a flight: track and plans over the runway (ENU, left), bank angles vs time (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1.2, 1]})
    xs = [s.x for s in states] + [cfg.threshold.x]
    ys = [s.y for s in states] + [cfg.threshold.y]
    plot_plans(ax, plans, states)
    draw_runway(ax, cfg, max(max(xs) - min(xs), max(ys) - min(ys), 500.0))
    ax.set(xlabel="east [m]", ylabel="north [m]", title=title, aspect="equal")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    for label, t, phi, style in bank:
        bx.plot(t, np.degrees(phi), label=label, **style)
    limit = math.degrees(cfg.max_bank)
    bx.axhline(limit, color="red", linestyle="--", linewidth=0.8, label=BY_FIELD["max_bank"].name)
    bx.axhline(-limit, color="red", linestyle="--", linewidth=0.8)
    bx.set(xlabel="time [s]", ylabel="bank [deg] (right wing down +)", title=bank_title)
    bx.grid(True, alpha=0.3)
    bx.legend(loc="best", fontsize=8)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
