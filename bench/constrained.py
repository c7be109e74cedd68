"""Constrained planning over the envelope (issues 14 and 17): the planner against CasADi + IPOPT with the same
limits, and gliding.

One process, one part after the other:

1. ``states`` seeded states of the envelope tool's default sweep
   (:class:`homotopy_guidance.envelope.SweepSpec`: 1-12 km from the threshold, any bearing and
   heading, 30-80 m/s, bank limit 30 deg, roll-rate limit 20 deg/s, initial bank within
   +-max_bank / 2, downrange 1.02-6 x the distance), each planned by the node's
   :class:`~homotopy_guidance.planner.Planner` at N = 100, each OK plan checked by
   :func:`homotopy_core.verify_path`. The worst-case linear solves of one plan are printed
   before the first plan. Per plan: status, source, stage, linear solves, wall time.
2. For ``compared`` of the OK plans (half of them with a limit active: a bank or roll rate
   within 1 % of its limit; half the others; in sample order), IPOPT on the same trapezoidal
   transcription of the same nondimensional problem, on the plan's grid, with the same bounds
   (|kappa| <= K at every node; the roll-rate bound exactly, |u| <= S (1 + tan(phi)**2) with
   tan(phi) = tan(max_bank) kappa / K), from :data:`STARTS`. IPOPT is local: its reference is
   the lowest cost over the starts that it reports solved. The cost gap is
   (J_plan - J_ipopt) / J_ipopt.
3. Gliding (issue 17): as many seeded states of the envelope tool's ``--energy`` sweep (the same
   dimensions, at the node's default glide ratio and reserve; each state's height gives its length),
   each planned by the node's planner in glide mode, the energy balance included, after part 1 in
   the same process. Its worst-case linear solves are printed first. Per plan: the wall time of
   ``Planner.plan``, one plan after the other, as the node's planning worker makes them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

import homotopy_core as hc
from homotopy_guidance.envelope import DubinsBound, Energy, EnvelopeState, Label, SweepSpec, planner_for, verify_plan
from homotopy_guidance.planner import Plan, Status

ACTIVE_SHARE = 0.99
"""A plan has a limit active when its largest |bank| or |roll rate| reaches this share of the limit."""
STARTS = ("line, right turn", "line, left turn", "line, right turn + 1", "line, left turn + 1", "the plan",
          "geometric path")
"""IPOPT's starts: the straight line on four turn branches (psi0, and one more full turn each way), the
plan itself, and the geometric flyable path of the downrange (when it exists)."""
IPOPT_TOL = 1e-8


@dataclass
class PlanRow:
    """One state's plan."""

    state: EnvelopeState
    label: Label
    shortest: float
    plan: Plan
    verified: bool | None
    """None when the plan is not OK (not checked)."""
    seconds: float
    """Wall time of ``Planner.plan``."""

    @property
    def active(self) -> bool:
        """A limit is active: the plan's bank or roll rate within 1 % of its limit."""
        if not self.plan.ok:
            return False
        bank = float(np.max(np.abs(self.plan.bank_angle))) / self.state.max_bank
        rate = float(np.max(np.abs(self.plan.bank_rate))) / self.state.max_roll_rate
        return max(bank, rate) >= ACTIVE_SHARE


@dataclass
class GlideRow:
    """One state of the glide-mode part: its plan and the wall time of ``Planner.plan``."""

    plan: Plan
    seconds: float


@dataclass
class Comparison:
    """One OK plan against IPOPT from each start (SI costs, m/s**... as the plan's ``cost``)."""

    row: PlanRow
    costs: dict[str, float] = field(default_factory=dict)
    """Cost of each start IPOPT reported solved."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Wall time of each start's IPOPT call (solved or not)."""

    @property
    def reference(self) -> float:
        return min(self.costs.values(), default=math.nan)

    @property
    def gap(self) -> float:
        """(J_plan - J_ipopt) / J_ipopt (NaN when IPOPT solved from no start)."""
        ref = self.reference
        return (self.row.plan.cost - ref) / ref if ref > 0.0 else math.nan


@dataclass
class ConstrainedRun:
    """What :func:`run_constrained` measured."""

    spec: SweepSpec
    bound: int
    """Worst-case linear solves of one plan, known before solving."""
    rows: list[PlanRow]
    comparisons: list[Comparison]
    glide_bound: int = 0
    """Worst-case linear solves of one plan gliding (part 3), known before solving."""
    glide: list[GlideRow] = field(default_factory=list)

    def labelled(self, label: Label) -> list[PlanRow]:
        return [r for r in self.rows if r.label is label]

    @property
    def solved(self) -> list[PlanRow]:
        """Plans that solved (every status but INFEASIBLE below D, which costs no solve)."""
        return [r for r in self.rows if r.plan.status is not Status.INFEASIBLE]


class IpoptLimits:
    """CasADi + IPOPT on the planner's transcription with the bank and exact roll-rate bounds, built per N."""

    def __init__(self, nodes: int, tol: float = IPOPT_TOL) -> None:
        import casadi as ca  # an optional (bench) dependency

        self.nodes = n = nodes
        w = ca.SX.sym("w", 5, n + 1)  # rows kappa, psi, x, y, u; one column per node
        p = ca.SX.sym("p", 8)  # x0, y0, psi0, rf, kappa0, K, S, tan(max_bank)
        kappa, psi, x, y, u = (w[i, :] for i in range(5))
        hh = 0.5 * p[3] / n

        def defect(state: ca.SX, rate: ca.SX) -> ca.SX:
            return state[1:] - state[:-1] - hh * (rate[:-1] + rate[1:])

        dyn = ca.vertcat(defect(kappa, u), defect(psi, kappa), defect(x, ca.cos(psi)), defect(y, ca.sin(psi)))
        ends = ca.vertcat(kappa[0] - p[4], psi[0] - p[2], x[0] - p[0], y[0] - p[1], kappa[n], psi[n], x[n], y[n])
        tan_phi = kappa / p[5] * p[7]
        rate_room = p[6] * (1.0 + tan_phi * tan_phi)
        limits = ca.vertcat(ca.vec(kappa / p[5]), ca.vec(u - rate_room), ca.vec(-u - rate_room))
        g = ca.vertcat(ends, ca.vec(dyn), limits)
        u2 = u * u
        cost = hh * (ca.sum2(u2) * 2.0 - u2[0] - u2[n]) * 0.5
        opts = {"ipopt.tol": tol, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                "ipopt.max_iter": 1000}
        self._solver = ca.nlpsol("limits", "ipopt", {"x": ca.vec(w), "p": p, "f": cost, "g": g}, opts)
        n_eq, n_kappa = int(ends.numel() + dyn.numel()), n + 1
        self._lbg = np.concatenate([np.zeros(n_eq), -np.ones(n_kappa), np.full(2 * n_kappa, -np.inf)])
        self._ubg = np.concatenate([np.zeros(n_eq), np.ones(n_kappa), np.zeros(2 * n_kappa)])

    def solve(self, problem: hc.ApproachProblem, psi0: float, start: np.ndarray) -> tuple[bool, float, float]:
        """(solved, cost, wall seconds) from ``start`` (shape (N + 1, 5)), psi0 on the start's branch."""
        lim = problem.limits
        p = [problem.x0, problem.y0, psi0, problem.rf, problem.kappa0, lim.kappa_max, lim.rate_max,
             math.tan(lim.max_bank)]
        t0 = time.perf_counter()
        sol = self._solver(x0=start.ravel(), p=p, lbg=self._lbg, ubg=self._ubg)
        seconds = time.perf_counter() - t0
        return bool(self._solver.stats()["success"]), float(sol["f"]), seconds


def line_start(problem: hc.ApproachProblem, psi0: float, nodes: int) -> np.ndarray:
    """The seed's straight line on ``nodes`` intervals (kappa from kappa0 to 0), shape (N + 1, 5)."""
    s = np.linspace(1.0, 0.0, nodes + 1)
    return np.column_stack([problem.kappa0 * s, psi0 * s, problem.x0 * s, problem.y0 * s, np.zeros(nodes + 1)])


def path_start(r: np.ndarray, arrays: tuple[np.ndarray, ...], rf: float, nodes: int) -> np.ndarray:
    """Sampled (kappa, psi, x, y, u) over arc length ``r`` resampled on ``nodes`` intervals."""
    grid = np.linspace(0.0, rf, nodes + 1)
    return np.column_stack([np.interp(grid, r, a) for a in arrays])


def starts(row: PlanRow, problem: hc.ApproachProblem) -> dict[str, tuple[float, np.ndarray]]:
    """Each of :data:`STARTS` that exists for this plan: (psi0 of its branch, start on the plan's grid)."""
    plan, n = row.plan, len(row.plan.arc_length) - 1
    dist = row.state.distance
    right, left = hc.turn_branches(problem.psi0)
    turn = 2.0 * math.pi
    out = {name: (psi0, line_start(problem, psi0, n))
           for name, psi0 in zip(STARTS[:4], (right, left, right + turn, left - turn), strict=True)}
    psi = plan.heading - plan.heading[-1]
    out["the plan"] = (float(psi[0]), path_start(plan.arc_length / dist, (
        plan.curvature * dist, psi, plan.x / dist, plan.y / dist, plan.curvature_rate * dist**2), problem.rf, n))
    lim = problem.limits
    path = hc.flyable_path(problem.x0, problem.y0, problem.psi0, problem.kappa0, problem.rf, lim.kappa_max,
                           lim.rate_max, n)
    if path.ok:
        shift = path.psi[-1]
        out["geometric path"] = (float(path.psi[0] - shift), path_start(path.s, (
            path.kappa, path.psi - shift, path.x, path.y, path.u), problem.rf, n))
    return out


def timed_plan(state: EnvelopeState) -> tuple[Plan, float]:
    """The node's plan of ``state`` (its downrange given, or gliding with an energy setting) and the wall
    time of ``Planner.plan`` [s]."""
    planner, sample = state.planner(), state.sample()
    t0 = time.perf_counter()
    plan = planner.plan(sample, downrange=state.downrange if state.energy is None else 0.0)
    return plan, time.perf_counter() - t0


def plan_rows(spec: SweepSpec, progress: Callable[[int], None]) -> list[PlanRow]:
    """Plan and check every state of ``spec`` in this process."""
    bound, rows = DubinsBound(), []
    for i in range(spec.states):
        state = spec.state(i)
        labelled = bound.label(state)
        plan, seconds = timed_plan(state)
        verified = verify_plan(plan, state).ok if plan.ok else None
        rows.append(PlanRow(state, labelled.label, labelled.shortest, plan, verified, seconds))
        progress(i + 1)
    return rows


def glide_rows(spec: SweepSpec, progress: Callable[[int], None]) -> list[GlideRow]:
    """Plan every state of ``spec`` (an ``--energy`` sweep) gliding, in this process."""
    rows = []
    for i in range(spec.states):
        rows.append(GlideRow(*timed_plan(spec.state(i))))
        progress(i + 1)
    return rows


def compared_rows(rows: list[PlanRow], count: int) -> list[PlanRow]:
    """``count`` OK plans: half with a limit active, the rest without, in sample order."""
    ok = [r for r in rows if r.plan.ok and r.verified]
    active = [r for r in ok if r.active][: (count + 1) // 2]
    others = [r for r in ok if not r.active][: count - len(active)]
    return active + others


def compare(rows: list[PlanRow], progress: Callable[[int], None]) -> list[Comparison]:
    """IPOPT from every start on each row's problem (one nlpsol per grid size)."""
    solvers: dict[int, IpoptLimits] = {}
    out = []
    for i, row in enumerate(rows):
        planner = planner_for(row.state.max_bank, row.state.max_roll_rate)
        problem = planner.problem(row.state.sample(), row.state.downrange)
        n = len(row.plan.arc_length) - 1
        ipopt = solvers.setdefault(n, IpoptLimits(n))
        scale = hc.Scaling(row.state.distance)
        comparison = Comparison(row)
        for name, (psi0, start) in starts(row, problem).items():
            solved, cost, seconds = ipopt.solve(problem, psi0, start)
            comparison.seconds[name] = seconds
            if solved:
                comparison.costs[name] = scale.cost_to_si(cost)
        out.append(comparison)
        progress(i + 1)
    return out


def run_constrained(states: int, compared: int, seed: int = 1) -> ConstrainedRun:
    """Parts 1 and 2 of the module docstring, printing the bound first and progress as it goes."""
    spec = SweepSpec(seed=seed, states=states)
    first = spec.state(0)
    planner = planner_for(first.max_bank, first.max_roll_rate)
    planner.warm_up()
    bound = hc.plan_bound(planner.options, planner.cfg.turn, warm=False)
    print(f"constrained planning: worst-case linear solves per plan (known before solving): {bound}", flush=True)
    rows = plan_rows(spec, _progress("plans", states))
    gliding = replace(spec, energy=Energy())
    glide_bound = gliding.state(0).planner().solve_bound(warm=False)
    print(f"gliding: worst-case linear solves per plan (known before solving): {glide_bound}", flush=True)
    glide = glide_rows(gliding, _progress("plans gliding", states))
    chosen = compared_rows(rows, compared)
    return ConstrainedRun(spec, bound, rows, compare(chosen, _progress("IPOPT comparisons", len(chosen))),
                          glide_bound, glide)


def _progress(what: str, total: int) -> Callable[[int], None]:
    step = max(total // 4, 1)

    def report(done: int) -> None:
        if done % step == 0 or done == total:
            print(f"  {what}: {done} / {total}", flush=True)

    return report
