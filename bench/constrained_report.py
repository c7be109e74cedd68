"""The constrained-planning section of docs/benchmarks.md, its figure and its JSON, from a :class:`ConstrainedRun`."""

from __future__ import annotations

import collections
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from constrained import STARTS, ConstrainedRun, PlanRow
from targets import (
    TARGET_COVERAGE,
    TARGET_GLIDE_P99,
    TARGET_HOMOTOPY_SHARE,
    TARGET_PLAN_MAX,
    TARGET_PLAN_P99,
)

from homotopy_guidance.envelope import Label
from homotopy_guidance.envelope_report import wilson
from homotopy_guidance.planner import Status

PAPER = 'Seiya Ueno, "Numerical Methods for Trajectory Optimization of Aircraft"'


def _stats(seconds: list[float]) -> tuple[float, float, float]:
    """(median, p99, max) in ms (NaN when empty)."""
    if not seconds:
        return math.nan, math.nan, math.nan
    ms = 1e3 * np.asarray(seconds)
    return float(np.median(ms)), float(np.percentile(ms, 99)), float(ms.max())


def _source(row: PlanRow) -> str:
    return "geometric fallback" if row.plan.source == "geometric" else f"homotopy ({row.plan.stage})"


def summary(run: ConstrainedRun) -> dict:
    """The numbers of the section (also the JSON)."""
    feasible = run.labelled(Label.FEASIBLE)
    covered = sum(bool(r.verified) for r in feasible)
    ok = [r for r in run.rows if r.plan.ok]
    below = run.labelled(Label.INFEASIBLE)
    exact = sum(r.plan.status is Status.INFEASIBLE and "D = " in r.plan.message for r in below)
    solved = run.solved
    ipopt_single = [s for c in run.comparisons for s in c.seconds.values()]
    gaps = [c.gap for c in run.comparisons if math.isfinite(c.gap)]
    return {
        "states": len(run.rows), "seed": run.spec.seed, "bound": run.bound,
        "feasible": len(feasible), "covered": covered, "coverage": covered / len(feasible) if feasible else math.nan,
        "coverage_wilson": wilson(covered, len(feasible)),
        "false_ok": sum(r.verified is False for r in ok),
        "below_d": len(below), "below_d_exact": exact,
        "ok": len(ok), "sources": dict(collections.Counter(_source(r) for r in ok).most_common()),
        "homotopy_share": sum(r.plan.source != "geometric" for r in ok) / len(ok) if ok else math.nan,
        "solves_max": max((r.plan.linear_solves for r in run.rows), default=0),
        "over_bound": sum(r.plan.linear_solves > r.plan.linear_solve_bound for r in run.rows),
        "plan_ms": _stats([r.seconds for r in solved]),
        "plan_active_ms": _stats([r.seconds for r in solved if r.active]),
        "infeasible_ms": _stats([r.seconds for r in run.rows if r.plan.status is Status.INFEASIBLE]),
        "ipopt_ms": _stats(ipopt_single),
        "ipopt_best_of_starts_ms": _stats([sum(c.seconds.values()) for c in run.comparisons]),
        "compared": len(run.comparisons), "compared_active": sum(c.row.active for c in run.comparisons),
        "ipopt_unsolved": sum(not c.costs for c in run.comparisons),
        "gap_median": float(np.median(gaps)) if gaps else math.nan,
        "gap_p90": float(np.percentile(gaps, 90)) if gaps else math.nan,
        "gap_worst": max(gaps, default=math.nan),
        "gap_active_median": _median([c.gap for c in run.comparisons if c.row.active and math.isfinite(c.gap)]),
        "gap_inactive_median": _median([c.gap for c in run.comparisons if not c.row.active and math.isfinite(c.gap)]),
        "best_start": dict(collections.Counter(min(c.costs, key=c.costs.get) for c in run.comparisons
                                               if c.costs).most_common()),
        **_glide_summary(run),
    }


def _glide_summary(run: ConstrainedRun) -> dict:
    """The glide-mode part's numbers (issue 17)."""
    plans = [g.plan for g in run.glide]
    return {
        "glide_states": len(run.glide), "glide_bound": run.glide_bound,
        "glide_statuses": dict(collections.Counter(p.status.name for p in plans).most_common()),
        "glide_solves_median": float(np.median([p.linear_solves for p in plans])) if plans else math.nan,
        "glide_solves_max": max((p.linear_solves for p in plans), default=0),
        "glide_over_bound": sum(p.linear_solves > p.linear_solve_bound for p in plans),
        "glide_ms": _stats([g.seconds for g in run.glide]),
    }


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else math.nan


def bars(s: dict) -> list[tuple[str, str, bool]]:
    """(bar, measured, met) of the issue's bars this run measures."""
    p50, p99, worst = s["plan_ms"]
    i50, i99, imax = s["ipopt_ms"]
    lo, hi = s["coverage_wilson"]
    return [
        (f"feasible states with a verified OK plan >= {TARGET_COVERAGE:.1%}",
         f"{s['covered']} / {s['feasible']} = {s['coverage']:.2%} (95 % Wilson {lo:.2%} - {hi:.2%})",
         s["coverage"] >= TARGET_COVERAGE),
        ("false OK = 0", str(s["false_ok"]), s["false_ok"] == 0),
        ("every state below D INFEASIBLE with D in the message", f"{s['below_d_exact']} / {s['below_d']}",
         s["below_d_exact"] == s["below_d"]),
        (f"homotopy optimum >= {TARGET_HOMOTOPY_SHARE:.0%} of OK plans", f"{s['homotopy_share']:.2%}",
         s["homotopy_share"] >= TARGET_HOMOTOPY_SHARE),
        ("linear solves of a plan within its bound", f"max {s['solves_max']} of {s['bound']}; over: {s['over_bound']}",
         s["over_bound"] == 0),
        (f"plan time p99 <= {1e3 * TARGET_PLAN_P99:g} ms", f"{p99:.2f} ms (IPOPT one start: {i99:.1f} ms, "
         f"{i99 / p99:.1f}x)", p99 <= 1e3 * TARGET_PLAN_P99),
        (f"plan time max <= {1e3 * TARGET_PLAN_MAX:g} ms", f"{worst:.2f} ms (IPOPT one start: {imax:.1f} ms, "
         f"{imax / worst:.1f}x)", worst <= 1e3 * TARGET_PLAN_MAX),
        ("gliding: linear solves of a plan within its bound",
         f"max {s['glide_solves_max']} of {s['glide_bound']}; over: {s['glide_over_bound']}",
         s["glide_over_bound"] == 0),
        (f"gliding: plan time p99 <= {1e3 * TARGET_GLIDE_P99:g} ms (issue 17)",
         f"{s['glide_ms'][1]:.2f} ms (median {s['glide_ms'][0]:.2f} ms, max {s['glide_ms'][2]:.2f} ms)",
         s["glide_ms"][1] <= 1e3 * TARGET_GLIDE_P99),
    ]


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def _ms_row(name: str, stats: tuple[float, float, float]) -> list[str]:
    return [name, *(f"{v:.3g}" for v in stats)]


def section(run: ConstrainedRun, png_name: str) -> str:
    """The markdown section."""
    s = summary(run)
    bar_rows = [[bar, measured, "yes" if met else "**no**"] for bar, measured, met in bars(s)]
    time_rows = [_ms_row("plan, every state that solved", s["plan_ms"]),
                 _ms_row("plan with a limit active", s["plan_active_ms"]),
                 _ms_row("INFEASIBLE below D (no solve)", s["infeasible_ms"]),
                 _ms_row("plan gliding (the energy balance included), every state", s["glide_ms"]),
                 _ms_row("IPOPT, one start", s["ipopt_ms"]),
                 _ms_row(f"IPOPT, all {len(STARTS)} starts of a state", s["ipopt_best_of_starts_ms"])]
    sources = ", ".join(f"{name} {count}" for name, count in s["sources"].items())
    best = ", ".join(f"{name} {count}" for name, count in s["best_start"].items())
    glide_statuses = ", ".join(f"{name} {count}" for name, count in s["glide_statuses"].items())
    return f"""## Constrained planning over the envelope (issues 14 and 17)

{s['states']} seeded states of the envelope tool's default sweep (seed {s['seed']}; bench/constrained.py: 1-12 km,
any bearing and heading, 30-80 m/s, bank limit 30 deg, roll-rate limit 20 deg/s, initial bank within
+-max_bank / 2, downrange 1.02-6 x the distance), each planned by the node's planner at N = 100 (the
method of {PAPER}, with the limits inside: bench/constrained.py's docstring) and each OK plan checked by
`homotopy_core.verify_path`. Worst-case linear solves of one plan, printed before solving: {s['bound']}.
Wall-clock times in this process, one plan after the other. Gliding: {s['glide_states']} seeded states of
`homotopy_guidance_envelope --energy`'s sweep (the same dimensions, the node's glide ratio and reserve),
each planned in glide mode, the energy balance included (worst-case linear solves printed before
solving: {s['glide_bound']}; median {s['glide_solves_median']:.0f}; statuses {glide_statuses}).

{_table(["bar", "measured", "met"], bar_rows)}

Sources of the {s['ok']} OK plans: {sources}.

{_table(["time per call [ms]", "median", "p99", "max"], time_rows)}

**Against IPOPT with the same limits.** {s['compared']} OK plans ({s['compared_active']} with a limit active),
IPOPT on the same trapezoidal transcription and grid with the bank bound and the exact roll-rate bound
(|u| <= S (1 + tan(phi)^2)) from {len(STARTS)} starts ({", ".join(STARTS)}); the reference is the
lowest cost IPOPT reports solved. IPOPT solved from no start for {s['ipopt_unsolved']}. Best start: {best}.
Cost gap (J_plan - J_IPOPT) / J_IPOPT: median {s['gap_median']:.2%}, p90 {s['gap_p90']:.2%}, worst
{s['gap_worst']:.2%}; median with a limit active {s['gap_active_median']:.2%}, without
{s['gap_inactive_median']:.2%}. The planner's roll-rate bound is |u| <= S (inside the exact one,
which allows more at high bank), so a gap of a plan riding the roll-rate limit is in part that choice.

![constrained planning: time per plan against IPOPT, cost gap]({png_name})
"""


def plot(run: ConstrainedRun, path: Path) -> None:
    """Time per plan against IPOPT (one start), and the cost gap."""
    fig, (ax_t, ax_g) = plt.subplots(1, 2, figsize=(11, 4))
    plan = np.sort([1e3 * r.seconds for r in run.solved])
    ipopt = np.sort([1e3 * s for c in run.comparisons for s in c.seconds.values()])
    for values, label in ((plan, "planner (every state that solved)"), (ipopt, "IPOPT, one start")):
        if len(values):
            ax_t.plot(values, np.linspace(0.0, 1.0, len(values)), label=label)
    for bar, style in ((TARGET_PLAN_P99, ":"), (TARGET_PLAN_MAX, "--")):
        ax_t.axvline(1e3 * bar, color="k", linestyle=style, linewidth=0.8)
    ax_t.set(xscale="log", xlabel="wall time per call [ms]", ylabel="share of calls",
             title="time per call (dotted: p99 bar, dashed: max bar)")
    ax_t.legend(loc="lower right")
    gaps = np.array([c.gap for c in run.comparisons if math.isfinite(c.gap)])
    floor = 1e-6
    if len(gaps):
        ax_g.hist(np.maximum(np.abs(gaps), floor), bins=np.logspace(-6, 1, 29), color="tab:blue")
    ax_g.set(xscale="log", xlabel="|J_plan - J_IPOPT| / J_IPOPT (below 1e-6 at 1e-6)", ylabel="plans",
             title="cost gap to IPOPT's best of its starts")
    fig.suptitle(f"Constrained planning (the method of {PAPER}) against CasADi + IPOPT", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
