"""The benchmark's machine-readable summary (JSON; the smoke test reads it)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from constrained_report import summary as constrained_summary
from harness import Run
from report import Report
from report_markdown import target_checks


def _run_json(run: Run) -> dict:
    """One run's numbers and outcome."""
    return {
        "case": run.case.name,
        "solver": run.solver,
        "median_s": run.timing.median,
        "p99_s": run.timing.p99,
        "repeats": run.timing.n,
        "converged": run.answer.converged,
        "wrong": run.wrong,
        "cost": run.answer.cost,
        "polished_cost": run.verdict.polished_cost,
        "gap": run.gap,
        "work": run.answer.iterations,
        "fallbacks": run.answer.fallbacks,
        "flown_bc_error": run.verdict.flown_bc_error,
        "polished": run.verdict.polished,
        "move": run.verdict.move,
        "max_abs_u": float(np.max(np.abs(run.answer.u))),
        "detail": run.answer.detail,
        "cpu_median_s": run.timing.cpu_median,
        "p99_over_median_vs_baseline": run.timing.relative_spread,
        "f_at_answer": run.verdict.f_at_answer,
    }


def to_json(report: Report) -> dict:
    """Machine-readable summary (the smoke test reads it)."""
    return {
        "machine": report.machine,
        "seed": [_run_json(r) for r in report.seed],
        "envelope": [_run_json(r) for r in report.envelope],
        "scaling": [
            {
                "nodes": r.nodes,
                "homotopy_median_s": r.homotopy.median,
                "homotopy_cost": r.homotopy_cost,
                "ipopt_median_s": r.ipopt.median,
                "ipopt_cost": r.ipopt_cost,
            }
            for r in report.scaling
        ],
        "reference_cost": report.reference.bvp_cost,
        "noise": [{"median_s": r.seconds, "calls": r.calls, "p95": r.p95, "p99": r.p99} for r in report.noise],
        "targets": [{"text": text, "met": ok} for text, ok in target_checks(report)],
        "constrained": None if report.constrained is None else constrained_summary(report.constrained),
    }


def write_json(report: Report, path: Path) -> None:
    """Write :func:`to_json` of ``report`` to ``path`` (creating its folder)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_json(report), indent=1, default=_jsonable))


def _jsonable(value: object) -> object:
    """json.dumps' fallback: numpy scalars as Python numbers."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(type(value))
