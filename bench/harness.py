"""Timing harness: every solver on every case, one after another in this process, repeated."""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from cases import Case
from solvers import Answer
from verify import Verdict, verify


@dataclass
class Timing:
    """Wall-clock times of repeated calls [s], and the process CPU time of each call."""

    samples: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    """CPU time of this process per call (all its threads).

    Excludes time other processes of this machine ran, not time the hypervisor gave to
    other guests: this VM accounts no steal time (/proc/stat steal stays 0), so such
    spells count as our CPU time and this spread follows the wall clock's.
    """
    block_start: list[bool] = field(default_factory=list)
    """Whether the call was the first of its block (right after the other solvers ran)."""
    baseline: list[float] = field(default_factory=list)
    """Per call, the mean wall time of the baseline calls just before and just after it (or empty)."""
    baseline_calls: list[float] = field(default_factory=list)
    """Every baseline call's own wall time (one more per block than calls)."""

    @property
    def median(self) -> float:
        return float(np.median(self.samples)) if self.samples else math.nan

    @property
    def p99(self) -> float:
        return float(np.percentile(self.samples, 99)) if self.samples else math.nan

    @property
    def spread(self) -> float:
        """p99 / median."""
        return self.p99 / self.median

    @property
    def cpu_median(self) -> float:
        return float(np.median(self.cpu)) if self.cpu else math.nan

    @property
    def cpu_spread(self) -> float:
        """p99 / median of the CPU times."""
        return _spread(self.cpu)

    @property
    def relative_spread(self) -> float:
        """p99 / median of each call's time over its neighbouring baseline calls' (NaN without a baseline).

        A slow spell of the shared machine slows the call and its baselines alike and
        cancels; what the call adds (its own variable work, its cold caches) and any
        disturbance shorter than a call remain.
        """
        return _spread(np.divide(self.samples, self.baseline)) if self.baseline else math.nan

    @property
    def baseline_spread(self) -> float:
        """p99 / median of the baseline calls themselves: the machine's own spread (NaN without)."""
        return _spread(self.baseline_calls)

    @property
    def n(self) -> int:
        return len(self.samples)

    def extend(self, other: Timing) -> None:
        """Append another block's calls."""
        for name in ("samples", "cpu", "block_start", "baseline", "baseline_calls"):
            getattr(self, name).extend(getattr(other, name))


def _spread(values: Sequence[float] | np.ndarray) -> float:
    return float(np.percentile(values, 99) / np.median(values)) if len(values) else math.nan


@dataclass
class Run:
    """One solver on one case: timings, the last answer and its verification."""

    case: Case
    solver: str
    timing: Timing
    answer: Answer
    verdict: Verdict
    gap: float = math.nan
    """Relative gap of the polished cost to the best polished cost of the case."""

    @property
    def wrong(self) -> bool:
        """Reported converged but fails the independent checks."""
        return self.answer.converged and not self.verdict.ok


def time_calls(
    fn: Callable[[], Answer], repeats: int, baseline: Callable[[], object] | None = None
) -> tuple[Timing, Answer]:
    """Call ``fn`` ``repeats`` times; wall and CPU clocks around each call only (GC left on).

    With a ``baseline`` (a fixed compiled loop about as long as a call, see
    machine.baseline_loop) it runs before the first call and after every call, so that
    each call has a baseline just before and just after it: the machine's speed then.
    """
    timing = Timing()
    answer = None
    before = wall_time(baseline) if baseline else math.nan
    if baseline:
        timing.baseline_calls.append(before)
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        answer = fn()
        t1, c1 = time.perf_counter(), time.process_time()
        timing.block_start.append(not timing.samples)
        timing.samples.append(t1 - t0)
        timing.cpu.append(c1 - c0)
        if baseline:
            after = wall_time(baseline)
            timing.baseline.append(0.5 * (before + after))
            timing.baseline_calls.append(after)
            before = after
    return timing, answer


def wall_time(fn: Callable[[], object]) -> float:
    """Wall-clock seconds of one call of ``fn``."""
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


BLOCKS = 5
"""Repeats of a case are split into this many rounds of [solver 1 block, solver 2 block, ...]."""


def run_case(
    case: Case, solvers: dict, repeats: dict[str, int], blocks: int = BLOCKS, baselines: dict | None = None
) -> list[Run]:
    """Each solver on ``case`` in turn, in ``blocks`` rounds (so slow drifts of the machine's load hit all alike).

    Within a round a solver's calls are back to back (each between two baseline calls if
    ``baselines`` names one for the solver); a solver with fewer repeats than rounds runs
    in the first rounds only.
    """
    baselines = baselines or {}
    timings = {name: Timing() for name in solvers}
    answers: dict[str, Answer] = {}
    for b in range(blocks):
        for name, solver in solvers.items():
            count = repeats[name] * (b + 1) // blocks - repeats[name] * b // blocks
            if repeats[name] < blocks:
                count = 1 if b < repeats[name] else 0
            if count == 0:
                continue
            gc.collect()
            timing, answers[name] = time_calls(lambda s=solver: s.solve(case), count, baselines.get(name))
            timings[name].extend(timing)
    runs = [Run(case, name, timings[name], answers[name], verify(case, answers[name])) for name in solvers]
    _set_gaps(runs)
    return runs


def _set_gaps(runs: list[Run]) -> None:
    """Gap of each run's polished cost to the best polished cost among the runs of a case."""
    costs = [r.verdict.polished_cost for r in runs if r.answer.converged and r.verdict.ok]
    best = min(costs) if costs else math.nan
    for r in runs:
        c = r.verdict.polished_cost
        r.gap = (c - best) / abs(best) if math.isfinite(c) and math.isfinite(best) else math.nan


def run_cases(
    cases: list[Case], solvers: dict, repeats: dict[str, int], progress: bool = True, baselines: dict | None = None
) -> list[Run]:
    """:func:`run_case` over ``cases``."""
    runs: list[Run] = []
    for i, case in enumerate(cases):
        runs += run_case(case, solvers, repeats, baselines=baselines)
        if progress and (i + 1) % 25 == 0:
            print(f"  ... {i + 1}/{len(cases)} cases", flush=True)
    return runs


def by_solver(runs: list[Run], solver: str) -> list[Run]:
    """The runs of one solver, in their order."""
    return [r for r in runs if r.solver == solver]


def find_run(runs: list[Run], case: str, solver: str) -> Run:
    """The run of ``solver`` on the case named ``case``."""
    return next(r for r in runs if r.case.name == case and r.solver == solver)


def pooled(runs: list[Run]) -> Timing:
    """The wall and CPU times of all ``runs`` as one Timing (no block starts, no baseline)."""
    return Timing([t for r in runs for t in r.timing.samples], [t for r in runs for t in r.timing.cpu])
