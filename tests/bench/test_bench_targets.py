"""bench/targets.py: each speed target's verdict flips where the number that decides it crosses the target.

Synthetic runs (no solver is called): every homotopy call takes 1 ms against a steady
1 ms baseline, every IPOPT call 200 ms, so all three targets are met; each test moves one
measured number across one target and checks that only that verdict flips.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[2]
MS = 1e-3
CALLS = 10
SEED = ("fig1", "fig2")
ENVELOPE = ("env-000", "env-001")
Times = dict[tuple[str, str], list[float]]
"""Call times [s] per (case, solver)."""


@pytest.fixture
def targets(monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    """bench/targets.py, with bench/ importable as the benchmark scripts see it."""
    monkeypatch.syspath_prepend(str(REPO / "bench"))
    import targets

    return targets


def _times(cases: tuple[str, ...]) -> Times:
    return {(c, s): [seconds] * CALLS for c in cases for s, seconds in (("homotopy", MS), ("ipopt", 200 * MS))}


def _runs(times: Times, baselines: Times) -> list:
    """Runs with these call times; the homotopy's against a baseline (answer and verdict: the targets read neither)."""
    from cases import Case
    from harness import Run, Timing

    runs = []
    for (case, solver), seconds in times.items():
        base = baselines.get((case, solver), [MS] * len(seconds) if solver == "homotopy" else [])
        timing = Timing(seconds, seconds, [i == 0 for i in range(len(seconds))], base, base)
        runs.append(Run(Case(case, 1.0, 0.0, 0.0, 2.0), solver, timing, answer=None, verdict=None))
    return runs


def _met(targets: ModuleType, seed: Times, envelope: Times, baselines: Times | None = None) -> tuple[bool, ...]:
    """(median, ratio, spread) met, for a Report holding only what targets.judge reads."""
    from report import Report

    runs = (_runs(seed, baselines or {}), _runs(envelope, baselines or {}))
    verdicts = targets.judge(Report("", {}, {}, *runs, [], None, None, [], 0.0))
    return verdicts.median.met, verdicts.ratio.met, verdicts.spread.met


def test_all_targets_met_by_the_synthetic_run(targets: ModuleType) -> None:
    assert _met(targets, _times(SEED), _times(ENVELOPE)) == (True, True, True)


@pytest.mark.parametrize(("factor", "met"), [(1.0, True), (1.01, False)])
@pytest.mark.parametrize("where", ["seed", "envelope"])
def test_median_target_flips_at_the_target(targets: ModuleType, where: str, factor: float, met: bool) -> None:
    """One seed case, or every envelope case (its median is of all its solves pooled), at the target or above."""
    seed, envelope = _times(SEED), _times(ENVELOPE)
    times, cases = (seed, ("fig2",)) if where == "seed" else (envelope, ENVELOPE)
    for case in cases:
        times[(case, "homotopy")] = [factor * targets.TARGET_MEDIAN] * CALLS
    assert _met(targets, seed, envelope) == (met, True, True)


@pytest.mark.parametrize(("factor", "met"), [(1.0, True), (0.99, False)])
def test_ratio_target_flips_at_the_target_for_a_seed_case(targets: ModuleType, factor: float, met: bool) -> None:
    seed = _times(SEED)
    seed[("fig2", "ipopt")] = [factor * targets.TARGET_RATIO * MS] * CALLS
    assert _met(targets, seed, _times(ENVELOPE)) == (True, met, True)


@pytest.mark.parametrize(
    ("envelope_ms", "met"),
    [
        ({"env-000": (1.0, 4.8), "env-001": (9.0, 81.0)}, False),  # 4.8x, 9x: median 6.9x (pooled medians 8.6x)
        ({"env-000": (1.0, 6.0), "env-001": (1.0, 200.0), "env-002": (1.0, 200.0)}, True),  # worst 6x, median 200x
    ],
)
def test_ratio_target_takes_the_median_of_the_envelope_per_case_ratios(
    targets: ModuleType, envelope_ms: dict[str, tuple[float, float]], met: bool
) -> None:
    """Not the ratio of the pooled medians, nor the worst case: the seed cases are all 200x."""
    envelope = {}
    for case, (homotopy, ipopt) in envelope_ms.items():
        envelope[(case, "homotopy")], envelope[(case, "ipopt")] = [homotopy * MS] * CALLS, [ipopt * MS] * CALLS
    assert _met(targets, _times(SEED), envelope) == (True, met, True)


def test_spread_target_is_the_spread_against_the_baseline(targets: ModuleType) -> None:
    """One call 2x slower: NOT met if its baseline stayed steady, met if the machine slowed the baseline alike."""
    slow = [MS] * (CALLS - 1) + [2 * MS]
    seed = _times(SEED)
    seed[("fig2", "homotopy")] = slow
    assert _met(targets, seed, _times(ENVELOPE)) == (True, True, False)
    assert _met(targets, seed, _times(ENVELOPE), {("fig2", "homotopy"): slow}) == (True, True, True)
