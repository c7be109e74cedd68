"""The figure of a flight (replay and sim reports): the track over the plans and the runway, the height
profile against the planned glides, the bank angles against time.

The flown track is the bold black line; the plan in force at the end (the last OK plan) is drawn
in blue, every superseded plan as a thin grey line under it; the legends sit outside the axes, so
that they never cover the runway. Times are flight time from the start, one clock for every axis.
In a wind, an arrow in the track's top left corner points where the air mass goes (blowing toward;
its length fixed, the speed written under it). The plans are the ground paths (what the aircraft is
to fly over the ground); the air path of the plan in force (where the air mass carries it: the path
flown relative to the air, starting where the aircraft was) is the dashed blue line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .config import GuidanceConfig
from .params import BY_FIELD
from .planner import Plan, StateSample

BankLine = tuple[str, np.ndarray, np.ndarray, dict[str, Any]]
"""(label, time [s], bank [rad], matplotlib line options) of one bank-angle series."""
SUPERSEDED = {"color": "0.55", "alpha": 0.35, "linewidth": 0.6}
IN_FORCE = {"color": "tab:blue", "alpha": 0.95, "linewidth": 1.8}
AIR_PATH = {"color": "tab:blue", "alpha": 0.8, "linewidth": 1.0, "linestyle": "--"}
FLOWN = {"color": "black", "linewidth": 1.8}
END_MARKER = {"marker": "X", "color": "red", "markersize": 9, "linestyle": "none"}


@dataclass
class Profile:
    """The height profile of a flight: flown heights against the distance flown, and the plans' glides."""

    distance: np.ndarray
    """Ground distance flown from the start (m), at each flown state."""
    height: np.ndarray
    """Height of the reference point (what the guidance is given) above the runway (m)."""
    lowest: np.ndarray
    """Height of the lowest point (gear) above the runway (m)."""
    plans: list[tuple[float, float, float]] = field(default_factory=list)
    """(distance flown, height above the runway, downrange) where each OK plan starts, in order."""
    glide_ratio: float | None = None
    """The guidance's glide ratio in glide mode (None: it plans level flight)."""
    end: tuple[str, float, float] | None = None
    """(label, distance, height) of the event that ended the flight short of the threshold."""

    @classmethod
    def of_states(cls, t: np.ndarray, x: np.ndarray, y: np.ndarray, height: np.ndarray, lowest: np.ndarray,
                  plans: Sequence[tuple[float, float, float]], cfg: GuidanceConfig,
                  end: tuple[str, float] | None = None) -> Profile:
        """From flown states (flight time, ENU x, y, heights) and the plans as (flight time, height, downrange)
        of their samples; ``end``: (label, flight time) of a touchdown or stall."""
        d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
        starts = [(float(np.interp(tp, t, d)), h, downrange) for tp, h, downrange in plans]
        mark = (end[0], float(np.interp(end[1], t, d)), float(np.interp(end[1], t, lowest))) if end else None
        glide = cfg.glide_ratio if cfg.downrange_mode == "glide" else None
        return cls(d, height, lowest, starts, glide, mark)


def draw_runway(ax: Any, cfg: GuidanceConfig, scale: float) -> None:
    """Threshold marker and an arrow along the landing course."""
    threshold = cfg.threshold
    end = threshold.to_enu(0.25 * scale, 0.0)
    ax.plot([threshold.x, end[0]], [threshold.y, end[1]], color="0.3", linewidth=5, solid_capstyle="butt",
            label="runway")
    left, right = threshold.to_enu(0.0, 0.04 * scale), threshold.to_enu(0.0, -0.04 * scale)
    ax.plot([left[0], right[0]], [left[1], right[1]], color="red", linewidth=2, label="threshold")
    ax.annotate("", xy=threshold.to_enu(0.2 * scale, 0.0), xytext=threshold.to_enu(-0.12 * scale, 0.0),
                arrowprops={"arrowstyle": "->", "color": "red", "linewidth": 1.5})


def plot_plans(ax: Any, plans: list[Plan], states: list[StateSample]) -> None:
    """The flown track over every OK plan: the plan in force at the end stands apart from the superseded ones."""
    shown = [p for p in plans if p.ok and len(p.x)]
    for i, p in enumerate(shown[:-1]):
        ax.plot(p.x, p.y, **SUPERSEDED, label="superseded plans" if i == 0 else None)
    if shown:
        last = shown[-1]
        ax.plot(last.x, last.y, **IN_FORCE, label="plan in force at the end")
        if any(last.wind) and len(last.air_x):
            ax.plot(last.air_x, last.air_y, **AIR_PATH, label="its air path (in the air mass)")
    if states:
        ax.plot([s.x for s in states], [s.y for s in states], **FLOWN, label="flown track")
        ax.plot(states[0].x, states[0].y, "o", color="black", markersize=5, label="start")


WindArrow = tuple[float, float, str]
"""(east m/s, north m/s, label) of the wind drawn on the track (blowing toward)."""
WIND_ARROW_AT = (0.09, 0.9)
"""Centre of the wind arrow in axes fractions of the track."""
WIND_ARROW_INCHES = 0.45


def draw_wind(ax: Any, wind: WindArrow) -> None:
    """The wind arrow (direction blown toward, a fixed length in inches: the track's aspect does not
    bend it) and its label under it."""
    east, north, label = wind
    speed = math.hypot(east, north)
    if speed > 0.0:
        ax.quiver(*WIND_ARROW_AT, east, north, transform=ax.transAxes, angles="uv", scale_units="inches",
                  scale=speed / WIND_ARROW_INCHES, pivot="middle", color="tab:purple", width=0.006, zorder=5)
    ax.text(WIND_ARROW_AT[0], WIND_ARROW_AT[1] - 0.08, label, transform=ax.transAxes, ha="center", va="top",
            fontsize=8, color="tab:purple")


FINAL = 800.0
"""Distance flown (m) before the end that the profile's inset magnifies."""


def _profile_lines(ax: Any, profile: Profile, labels: bool) -> None:
    for i, (d0, h0, downrange) in enumerate(profile.plans):
        last = i == len(profile.plans) - 1
        drop = downrange / profile.glide_ratio if profile.glide_ratio else 0.0
        label = "plan in force at the end" if last else "superseded plans" if i == 0 else None
        ax.plot([d0, d0 + downrange], [h0, h0 - drop], **(IN_FORCE if last else SUPERSEDED),
                label=label if labels else None)
    ax.plot(profile.distance, profile.height, **FLOWN, label="flown (reference point)" if labels else None)
    ax.plot(profile.distance, profile.lowest, color="tab:green", linewidth=0.9,
            label="flown (lowest point)" if labels else None)
    ax.axhline(0.0, color="0.3", linewidth=1.0)
    if profile.end is not None:
        ax.plot(profile.end[1], profile.end[2], **END_MARKER, label=profile.end[0] if labels else None)
    ax.grid(True, alpha=0.3)


def plot_profile(ax: Any, profile: Profile) -> None:
    """Flown heights against the distance flown, over each plan's glide (downrange / glide ratio; level
    plans in fixed mode); in glide mode an inset magnifies the last FINAL metres, where a shortfall of a few
    metres of height shows."""
    _profile_lines(ax, profile, labels=True)
    what = f"glide ratio {profile.glide_ratio:g}" if profile.glide_ratio else "level plans"
    ax.set(xlabel="distance flown [m]", ylabel="height above the runway [m]", title=f"height profile ({what})")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    end = float(profile.distance[-1])
    if profile.glide_ratio is None or end <= 2.0 * FINAL:
        return
    inset = ax.inset_axes([0.05, 0.05, 0.4, 0.42])
    _profile_lines(inset, profile, labels=False)
    top = float(np.interp(end - FINAL, profile.distance, profile.height))
    inset.set(xlim=(end - FINAL, end + 0.15 * FINAL), ylim=(-0.1 * top - 2.0, 1.1 * top + 2.0))
    inset.set_title(f"last {FINAL:.0f} m", fontsize=7)
    inset.tick_params(labelsize=6)


def flight_figure(path: str | Path, cfg: GuidanceConfig, states: list[StateSample], plans: list[Plan],
                  title: str, bank: list[BankLine], bank_title: str, *, profile: Profile | None = None,
                  end: tuple[str, float, float] | None = None, wind: WindArrow | None = None) -> None:
    """PNG of a flight: track and plans over the runway (ENU, left); the height profile (if given) and the
    bank angles against flight time (right). ``end``: (label, x, y) of a touchdown or stall on the track;
    ``wind``: the wind arrow on the track (:func:`draw_wind`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(15, 6.5 if profile else 5.5))
    grid = fig.add_gridspec(2 if profile else 1, 2, width_ratios=[1.15, 1])
    ax = fig.add_subplot(grid[:, 0])
    xs = [s.x for s in states] + [cfg.threshold.x]
    ys = [s.y for s in states] + [cfg.threshold.y]
    plot_plans(ax, plans, states)
    draw_runway(ax, cfg, max(max(xs) - min(xs), max(ys) - min(ys), 500.0))
    if end is not None:
        ax.plot(end[1], end[2], **END_MARKER, label=end[0])
    if wind is not None:
        draw_wind(ax, wind)
    ax.set(xlabel="east [m]", ylabel="north [m]", title=title)
    ax.set_aspect("equal", adjustable="datalim")  # the axes fill their place (a straight track too)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4, fontsize=8)
    if profile is not None:
        plot_profile(fig.add_subplot(grid[0, 1]), profile)
    bx = fig.add_subplot(grid[-1, 1])
    for label, t, phi, style in bank:
        bx.plot(t, np.degrees(phi), label=label, **style)
    limit = math.degrees(cfg.max_bank)
    bx.axhline(limit, color="red", linestyle="--", linewidth=0.8, label=BY_FIELD["max_bank"].name)
    bx.axhline(-limit, color="red", linestyle="--", linewidth=0.8)
    bx.set(xlabel="flight time [s]", ylabel="bank [deg] (right wing down +)", title=bank_title)
    bx.grid(True, alpha=0.3)
    bx.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
