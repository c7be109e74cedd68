"""The benchmark's targets (issues 3 and 14): their limits, and verdicts of one run's numbers against them.

The verdicts carry every number the report shows next to them; markdown.py only formats
them. Each verdict's ``met`` is the one place its target is decided.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from harness import Run, Timing, by_solver, find_run, pooled
from machine import NoiseRow
from report import Report

TARGET_MEDIAN = 10e-3
"""Largest median wall time [s] of a homotopy solve at N = 100 (each seed case, the envelope pooled)."""
TARGET_RATIO = 7.0
"""Least IPOPT median over homotopy median (each seed case, the envelope's per-case median)."""
TARGET_SPREAD = 1.5
"""Largest p99 / median of a homotopy seed case, each solve against the machine's speed then."""
TARGET_COVERAGE = 0.995
"""Least share of the envelope's feasible states with a verified OK plan (issue 14)."""
TARGET_HOMOTOPY_SHARE = 0.99
"""Least share of OK plans that are the homotopy's optimum, not the geometric fallback (issue 14)."""
TARGET_PLAN_P99, TARGET_PLAN_MAX = 3e-3, 6e-3
"""Largest p99 and max wall time [s] of a plan at N = 100 with the limits active (issue 14)."""
TARGET_GLIDE_P99 = 5e-3
"""Largest p99 wall time [s] of a plan at N = 100 in glide mode, the energy balance included (issue 17)."""
SPREADS = ("relative_spread", "spread", "baseline_spread", "cpu_spread")
"""Timing's p99 / median variants the spread target reports (the first decides it)."""


@dataclass(frozen=True)
class MedianVerdict:
    """The median target: homotopy medians [s] at N = 100."""

    fig1: float
    worst_seed: float
    envelope: float
    """Median of all the envelope's homotopy solves pooled."""

    @property
    def met(self) -> bool:
        """Every seed case and the pooled envelope within :data:`TARGET_MEDIAN`."""
        return max(self.worst_seed, self.envelope) <= TARGET_MEDIAN


@dataclass(frozen=True)
class RatioVerdict:
    """The ratio target: IPOPT's median over the homotopy's, in the same run."""

    seed: tuple[float, ...]
    """Wall-clock ratio per seed case, Fig. 1 first."""
    seed_cpu: tuple[float, ...]
    """The same by CPU time."""
    envelope_pooled: float
    """Ratio of the pooled envelope medians."""
    envelope_case: float
    """Median of the envelope's per-case ratios."""

    @property
    def met(self) -> bool:
        """Every seed case and the envelope's per-case median at least :data:`TARGET_RATIO`."""
        return min(min(self.seed), self.envelope_case) >= TARGET_RATIO


@dataclass(frozen=True)
class SpreadVerdict:
    """The spread target: p99 / median of the homotopy's seed cases, in each of :data:`SPREADS`."""

    fig1: dict[str, float]
    worst: dict[str, float]
    """Largest over the seed cases, per variant."""
    noise: NoiseRow | None
    """The machine's noise-profile row nearest Fig. 1's median call length (None without a profile)."""
    first_call: float
    """Fig. 1: median of the first calls of its blocks over the median of all (NaN without block starts)."""
    envelope: float
    """p99 / median of the envelope's homotopy solves pooled (different cases)."""

    @property
    def met(self) -> bool:
        """The worst seed case's spread against the baseline within :data:`TARGET_SPREAD`."""
        return self.worst[SPREADS[0]] <= TARGET_SPREAD


@dataclass(frozen=True)
class Targets:
    """The three targets' verdicts, in the order the report lists them."""

    median: MedianVerdict
    ratio: RatioVerdict
    spread: SpreadVerdict


def envelope_ratio(runs: list[Run]) -> tuple[float, float, float]:
    """(ratio of pooled IPOPT median to pooled homotopy median, median per-case ratio, worst per-case ratio)."""
    hom = np.array([r.timing.median for r in by_solver(runs, "homotopy")])
    per_case = np.array([r.timing.median for r in by_solver(runs, "ipopt")]) / hom
    pooled_ratio = pooled(by_solver(runs, "ipopt")).median / pooled(by_solver(runs, "homotopy")).median
    return pooled_ratio, float(np.median(per_case)), float(per_case.min())


def _nearest_noise(rows: list[NoiseRow], seconds: float) -> NoiseRow | None:
    """The noise-profile row whose call length is nearest ``seconds`` (None without rows)."""
    return min(rows, key=lambda r: abs(math.log(r.seconds / seconds))) if rows else None


def _first_call_ratio(t: Timing) -> float:
    """Median of the block-first calls over the median of all calls (NaN without block starts)."""
    first = [v for v, is_first in zip(t.samples, t.block_start, strict=True) if is_first]
    return float(np.median(first) / t.median) if first else math.nan


def _ratios(report: Report, cpu: bool) -> tuple[float, ...]:
    """IPOPT median over homotopy median per seed case (wall clock, or CPU time)."""
    attr = "cpu_median" if cpu else "median"
    hom = by_solver(report.seed, "homotopy")
    return tuple(
        getattr(find_run(report.seed, r.case.name, "ipopt").timing, attr) / getattr(r.timing, attr) for r in hom
    )


def judge(report: Report) -> Targets:
    """The verdicts of one run's measurements against the three targets."""
    fig1 = find_run(report.seed, "fig1", "homotopy").timing
    seed_h = [r.timing for r in by_solver(report.seed, "homotopy")]
    env_pooled, env_case, _ = envelope_ratio(report.envelope)
    env_h = pooled(by_solver(report.envelope, "homotopy"))
    return Targets(
        median=MedianVerdict(fig1.median, max(t.median for t in seed_h), env_h.median),
        ratio=RatioVerdict(_ratios(report, cpu=False), _ratios(report, cpu=True), env_pooled, env_case),
        spread=SpreadVerdict(
            fig1={attr: getattr(fig1, attr) for attr in SPREADS},
            worst={attr: max(getattr(t, attr) for t in seed_h) for attr in SPREADS},
            noise=_nearest_noise(report.noise, fig1.median),
            first_call=_first_call_ratio(fig1),
            envelope=env_h.spread,
        ),
    )
