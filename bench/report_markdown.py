"""The benchmark's markdown report (docs/benchmarks.md) from a :class:`report.Report`, and the node latency section."""

from __future__ import annotations

import math

import numpy as np
from constrained_report import section as constrained_section
from harness import BLOCKS, Run, Timing, by_solver, find_run, pooled
from machine import NoiseRow
from report import Report
from scaling import Reference, ScalingRow, linear_fit, slope
from solvers import SOLVERS, Bvp, mesh_size
from targets import (
    TARGET_MEDIAN,
    TARGET_RATIO,
    TARGET_SPREAD,
    MedianVerdict,
    RatioVerdict,
    SpreadVerdict,
    envelope_ratio,
    judge,
)
from verify import BC_TOL, MOVE_TOL

LOCAL_OPT_GAP = 1e-3
"""Gap to the case's best polished cost above which a verified answer is "other local optimum"."""
HERE = "this machine, this run"


def ms(seconds: float) -> str:
    """Seconds as milliseconds with 3 significant digits."""
    return f"{1e3 * seconds:.3g}" if math.isfinite(seconds) else "-"


def sci(value: float) -> str:
    """A number in scientific notation with 2 significant digits ('-' when not finite)."""
    return f"{value:.1e}" if math.isfinite(value) else "-"


def table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _ratio_or_dash(value: float) -> str:
    """A ratio to two decimals, or '-' when it was not measured (NaN)."""
    return f"{value:.2f}" if math.isfinite(value) else "-"


def _median_text(v: MedianVerdict) -> str:
    """The median target's line."""
    return (
        f"N=100 median <= {1e3 * TARGET_MEDIAN:g} ms: Fig. 1 {ms(v.fig1)} ms, worst seed case {ms(v.worst_seed)} ms, "
        f"envelope (all solves) {ms(v.envelope)} ms"
    )


def _ratio_text(v: RatioVerdict) -> str:
    """The ratio target's line."""
    return (
        f">= {TARGET_RATIO:g}x faster than IPOPT (same run, wall clock medians): Fig. 1 {v.seed[0]:.2f}x, seed cases "
        f"{min(v.seed):.2f}-{max(v.seed):.2f}x, envelope pooled medians {v.envelope_pooled:.2f}x, per-case median "
        f"{v.envelope_case:.2f}x. By CPU time: Fig. 1 {v.seed_cpu[0]:.2f}x, seed cases {min(v.seed_cpu):.2f}-"
        f"{max(v.seed_cpu):.2f}x"
    )


def _noise_text(row: NoiseRow | None) -> str:
    """p99 / median of a noise-profile row and its call length ('-' without one)."""
    return "-" if row is None else f"{row.p99:.2f} (at {ms(row.seconds)} ms)"


def _spread_text(v: SpreadVerdict) -> str:
    """The spread target's line."""
    fig1, worst = v.fig1, v.worst
    return (
        f"p99 <= {TARGET_SPREAD:g}x median, each solve against the machine's speed at that moment (its wall time over "
        "the mean of a fixed compiled loop as long as a solve, timed just before and just after it): "
        f"Fig. 1 {fig1['relative_spread']:.2f}, worst seed case {worst['relative_spread']:.2f}. Raw wall clock, on "
        f"this shared machine mostly the machine's own spread: Fig. 1 {fig1['spread']:.2f}, worst seed case "
        f"{worst['spread']:.2f}; the baseline loop alone in the same blocks: Fig. 1 {fig1['baseline_spread']:.2f}, "
        f"worst seed case {worst['baseline_spread']:.2f}; CPU time: Fig. 1 {fig1['cpu_spread']:.2f}, worst seed "
        f"case {worst['cpu_spread']:.2f}; the loop back to back, nothing else (noise profile): "
        f"{_noise_text(v.noise)}. First call of each block ({BLOCKS} blocks per case, right after the other "
        f"solvers) / median: Fig. 1 {_ratio_or_dash(v.first_call)}. Envelope pooled {v.envelope:.2f} (different "
        "cases pooled)"
    )


def target_checks(report: Report) -> list[tuple[str, bool]]:
    """(text with the measured numbers, met) for each target, in the report's order."""
    t = judge(report)
    return [
        (_median_text(t.median), t.median.met),
        (_ratio_text(t.ratio), t.ratio.met),
        (_spread_text(t.spread), t.spread.met),
    ]


def _targets_section(report: Report) -> str:
    """The targets as markdown bullets."""
    return "\n".join(f"- **{'met' if ok else 'NOT met'}** - {text}" for text, ok in target_checks(report))


def verdict_text(run: Run) -> str:
    """Converged / verified / wrong / other optimum, in a few words."""
    if not run.answer.converged:
        return "not converged"
    if run.wrong:
        v = run.verdict
        failed = [name for name, bad in (("flown BC", v.flown_bc_error > BC_TOL), ("extremal", not v.polished)) if bad]
        return f"**WRONG** (claimed converged, fails {' and '.join(failed)})"
    if run.gap > LOCAL_OPT_GAP:
        return f"other local optimum (+{run.gap:.2g})"
    return "converged, verified"


def _seed_row(run: Run, ipopt: Timing) -> list[str]:
    """One row of :func:`seed_table`: ``run`` and the IPOPT timing of its case."""
    t = run.timing
    return [
        run.case.name,
        run.solver,
        ms(t.median),
        ms(t.p99),
        f"{t.spread:.2f}",
        _ratio_or_dash(t.relative_spread),
        f"{t.cpu_spread:.2f}",
        ms(t.cpu_median),
        str(t.n),
        f"{ipopt.median / t.median:.2f}",
        f"{ipopt.cpu_median / t.cpu_median:.2f}",
        str(run.answer.iterations),
        f"{run.answer.cost:.6g}",
        f"{run.verdict.polished_cost:.6g}",
        sci(run.gap),
        sci(run.verdict.flown_bc_error),
        sci(run.verdict.f_at_answer),
        sci(run.verdict.move),
        verdict_text(run),
    ]


def seed_table(runs: list[Run]) -> str:
    """Per case and solver: times, ratio to IPOPT, work, cost, checks."""
    rows = [_seed_row(run, find_run(runs, run.case.name, "ipopt").timing) for run in runs]
    header = [
        "case",
        "solver",
        "median ms",
        "p99 ms",
        "p99/med",
        "p99/med vs baseline",
        "CPU p99/med",
        "CPU median ms",
        "n",
        "IPOPT med / med",
        "same, CPU time",
        "work",
        "cost (own)",
        "cost (N=100 extremal)",
        "gap to best",
        "flown BC err",
        "f at answer",
        "polish move",
        "verdict",
    ]
    return table(header, rows)


def envelope_table(runs: list[Run]) -> str:
    """Per solver over the envelope: outcomes and pooled timings."""
    rows = []
    n_cases = len({r.case.name for r in runs})
    for solver in SOLVERS:
        mine = by_solver(runs, solver)
        conv = [r for r in mine if r.answer.converged]
        ok = [r for r in conv if not r.wrong]
        missed = sum(r.verdict.flown_bc_error > BC_TOL for r in conv)
        best = [r for r in ok if r.gap <= LOCAL_OPT_GAP]
        timing = pooled(mine)
        spreads = [r.timing.spread for r in mine if r.timing.n > 1]
        rows.append(
            [
                solver,
                str(n_cases),
                str(len(conv)),
                f"{len(conv) - len(ok)} ({missed} flown BC, {sum(not r.verdict.polished for r in conv)} extremal)",
                str(len(ok) - len(best)),
                str(len(best)),
                ms(timing.median),
                ms(timing.p99),
                f"{timing.spread:.2f}",
                f"{timing.cpu_spread:.2f}",
                f"{np.median(spreads):.2f}" if spreads else "n = 1",
                str(mine[0].timing.n),
                f"{sum(timing.samples):.1f}",
            ]
        )
    header = [
        "solver",
        "cases",
        "claimed converged",
        "of which WRONG (failing check)",
        "other local optimum",
        "best optimum (gap <= 1e-3)",
        "median ms (all solves)",
        "p99 ms",
        "p99/med (pooled)",
        "CPU p99/med (pooled)",
        "p99/med per case (median)",
        "repeats",
        "total s",
    ]
    return table(header, rows)


def linear_solves(runs: list[Run]) -> set[int]:
    """The distinct numbers of linear solves of the homotopy runs."""
    return {r.answer.iterations for r in runs if r.solver == "homotopy"}


def fallback_text(runs: list[Run]) -> str:
    """How many homotopy linear solves took the pivoted LU instead of shooting."""
    hom = by_solver(runs, "homotopy")
    total = sum(r.answer.fallbacks for r in hom)
    cases = sum(r.answer.fallbacks > 0 for r in hom)
    solves = sum(r.answer.iterations for r in hom)
    return f"{total} of {solves} linear solves took the pivoted-LU fallback ({cases} of {len(hom)} cases)"


def scaling_table(rows: list[ScalingRow], ref: Reference) -> str:
    """Time, time/N and cost error for both discretised solvers."""
    out = []
    for row in rows:
        err_h = (row.homotopy_cost - ref.bvp_cost) / ref.bvp_cost
        err_i = (row.ipopt_cost - ref.bvp_cost) / ref.bvp_cost
        out.append(
            [
                str(row.nodes),
                ms(row.homotopy.median),
                ms(row.homotopy.p99),
                f"{1e6 * row.homotopy.median / row.nodes:.1f}",
                ms(row.homotopy.cpu_median),
                f"{1e6 * row.homotopy.cpu_median / row.nodes:.1f}",
                sci(err_h),
                f"{err_h * row.nodes**2:.3g}",
                ms(row.ipopt.median),
                f"{1e6 * row.ipopt.median / row.nodes:.1f}",
                ms(row.ipopt.cpu_median),
                str(row.ipopt_iterations),
                sci(err_i),
                f"{row.ipopt.median / row.homotopy.median:.2f}",
                f"{row.ipopt_build:.2f}",
            ]
        )
    header = [
        "N",
        "homotopy median ms",
        "p99 ms",
        "us / N",
        "CPU median ms",
        "CPU us / N",
        "cost rel. err",
        "err * N^2",
        "IPOPT median ms",
        "us / N",
        "IPOPT CPU median ms",
        "IPOPT iters",
        "IPOPT cost rel. err",
        "IPOPT / homotopy",
        "nlpsol build s",
    ]
    return table(header, out)


def _fit_text(rows: list[ScalingRow]) -> str:
    """The straight-line fits of CPU time against N, as a sentence."""
    parts = []
    for attr, label in (("homotopy", "homotopy"), ("ipopt", "IPOPT")):
        a, b, res = linear_fit(rows, attr)
        parts.append(f"{label} t = {ms(a)} ms + {1e6 * b:.1f} us x N (largest misfit {100 * res:.0f} %)")
    return "Straight-line fit of the CPU medians: " + "; ".join(parts) + "."


def noise_table(rows: list[NoiseRow]) -> str:
    """The machine's noise profile as a table."""
    body = [[ms(r.seconds), str(r.calls), f"{r.p95:.2f}", f"{r.p99:.2f}"] for r in rows]
    return table(["fixed loop, median ms", "calls", "p95/med", "p99/med"], body)


def headline_table(report: Report) -> str:
    """Fig. 1 at N = 100, all solvers, plus the paper's own figure."""
    rows = []
    ipopt = find_run(report.seed, "fig1", "ipopt").timing.median
    for solver in SOLVERS:
        t = find_run(report.seed, "fig1", solver).timing
        n = "100" if solver != "solve_bvp" else "adaptive (from 101)"
        rows.append(_headline_row(solver, n, t, f"{ipopt / t.median:.2f}"))
    n50 = next((r for r in report.scaling if r.nodes == 50), None)
    if n50 is not None:
        rows.append(_headline_row("homotopy", "50", n50.homotopy, "-"))
    rows.append(
        [
            "the paper's homotopy (Ueno)",
            "50",
            "2360",
            "-",
            "-",
            "-",
            "-",
            "-",
            "-",
            "-",
            "**another machine, from the paper** (3.4 GHz CPU, Windows)",
        ]
    )
    header = [
        "solver",
        "N",
        "median ms",
        "p99 ms",
        "min ms",
        "p99/med",
        "CPU p99/med",
        "p99/med vs baseline",
        "n",
        "IPOPT med / med",
        "where",
    ]
    return table(header, rows)


def _headline_row(solver: str, nodes: str, t: Timing, ipopt_ratio: str) -> list[str]:
    """One row of :func:`headline_table`."""
    spreads = [f"{t.spread:.2f}", f"{t.cpu_spread:.2f}", _ratio_or_dash(t.relative_spread)]
    return [solver, nodes, ms(t.median), ms(t.p99), ms(min(t.samples)), *spreads, str(t.n), ipopt_ratio, HERE]


def profile_section(report: Report) -> str:
    """The direct breakdown and the cProfile top functions."""
    b = report.breakdown
    solves = b.linear_solves * b.linear_solve
    rows = [
        ["whole solve (straight line, Fig. 1)", "1", ms(b.solve), "100 %"],
        ["guess and costate estimate (Eq. 17)", "1", ms(b.costate), f"{100 * b.costate / b.solve:.0f} %"],
        ["compiled homotopy: f(z0), RK4, Newton", "1", ms(b.homotopy), f"{100 * b.homotopy / b.solve:.0f} %"],
        ["- of which `_linear.linear_solve`", str(b.linear_solves), ms(solves), f"{100 * solves / b.solve:.0f} %"],
        ["Python around it (checks, result)", "-", ms(b.python), f"{100 * b.python / b.solve:.0f} %"],
    ]
    direct = table(["part", "calls per solve", "ms per solve", "share"], rows)
    prof_rows = [
        [f"`{name}`", str(calls), f"{1e6 * tt:.1f}", f"{1e6 * ct:.1f}"] for name, calls, tt, ct in report.cprofile
    ]
    prof = table(["function (cProfile)", "calls per solve", "own us per solve", "cumulative us per solve"], prof_rows)
    return (
        "Each part timed alone, CPU time of this process (median over interleaved rounds), no profiler:\n\n"
        f"{direct}\n\n"
        f"Per linear solve (one per RK4 stage): {1e6 * b.linear_solve:.2f} us in the solve, "
        f"{1e6 * b.stage_overhead:.2f} us of stage arithmetic around it.\n\n"
        f"cProfile over repeated solves (profiler overhead inflates Python calls; total own time "
        f"{ms(report.cprofile_total)} ms per solve under the profiler):\n\n{prof}\n\n{_kernel_text(report)}"
        f"\n\n{_budget_text(report)}"
    )


def _kernel_text(report: Report) -> str:
    """Inside one linear solve: its pieces, each repeated in compiled code."""
    parts = report.kernel_parts
    if not parts:
        return ""
    whole = parts["whole linear_solve"]
    rows = [[k, f"{1e6 * v:.2f}", f"{100 * v / whole:.0f} %"] for k, v in parts.items()]
    return (
        "Inside `_linear.linear_solve` (N = 100: 404 reduced unknowns), each piece repeated in compiled code, "
        "CPU time per call (least over blocks):\n\n" + table(["piece", "us per call", "share of the solve"], rows)
    )


def _budget_text(report: Report) -> str:
    """What the ratio target needs, against what the profile measured."""
    b = report.breakdown
    ipopt = find_run(report.seed, "fig1", "ipopt").timing.cpu_median
    x = f"{TARGET_RATIO:g}x"
    return (
        f"**Budget for the {x} target** (CPU times, as the breakdown). IPOPT's Fig. 1 median in this run is "
        f"{ms(ipopt)} ms, so {x} needs a whole homotopy solve in {ms(ipopt / TARGET_RATIO)} ms; the breakdown's solve "
        f"took {ms(b.solve)} ms ({ipopt / b.solve:.1f}x), of which {ms(b.linear_solves * b.linear_solve)} ms are the "
        f"{b.linear_solves} linear solves."
    )


def _envelope_section(report: Report) -> str:
    """The envelope section: its table, the time ratios and what the outcomes show."""
    env_pooled, env_case, env_worst = envelope_ratio(report.envelope)
    n_env = len({r.case.name for r in report.envelope})
    return (
        f"## Envelope: {n_env} seeded random initial states\n\n"
        "Distance 1 from the threshold (the solver's length unit), bearing and heading uniform on [-pi, pi), "
        "rF = 2 x distance (bench/cases.py, seed fixed). Straight-line start for every solver.\n\n"
        f"{envelope_table(report.envelope)}\n\n"
        f"IPOPT / homotopy time: pooled medians {env_pooled:.2f}x, per-case median {env_case:.2f}x, "
        f"worst case {env_worst:.2f}x. Homotopy linear solves: {sorted(linear_solves(report.envelope))}. "
        f"{_bvp_mesh_text(report.seed + report.envelope)}\n\n{_envelope_insights(report.envelope)}"
    )


def _median(values: list[float]) -> float:
    """Median of ``values`` (NaN when empty)."""
    return float(np.median(values)) if values else math.nan


def _envelope_insights(runs: list[Run]) -> str:
    """Which solver found a verified (best) answer where, and what the WRONG claims look like."""
    cases = sorted({r.case.name for r in runs})
    good = {s: {r.case.name for r in by_solver(runs, s) if r.answer.converged and not r.wrong} for s in SOLVERS}
    best = {
        s: {r.case.name for r in by_solver(runs, s) if r.case.name in good[s] and r.gap <= LOCAL_OPT_GAP}
        for s in SOLVERS
    }
    any_good = set().union(*good.values())
    lines = [
        f"- Cases with a verified answer: {len(any_good)} of {len(cases)} by any solver; "
        + ", ".join(f"{s} {len(good[s])} (the best of the case in {len(best[s])})" for s in SOLVERS)
        + ".",
        f"- Verified by IPOPT or solve_bvp but not by the homotopy: {len(any_good - good['homotopy'])}; "
        f"by the homotopy only: {len(good['homotopy'] - good['ipopt'] - good['solve_bvp'])}.",
    ]
    lines += [_wrong_text(s, by_solver(runs, s)) for s in SOLVERS if any(r.wrong for r in by_solver(runs, s))]
    return "\n".join(lines)


def _wrong_text(solver: str, runs: list[Run]) -> str:
    """What the WRONG claims of one solver look like."""
    wrong = [r for r in runs if r.wrong]
    flown = [r for r in wrong if r.verdict.flown_bc_error > BC_TOL]
    umax = _median([float(np.max(np.abs(r.answer.u))) for r in flown])
    ok_u = _median([float(np.max(np.abs(r.answer.u))) for r in runs if r.answer.converged and not r.wrong])
    text = f"- {solver}'s {len(wrong)} WRONG claims: {len(flown)} fail the flight check"
    if flown:
        bc = _median([r.verdict.flown_bc_error for r in flown])
        text += (
            f" (median flown BC error {bc:.2g}, median max|u| {umax:.3g} against {ok_u:.3g} for its verified "
            "answers: many tight turns that N = 100 intervals cannot resolve, so the point satisfies the solver's "
            "own discrete conditions but its input, flown, misses the threshold)"
        )
    no_extremal = sum(not r.verdict.polished for r in wrong)
    return text + f"; {no_extremal} have no N = 100 extremal near them (Newton on the trapezoidal conditions fails)."


def _bvp_mesh_text(runs: list[Run]) -> str:
    """How close solve_bvp came to its node limit."""
    bvp = by_solver(runs, "solve_bvp")
    meshes = [mesh_size(r.answer) for r in bvp if r.answer.converged]
    capped = sum("maximum number of mesh nodes" in r.answer.detail for r in bvp)
    return (
        f"solve_bvp ran with max_nodes {Bvp().max_nodes}: largest mesh of a converged run {max(meshes, default=0)}; "
        f"{capped} of {len(bvp)} runs stopped at the node limit."
    )


def _scaling_section(report: Report) -> str:
    """The scaling section: the reference cost, the table and the slopes and fits."""
    ref = report.reference
    s_h, s_i = slope(report.scaling, "homotopy"), slope(report.scaling, "ipopt")
    c_h, c_i = slope(report.scaling, "homotopy", cpu=True), slope(report.scaling, "ipopt", cpu=True)
    return (
        f"## Scaling with N (Fig. 1)\n\nReference cost: solve_bvp at tol {ref.tol:g} from the N = 400 homotopy answer, "
        f"J = {ref.bvp_cost:.10g} (mesh {ref.bvp_mesh}); homotopy at N = 1600: J = {ref.homotopy_1600_cost:.10g} "
        f"(rel. {(ref.homotopy_1600_cost - ref.bvp_cost) / ref.bvp_cost:.1e}).\n\n"
        f"{scaling_table(report.scaling, ref)}\n\n"
        f"Log-log slope of median time vs N: homotopy {s_h:.2f} (CPU time {c_h:.2f}), IPOPT {s_i:.2f} "
        f"(CPU time {c_i:.2f}); 1 = linear, below 1 = a fixed part per solve. {_fit_text(report.scaling)} "
        "Cost error x N^2 constant = second order."
    )


def _intro(report: Report) -> str:
    """Title, how the report was made, and the machine."""
    machine = "\n".join(f"- {k}: {v}" for k, v in report.machine.items())
    return (
        "# Benchmarks: homotopy_core vs CasADi + IPOPT vs scipy solve_bvp\n\n"
        f"Generated by `{report.command}` (run by `make bench`), then committed. The machine is shared (2 cores, "
        "other jobs running: see the load averages): all solvers run one after another in the same process, "
        "times are wall clock per solve call, medians and p99 over repeats. Compare ratios within this run, "
        f"not absolute numbers across runs.\n\n## Machine\n\n{machine}"
    )


def markdown(report: Report, png_name: str, constrained_png: str = "") -> str:
    """The whole report (``constrained_png``: the constrained-planning figure's file name)."""
    solves_all = linear_solves(report.seed) | linear_solves(report.envelope)
    fixed = "one number" if len(solves_all) == 1 else "NOT one number"
    warm = table(["first call", "s"], [[k, f"{v:.3f}"] for k, v in report.warm.items()])
    parts = [
        _intro(report),
        f"## Targets (issue 3)\n\n{_targets_section(report)}",
        f"## The machine's own spread\n\n{NOISE}\n\n{noise_table(report.noise)}",
        f"## Fig. 1 at N = 100 and the paper's figure\n\n{headline_table(report)}",
        f"## Seed cases (Fig. 1-3), N = 100\n\n{seed_table(report.seed)}",
        f"Homotopy linear solves over all seed and envelope cases: {sorted(solves_all)} ({fixed}); "
        f"{fallback_text(report.seed + report.envelope)}.",
        CHECKS,
        _envelope_section(report),
        _scaling_section(report),
        f"## Warm-up (not in the timings above)\n\n{warm}",
        f"## Profile of the homotopy solve (Fig. 1, N = 100)\n\n{profile_section(report)}",
    ]
    if report.node_latency:
        parts.append(f"## Node latency\n\n{report.node_latency}")
    parts.append(f"![time per case and solver, and time vs N]({png_name})")
    if report.constrained is not None:
        parts.append(constrained_section(report.constrained, constrained_png))
    return "\n\n".join(parts) + "\n"


NOISE = (
    "The fixed compiled loop of the baseline (no memory traffic, no allocation, work fixed by its length), "
    "called back to back at each length, nothing else running in this process. Its spread is "
    "the machine's alone: disturbances of a roughly fixed length weigh more in a shorter call. A solve at "
    "N = 100 is about 0.4 ms."
)


CHECKS = f"""\
**Checks of a claimed convergence** (bench/verify.py), applied to every answer:

1. *Flown BC error*: the answer's input u(r), linear between its grid points, is flown from
   the exact initial state (kappa, psi integrated exactly, x, y by Simpson on 16 sub-intervals
   per interval); the error is max |(kappa, psi, x, y)(rF)|. Independent of every solver's
   discretisation. N = 100 answers of moderate cases fly to ~1e-4 to 1e-3 (the trapezoidal
   rule's O(h^2) error); threshold {BC_TOL:g}.
2. *Discrete extremal*: the answer's states sampled at the N = 100 nodes, costates by the paper's
   least squares (Eq. 17), then "f at answer" = max |f| of the homotopy's discretised necessary
   conditions there, and up to 10 Newton steps on f. The answer passes if Newton converges
   (|f| <= 1e-10); "polish move" is how far (psi, x, y) moved (reported, not a failure: above
   {MOVE_TOL:g} the answer is not resolved by N = 100 intervals). For IPOPT (a direct, different
   discretisation) and solve_bvp (continuous) these are the other method's conditions; for the
   homotopy it re-checks its own criterion, and check 1 is its independent one.

A claimed convergence is **WRONG** if check 1 exceeds {BC_TOL:g} or the Newton polish fails.
*Cost (N=100 extremal)* is the trapezoid of u^2/2 at the polished extremal: it puts the three
solvers on one footing (solve_bvp's own cost is the continuous one, ~0.2 % below any N = 100
cost, which is discretisation error, not another optimum). *Gap to best* is relative to the
lowest such cost any verified solver reached on the case; above {LOCAL_OPT_GAP:g} the answer is
flagged "other local optimum". *work*: homotopy linear solves with the Jacobian,
IPOPT iterations, solve_bvp Newton iterations.
"""


def _ms_stats(d: dict) -> str:
    """median / p99 / max [ms] of one node_latency.py statistic ('-' when it has no samples)."""
    if not d.get("n"):
        return "-"
    return f"{d['median_ms']:.1f} / {d['p99_ms']:.1f} / {d['max_ms']:.1f}"


def node_section(data: dict) -> str:
    """Markdown of bench/node_latency.py's JSON."""
    rows = []
    for run in data["runs"]:
        cmd = run["command_period_by_stamp"]
        rows.append(
            [
                run["config"],
                str(run["states_sent"]),
                str(run["plans"]),
                str(run["unmatched_plans"]),
                _ms_stats(run["latency"]),
                _ms_stats(run["node_solve_time"]),
                _ms_stats(cmd),
                f"{cmd.get('min_ms', math.nan):.1f}",
                _ms_stats(run["command_period_by_receipt"]),
            ]
        )
    header = [
        "configuration",
        "states sent",
        "plans received",
        "unmatched",
        "latency ms (med / p99 / max)",
        "node solve_time ms (med / p99 / max)",
        "bank_command period by stamp ms (med / p99 / max)",
        "min",
        "period by receipt ms (med / p99 / max)",
    ]
    dds = ", ".join(f"{k}={v}" for k, v in data["dds"].items())
    return (
        f"`python bench/node_latency.py` (run by `bench/run.py`): `homotopy_guidance_node` spawned as a child "
        f"process ({dds}); AircraftState published at {data['state_rate_hz']:g} Hz from a point that flies along "
        f"the latest plan at 60 m/s, starting at the paper's Fig. 1 scaled to 3 km; {data['seconds']:g} s recorded "
        "per configuration after the first plan. *Latency*: receipt of approach_path here minus the publish time "
        "of the state whose stamp it carries (both clocks are this process's). *bank_command period*: nominal "
        "50 ms (command_rate 20 Hz); by stamp = the node's timer, by receipt = including DDS and this process.\n\n"
        + table(header, rows)
    )
