"""Timing harness: every solver on every case, one after another in this process, repeated."""

from __future__ import annotations

import gc
import math
import resource
import time
from collections.abc import Callable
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
    """CPU time of this process per call: excludes time the shared machine ran other jobs."""
    preempted: list[bool] = field(default_factory=list)
    """Whether the thread was involuntarily switched out during the call."""
    block_start: list[bool] = field(default_factory=list)
    """Whether the call was the first of its block (right after the other solvers ran)."""

    def _subset(self, keep: list[int]) -> Timing:
        pick = [self.samples[i] for i in keep], [self.cpu[i] for i in keep]
        return Timing(*pick, [self.preempted[i] for i in keep], [self.block_start[i] for i in keep])

    @property
    def undisturbed(self) -> Timing:
        """The calls during which the scheduler never switched this thread out."""
        return self._subset([i for i, p in enumerate(self.preempted) if not p])

    @property
    def within_blocks(self) -> Timing:
        """The calls that were not the first of their block (caches warm from the same solver)."""
        return self._subset([i for i, first in enumerate(self.block_start) if not first])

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
        """p99 / median of the CPU times (the solver's own variability)."""
        if not self.cpu:
            return math.nan
        return float(np.percentile(self.cpu, 99) / np.median(self.cpu))

    @property
    def n(self) -> int:
        return len(self.samples)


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


def time_calls(fn: Callable[[], Answer], repeats: int) -> tuple[Timing, Answer]:
    """Call ``fn`` ``repeats`` times; wall and CPU clocks and preemptions around each call only (GC left on)."""
    timing = Timing()
    answer = None
    for _ in range(repeats):
        s0 = _preemptions()
        c0, t0 = time.process_time(), time.perf_counter()
        answer = fn()
        t1, c1 = time.perf_counter(), time.process_time()
        timing.preempted.append(_preemptions() > s0)
        timing.block_start.append(not timing.samples)
        timing.samples.append(t1 - t0)
        timing.cpu.append(c1 - c0)
    return timing, answer


_RUSAGE = getattr(resource, "RUSAGE_THREAD", resource.RUSAGE_SELF)


def _preemptions() -> int:
    """Involuntary context switches of this thread so far (the scheduler ran something else)."""
    return resource.getrusage(_RUSAGE).ru_nivcsw


BLOCKS = 5
"""Repeats of a case are split into this many rounds of [solver 1 block, solver 2 block, ...]."""


def run_case(case: Case, solvers: dict, repeats: dict[str, int], blocks: int = BLOCKS) -> list[Run]:
    """Each solver on ``case`` in turn, in ``blocks`` rounds (so slow drifts of the machine's load hit all alike).

    Within a round a solver's calls are back to back; a solver with fewer repeats than
    rounds runs in the first rounds only.
    """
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
            timing, answers[name] = time_calls(lambda s=solver: s.solve(case), count)
            timings[name].samples += timing.samples
            timings[name].cpu += timing.cpu
            timings[name].preempted += timing.preempted
            timings[name].block_start += timing.block_start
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


def run_cases(cases: list[Case], solvers: dict, repeats: dict[str, int], progress: bool = True) -> list[Run]:
    """:func:`run_case` over ``cases``."""
    runs: list[Run] = []
    for i, case in enumerate(cases):
        runs += run_case(case, solvers, repeats)
        if progress and (i + 1) % 25 == 0:
            print(f"  ... {i + 1}/{len(cases)} cases", flush=True)
    return runs
