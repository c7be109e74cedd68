"""One approach plan within the limits, at a cost bounded before solving (nondimensional).

A plan is the lowest-cost path within the bank and roll-rate limits among those the solver
finds. :func:`plan` tries, in a fixed order, and stops once a stage gave a path within the
limits:

1. **The bound D.** The Dubins length with the limits' turn radius (:mod:`homotopy_core.approach.dubins`)
   is a lower bound on the length of every flyable path: a downrange below it is INFEASIBLE
   at once, with D, and costs no solve.
2. **The seed's homotopy** on the two turn branches of the heading (psi0 in [0, 2 pi), a right
   turn, and in [-2 pi, 0), a left turn; seed Fig. 3), the limits checked afterwards; and, when
   the downrange has room beyond D for a whole turn of the smallest radius, on the branches
   with one extra turn each way (psi0 + 2 pi, psi0 - 2 pi), and two when :data:`TWO_TURNS_FIT`
   turns fit. A long downrange is flown cheapest with whole turns (a circle costs no curvature
   rate), and the straight line of one branch does not find them. First, the branch that
   continues the plan in force (``previous``: the one within pi of the heading the re-gridded
   plan starts with, :func:`guess_heading`) starts from it, with the limits inside if they were
   inside for it; the other branches are then solved from the straight line, in the order of
   :func:`cost_lower_bound`, and a branch whose bound is above the cost of a path found within
   the limits is not solved (it cannot be cheaper).
3. **The limits inside the optimisation** (:mod:`homotopy_core.approach.limits`: a bank barrier and a
   saturated input), from a flyable path: the geometric path of the downrange
   (:func:`homotopy_core.approach.geometric.flyable_path`, built a little inside the limits, so that it
   is inside the barrier's domain) as the start of one solve with the limits inside. Where the
   seed's optimum exceeds the limits, the straight line is far from every flyable path; from a
   flyable one the homotopy finds the constrained optimum nearby. (Measured over the envelope:
   the same solve from the straight line plans no state that this one does not.)

A candidate within the limits whose nodes do not resolve its turns (:func:`chord_shortfall`
above :data:`RESOLUTION`: a trapezoid step's chord is ``cos(dpsi / 2)`` of its arc, and the
verification refuses a polyline much shorter than the downrange) is refined on ``fine_factor``
times the nodes: a warm start from itself, one RK4 step and the Newton corrector.

The work is bounded: :func:`plan_bound` is the most linear solves of one plan, whatever the
data, and each :class:`PlanOutcome` reports what it used; both count a solve on ``k`` times the
nodes as ``k`` solves (its cost), and the bound holds a refinement for every branch. The
geometric path of stage 3 is a few closed-form words and one root search, no linear solve. A
stage's solves are the same for the same data, so the same input gives the same iterates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..result import ApproachResult, SingularSystemError, SolveStatus
from .costate import estimate_costates
from .dubins import shortest_length
from .geometric import GeometricPath, flyable_path
from .homotopy import TWO_PI, guess_heading, solve, solve_bound, turn_branches
from .layout import KAPPA, PSI, X, Y, n_unknowns, split
from .limits import BarrierOptions
from .options import HomotopyOptions
from .problem import ApproachProblem

TURNS = ("auto", "left", "right")
"""Which turn directions a plan may take (the node's ``turn`` parameter)."""
GEOMETRIC_TURN = {"auto": 0, "left": 1, "right": -1}
""":func:`homotopy_core.approach.geometric.flyable_path`'s ``turn`` for each of :data:`TURNS`."""
HOMOTOPY, LIMITS_INSIDE = "homotopy", "limits inside"
"""The stages of a candidate (module docstring: 2, 3)."""
EXTRA_TURNS = 2
"""Most extra whole turns of a branch (module docstring: stage 2)."""
TWO_TURNS_FIT = 8.0
"""Turns of the smallest radius that fit beyond D from which stage 2 also solves the branches with two
extra turns (measured over the envelope: below it the cheapest path has at most one)."""
BOUND_MARGIN = 1e-2
"""Relative margin of :func:`cost_lower_bound` for the discretisation (the trapezoidal cost of N
intervals is within O(h**2) of the continuous one)."""
RESOLUTION = 2e-3
"""Largest :func:`chord_shortfall` of a candidate on the problem's nodes; above it, it is refined on
``fine_factor`` times them (the verification allows 5e-3 of the length)."""
RESIZE_RETRY_STEPS = 4
"""RK4 steps of :func:`resize`'s second try (measured in glide mode over the envelope: one step loses
a barrier solution when the energy balance first moves its length by ~5 %; four steps keep it in 5 of 6
such plans, at ~0.5 ms, where planning the length again cold takes ~2.7 ms)."""
INSIDE_LIMITS = 0.97
"""Stage 3 builds its start this fraction inside the bank and roll-rate limits (in the barrier's domain)."""
START_INSIDE = 1.0 - 1e-6
"""With the limits inside, an initial curvature at the bank limit starts this fraction of it (the barrier is
infinite at the limit)."""


@dataclass(frozen=True)
class PlanOptions:
    """Method options of :func:`plan` (the problem is the ApproachProblem with its limits).

    Parameters
    ----------
    homotopy : HomotopyOptions
        Options of the solves of stage 2.
    barrier : BarrierOptions
        How the limits enter the conditions in stage 3.
    limits_homotopy : HomotopyOptions
        Options of the stage-3 solve (its RK4 steps are the step control's nominal ones).
    extra_branches : bool
        The branches with extra whole turns when the downrange allows them (stage 2).
    fine_factor : int
        A candidate whose grid does not resolve its turns (:data:`RESOLUTION`) is refined on
        this many times the problem's nodes (1: never).
    refine : HomotopyOptions
        Options of that refinement (a warm start: one RK4 step, then the Newton corrector), and of
        :func:`resize`.
    limits_inside : bool
        Stage 3.
    resize_retry : HomotopyOptions
        A :func:`resize` whose warm start with ``refine`` does not converge is solved once more
        with these (more RK4 steps: a barrier solution moved by a few percent of its length).
    """

    homotopy: HomotopyOptions = field(default_factory=HomotopyOptions)
    barrier: BarrierOptions = field(default_factory=BarrierOptions)
    limits_homotopy: HomotopyOptions = field(default_factory=HomotopyOptions)
    extra_branches: bool = True
    fine_factor: int = 2
    refine: HomotopyOptions = field(default_factory=lambda: HomotopyOptions(steps=1))
    limits_inside: bool = True
    resize_retry: HomotopyOptions = field(default_factory=lambda: HomotopyOptions(steps=RESIZE_RETRY_STEPS))

    def __post_init__(self) -> None:
        if not (isinstance(self.fine_factor, int) and self.fine_factor >= 1):
            raise ValueError(f"fine_factor must be an integer >= 1, got {self.fine_factor!r}")


@dataclass(frozen=True)
class Candidate:
    """One solved branch."""

    result: ApproachResult
    stage: str
    """HOMOTOPY (stage 2) or LIMITS_INSIDE (3)."""
    violation: str
    """Why the converged path exceeds the limits ('' within them; the solver's message if not converged)."""

    @property
    def within_limits(self) -> bool:
        return self.result.converged and not self.violation


@dataclass(frozen=True)
class PlanOutcome:
    """What :func:`plan` found: the candidates, the bound D, the work."""

    status: SolveStatus
    """SUCCESS when a candidate is within the limits; INFEASIBLE below D; INVALID_INPUT; else
    the best failure (NOT_CONVERGED when some branch converged beyond the limits)."""
    message: str
    shortest: float
    """D, in the problem's length unit (NaN for invalid input)."""
    candidates: tuple[Candidate, ...] = ()
    """Within the limits first, by cost; then the others, converged first."""
    linear_solves: int = 0
    linear_solve_bound: int = 0
    flyable: GeometricPath | None = None
    """The geometric path stage 3 built (a little inside the limits, in the problem's units), if it did."""

    @property
    def best(self) -> Candidate | None:
        """The lowest-cost candidate within the limits, or None."""
        return self.candidates[0] if self.candidates and self.candidates[0].within_limits else None


def plan_bound(options: PlanOptions, turn: str = "auto", warm: bool = True) -> int:
    """Most linear solves of one :func:`plan`, known before solving (``warm``: with a plan in force)."""
    sides = 2 if turn == "auto" else 1
    branches = sides * (1 + (EXTRA_TURNS if options.extra_branches else 0))
    fine = options.fine_factor if options.fine_factor > 1 else 0
    one = solve_bound(options.homotopy) + fine * solve_bound(options.refine)
    constrained = plan_with_limits_bound(options)
    warm_start = max(one, constrained) if warm else 0
    return branches * one + int(options.limits_inside) * constrained + warm_start


def plan_with_limits_bound(options: PlanOptions) -> int:
    """Most linear solves of one :func:`plan_with_limits` (its refinement included)."""
    fine = options.fine_factor if options.fine_factor > 1 else 0
    return solve_bound(options.limits_homotopy, options.barrier) + fine * solve_bound(options.refine, options.barrier)


def resize_bound(options: PlanOptions) -> int:
    """Most linear solves of one :func:`resize` (its second try and a refinement of its answer included)."""
    fine = options.fine_factor if options.fine_factor > 1 else 0

    def one(method: HomotopyOptions) -> int:
        return max(solve_bound(method), solve_bound(method, options.barrier))

    return max(fine, 1) * (one(options.refine) + one(options.resize_retry)) + fine * one(options.refine)


def resize(problem: ApproachProblem, previous: Candidate, options: PlanOptions | None = None, *,
           previous_scale: float = 1.0, record: bool = False) -> PlanOutcome:
    """``previous``'s path solved again for ``problem``: the same start, another downrange.

    A warm start from it on the branch it continues and on its grid, with the limits inside if
    they were inside for it, by ``options.refine`` (one RK4 step and the Newton corrector), and if
    that does not converge, once more by ``options.resize_retry``: a small change of the downrange
    (an energy balance, :mod:`homotopy_guidance.energy`) costs :func:`resize_bound` linear solves at
    most. INFEASIBLE below D; otherwise the one candidate.
    """
    options = options or PlanOptions()
    bound = resize_bound(options)
    d, refused = _screen(problem, "auto", bound)
    if refused is not None:
        return refused
    work = _Work(problem, options, record)
    prev = previous.result
    branch_psi0 = continued_branch(problem.psi0, guess_heading(prev, problem.rf, previous_scale), "auto")
    barrier = options.barrier if previous.stage == LIMITS_INSIDE else None
    fine = max(1, (len(prev.r) - 1) // problem.nodes)
    branch = _branch(problem, branch_psi0, fine)
    if barrier is not None:
        branch = _limited_start(branch)
    result = work.solve(branch, options.refine, guess=prev, guess_length_scale=previous_scale, barrier=barrier)
    if not result.converged:
        work.count(result)
        result = work.solve(branch, options.resize_retry, guess=prev, guess_length_scale=previous_scale,
                            barrier=barrier)
    work.add(result, previous.stage, barrier)
    return _outcome(work, d, bound)


def turns_that_fit(problem: ApproachProblem, shortest: float) -> float:
    """Whole turns of the smallest radius the downrange has room for beyond D."""
    return (problem.rf - shortest) / (TWO_PI * problem.limits.radius)


def extra_branches(psi0: float, turns_fit: float, turn: str) -> list[float]:
    """The headings with extra whole turns each way (module docstring: one when it fits, and two
    when :data:`TWO_TURNS_FIT` turns fit)."""
    right, left = turn_branches(psi0)
    branches = []
    for k in range(1, EXTRA_TURNS + 1):
        if turns_fit >= (1.0 if k == 1 else TWO_TURNS_FIT):
            branches += {"auto": [right + TWO_PI * k, left - TWO_PI * k], "right": [right + TWO_PI * k],
                         "left": [left - TWO_PI * k]}[turn]
    return branches


def cost_lower_bound(psi0: float, kappa0: float, rf: float) -> float:
    """A lower bound on the cost of every path of branch ``psi0`` (the heading to turn through).

    The position conditions left out, the least ``J = int u**2 / 2`` that turns the heading from
    psi0 to 0 (``int kappa = -psi0``) over rF from kappa0 to kappa(rF) = 0: with
    ``kappa = kappa0 (1 - r/rF) + eta``, ``eta(0) = eta(rF) = 0``, the optimum eta is a parabola and::

        J >= kappa0**2 / (2 rF) + 6 (psi0 + kappa0 rF / 2)**2 / rF**3

    A branch whose bound is above the cost of a path already within the limits is not solved.
    """
    return kappa0**2 / (2.0 * rf) + 6.0 * (psi0 + 0.5 * kappa0 * rf) ** 2 / rf**3


def chord_shortfall(result: ApproachResult) -> float:
    """How much shorter than its length the polyline of a path's nodes is, relative (0 when straight).

    A trapezoid step's chord is ``cos(dpsi / 2)`` of its arc, ``dpsi`` the heading change over it.
    """
    h = result.r[1] - result.r[0]
    return 1.0 - float(np.sum(np.cos(0.5 * np.diff(result.psi)))) * h / result.r[-1]


def base_branches(psi0: float, turn: str) -> list[float]:
    """The stage-2 headings: psi0's right-turn and left-turn branches (one of them for a given turn)."""
    right, left = turn_branches(psi0)
    return {"auto": [right, left], "right": [right], "left": [left]}[turn]


class _Work:
    """The candidates and linear solves of one plan so far (a solve on k times the nodes counts k)."""

    def __init__(self, problem: ApproachProblem, options: PlanOptions, record: bool = False) -> None:
        self.problem, self.options, self.record = problem, options, record
        self.candidates: list[Candidate] = []
        self.solves = 0
        self.flyable: GeometricPath | None = None

    def solve(self, problem: ApproachProblem, options: HomotopyOptions, **kwargs: object) -> ApproachResult:
        """:func:`homotopy_core.solve`, recording the alpha path if the plan does."""
        return solve(problem, options, record=self.record, **kwargs)

    def count(self, result: ApproachResult) -> None:
        self.solves += result.linear_solves * (len(result.r) - 1) // self.problem.nodes

    def add(self, result: ApproachResult, stage: str, barrier: BarrierOptions | None = None) -> None:
        """A solved branch as a candidate; one within the limits that its grid does not resolve
        (:data:`RESOLUTION`) refined first on ``fine_factor`` times the nodes, from itself."""
        violation = self.problem.limits.violation(result.kappa, result.u) if result.converged else result.message
        fine = self.options.fine_factor
        if (not violation and fine > 1 and len(result.r) - 1 == self.problem.nodes
                and chord_shortfall(result) > RESOLUTION):
            self.count(result)
            branch = _branch(self.problem, float(result.psi[0]), fine, float(result.kappa[0]))
            result = self.solve(branch, self.options.refine, guess=result, barrier=barrier)
            violation = self.problem.limits.violation(result.kappa, result.u) if result.converged else result.message
        self.count(result)
        self.candidates.append(Candidate(result, stage, violation))

    def found(self) -> bool:
        return any(c.within_limits for c in self.candidates)

    def best_cost(self) -> float:
        """The lowest cost within the limits so far (inf if none)."""
        return min((c.result.cost for c in self.candidates if c.within_limits), default=math.inf)


def plan(problem: ApproachProblem, options: PlanOptions | None = None, *, turn: str = "auto",
         previous: Candidate | None = None, previous_scale: float = 1.0, record: bool = False) -> PlanOutcome:
    """Plan from ``problem`` (its psi0 on any branch, its ``limits`` set) within the limits.

    Parameters
    ----------
    problem : ApproachProblem
        With ``limits``; ``psi0`` is reduced to its branches here.
    options : PlanOptions, optional
    turn : {"auto", "left", "right"}
    previous : Candidate, optional
        The plan in force, to warm-start the branch it continues (module docstring).
    previous_scale : float
        Its length unit in this problem's units.
    record : bool
        Keep every candidate's path at each accepted RK4 step (``candidate.result.history``).

    Returns
    -------
    PlanOutcome
        Never raises for numerical trouble or bad data.
    """
    options = options or PlanOptions()
    bound = plan_bound(options, turn if turn in TURNS else "auto", previous is not None)
    d, refused = _screen(problem, turn, bound)
    if refused is not None:
        return refused
    work = _Work(problem, options, record)
    loops = extra_branches(problem.psi0, turns_that_fit(problem, d), turn) if options.extra_branches else []
    _solve_base(work, turn, previous, previous_scale, loops)
    if not work.found() and options.limits_inside:
        _solve_with_limits(work, turn)
    return _outcome(work, d, bound)


def plan_with_limits(problem: ApproachProblem, options: PlanOptions | None = None, *, turn: str = "auto",
                     record: bool = False) -> PlanOutcome:
    """Stage 3 of :func:`plan` alone (module docstring): the limits inside, from the geometric path.

    For a problem next to one whose best candidate came from stage 3: there stage 2 gave no path
    within the limits, and a little shorter (an energy balance, which shortens the path by what its
    turns cost) it will not either. Parameters and result as :func:`plan`'s; INFEASIBLE below D;
    its linear solves are at most :func:`plan_with_limits_bound`.
    """
    options = options or PlanOptions()
    bound = plan_with_limits_bound(options)
    d, refused = _screen(problem, turn, bound)
    if refused is not None:
        return refused
    work = _Work(problem, options, record)
    _solve_with_limits(work, turn)
    return _outcome(work, d, bound)


def _screen(problem: ApproachProblem, turn: str, bound: int) -> tuple[float, PlanOutcome | None]:
    """D, and the outcome without a solve if there is one: INVALID_INPUT for bad data, INFEASIBLE below D."""
    reason = _invalid(problem, turn)
    if reason:
        return math.nan, PlanOutcome(SolveStatus.INVALID_INPUT, f"invalid problem data: {reason}", math.nan,
                                     linear_solve_bound=bound)
    d = shortest_length(problem.x0, problem.y0, problem.psi0, problem.limits.radius)
    if problem.rf < d:
        return d, PlanOutcome(SolveStatus.INFEASIBLE, f"shortest flyable path D = {d:.6g} > downrange "
                              f"{problem.rf:.6g}", d, linear_solve_bound=bound)
    return d, None


def _invalid(problem: ApproachProblem, turn: str) -> str:
    if turn not in TURNS:
        return f"turn must be one of {TURNS}, got {turn!r}"
    if problem.limits is None:
        return "a plan needs the problem's limits"
    return problem.invalid_reason() or problem.limits.invalid_reason()


def _branch(problem: ApproachProblem, psi0: float, fine: int = 1, kappa0: float | None = None) -> ApproachProblem:
    """The problem on heading branch ``psi0``, on ``fine`` times its nodes (and another initial curvature)."""
    return ApproachProblem(problem.x0, problem.y0, psi0, problem.rf, problem.nodes * fine,
                           problem.kappa0 if kappa0 is None else kappa0, problem.limits)


def continued_branch(psi0: float, heading: float, turn: str) -> float:
    """The 2 pi branch of psi0 within pi of ``heading`` (NaN if none, or if it turns the wrong way)."""
    right, _ = turn_branches(psi0)
    branch = right + TWO_PI * round((heading - right) / TWO_PI) if math.isfinite(heading) else math.nan
    if (turn == "right" and not branch >= 0.0) or (turn == "left" and not branch < 0.0):
        return math.nan
    return branch


def _solve_base(work: _Work, turn: str, previous: Candidate | None, scale: float, loops: list[float]) -> None:
    """Stage 2 (module docstring): the continued branch warm, then the base branches and those with one
    more turn (``loops``) that it did not give."""
    p, options, warm_branch = work.problem, work.options, math.nan
    if previous is not None:
        warm_branch = continued_branch(p.psi0, guess_heading(previous.result, p.rf, scale), turn)
    if math.isfinite(warm_branch):
        barrier = options.barrier if previous.stage == LIMITS_INSIDE else None
        branch = _limited_start(_branch(p, warm_branch)) if barrier else _branch(p, warm_branch)
        method = options.limits_homotopy if barrier else options.homotopy
        warm = work.solve(branch, method, guess=previous.result, guess_length_scale=scale, barrier=barrier)
        if warm.converged:
            work.add(warm, previous.stage, barrier)
        else:
            work.count(warm)
            warm_branch = math.nan
    branches = sorted((b for b in base_branches(p.psi0, turn) + loops if b != warm_branch),
                      key=lambda b: cost_lower_bound(b, p.kappa0, p.rf))
    for psi0 in branches:
        if cost_lower_bound(psi0, p.kappa0, p.rf) * (1.0 - BOUND_MARGIN) < work.best_cost():
            work.add(work.solve(_branch(p, psi0), options.homotopy), HOMOTOPY)


def _solve_with_limits(work: _Work, turn: str) -> None:
    """Stage 3: the geometric path a little inside the limits as the start of a solve with the limits inside."""
    p, limits, options = work.problem, work.problem.limits, work.options
    kappa0 = min(max(p.kappa0, -INSIDE_LIMITS * limits.kappa_max), INSIDE_LIMITS * limits.kappa_max)
    path = flyable_path(p.x0, p.y0, p.psi0, kappa0, p.rf, INSIDE_LIMITS * limits.kappa_max,
                        INSIDE_LIMITS * limits.rate_max, p.nodes, turn=GEOMETRIC_TURN[turn])
    if not path.ok:
        return
    work.flyable = path
    psi0 = p.psi0 - path.psi[-1]  # the path's own branch: it ends at heading 0
    branch = ApproachProblem(p.x0, p.y0, psi0, p.rf, p.nodes, kappa0, limits)
    try:
        guess = estimate_costates(path_iterate(path, p.nodes, psi0 - p.psi0), branch)
    except SingularSystemError:
        return
    work.add(work.solve(branch, options.limits_homotopy, guess=guess, barrier=options.barrier), LIMITS_INSIDE,
             options.barrier)


def path_iterate(path: GeometricPath, nodes: int, heading_shift: float) -> np.ndarray:
    """The states of a sampled path as an iterate z on ``nodes`` intervals (costates zero), headings shifted."""
    z = np.zeros(n_unknowns(nodes))
    zn, _ = split(z, nodes)
    zn[:, KAPPA], zn[:, PSI], zn[:, X], zn[:, Y] = path.kappa, path.psi + heading_shift, path.x, path.y
    return z


def _limited_start(problem: ApproachProblem) -> ApproachProblem:
    """The problem with its initial curvature strictly inside the bank barrier (an aircraft at the limit)."""
    k = START_INSIDE * problem.limits.kappa_max
    kappa0 = min(max(problem.kappa0, -k), k)
    return ApproachProblem(problem.x0, problem.y0, problem.psi0, problem.rf, problem.nodes, kappa0, problem.limits)


def _outcome(work: _Work, d: float, bound: int) -> PlanOutcome:
    ranked = sorted(work.candidates, key=lambda c: (not c.within_limits, not c.result.converged,
                                                    c.result.cost if c.result.converged else math.inf))
    best = ranked[0] if ranked else None
    if best is not None and best.within_limits:
        status, message = SolveStatus.SUCCESS, "converged within the limits"
    elif any(c.result.converged for c in ranked):
        status, message = SolveStatus.NOT_CONVERGED, f"no path within the limits: {best.violation}"
    else:
        status = best.result.status if best is not None else SolveStatus.NOT_CONVERGED
        message = best.result.message if best is not None else "nothing solved"
    return PlanOutcome(status, message, d, tuple(ranked), work.solves, bound, work.flyable)
