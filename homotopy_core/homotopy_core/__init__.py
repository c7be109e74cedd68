"""homotopy_core: fixed-cost homotopy solvers for emergency-approach path optimisation.

The methods of Seiya Ueno, "Numerical Methods for Trajectory Optimization of Aircraft": the
indirect homotopy method on the approach problem (sections 3-4) with the planning around it,
which is what runs on board (:mod:`homotopy_core.approach`), and the direct method on the launch
problem (section 5, :mod:`homotopy_core.direct`); the numpy references the tests check the
compiled solver against (:mod:`homotopy_core.reference`). Shared: the statuses and the result
base (:mod:`.result`), SI <-> nondimensional (:mod:`.scaling`). No ROS import anywhere in this package.
"""

from .approach.dubins import radius_for, shortest_length
from .approach.geometric import GeometricPath, flyable_path
from .approach.homotopy import (
    TurnPair,
    guess_heading,
    linear_solve_count,
    regrid_guess,
    solve,
    solve_approach,
    solve_both_turns,
    straight_line_guess,
    turn_branches,
)
from .approach.limits import BarrierOptions, Limits
from .approach.options import HomotopyOptions
from .approach.planning import (
    GEOMETRIC_TURN,
    LIMITS_INSIDE,
    Candidate,
    PlanOptions,
    PlanOutcome,
    plan,
    plan_bound,
    plan_with_limits,
    plan_with_limits_bound,
    resize,
    resize_bound,
)
from .approach.problem import ApproachProblem
from .approach.verify import Verification, verify_path
from .direct import DirectOptions, DirectResult, LaunchResult, linear_tangent_optimum, solve_direct, solve_launch
from .result import ApproachResult, SolveResult, SolveStatus
from .scaling import STANDARD_GRAVITY, Scaling, bank_angle, bank_rate, curvature_from_bank, max_curvature

__all__ = [
    "STANDARD_GRAVITY",
    "ApproachProblem",
    "ApproachResult",
    "BarrierOptions",
    "Candidate",
    "GEOMETRIC_TURN",
    "LIMITS_INSIDE",
    "GeometricPath",
    "Limits",
    "PlanOptions",
    "PlanOutcome",
    "Verification",
    "DirectOptions",
    "DirectResult",
    "LaunchResult",
    "HomotopyOptions",
    "Scaling",
    "SolveResult",
    "SolveStatus",
    "TurnPair",
    "bank_angle",
    "flyable_path",
    "bank_rate",
    "curvature_from_bank",
    "guess_heading",
    "linear_solve_count",
    "linear_tangent_optimum",
    "max_curvature",
    "plan",
    "plan_bound",
    "plan_with_limits",
    "plan_with_limits_bound",
    "resize",
    "resize_bound",
    "radius_for",
    "regrid_guess",
    "solve",
    "solve_approach",
    "solve_both_turns",
    "solve_direct",
    "solve_launch",
    "shortest_length",
    "straight_line_guess",
    "turn_branches",
    "verify_path",
    "warm_up",
]


WARM_UP_LIMITED = (-0.5467, -0.8373, 0.5378, 2.6786, -0.9036, Limits(4.4277, 253.05, 0.43633))
"""(x0, y0, psi0, rf, kappa0, limits) of a state whose plan reaches the limits-inside stage (an energy-aware
envelope state, 25 deg planning bank, 20 deg/s): :func:`warm_up` plans it, so that the barrier's kernels
are loaded before real use (their first call otherwise took ~80 ms in a sweep's worker)."""


def warm_up(nodes: int = 100) -> None:
    """Compile the kernels and touch every code path once (call before real-time use).

    One solve from the straight line and one warm-started from it (its own compiled entry), then one
    :func:`plan` that reaches the limits-inside stage (the barrier's kernels, the fine grid's refinement
    and the geometric start path).
    """
    problem, options = ApproachProblem(-1.0, -0.5, 2.0, 2.0, nodes), HomotopyOptions(steps=1, newton_steps=1)
    solve(problem, options, guess=solve(problem, options))
    x0, y0, psi0, rf, kappa0, limits = WARM_UP_LIMITED
    plan(ApproachProblem(x0, y0, psi0, rf, nodes, kappa0, limits))
