"""homotopy_core: fixed-cost homotopy solvers for emergency-approach path optimisation.

The seed paper's methods (Ueno, "Numerical Methods for Trajectory Optimization of
Aircraft"): the indirect homotopy method on the approach problem (sections 3-4) and the
direct method on the launch problem (section 5). No ROS import anywhere in this package.
"""

from .approach import (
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
from .direct import DirectOptions, DirectResult, solve_direct
from .homotopy import HomotopyOptions
from .launch import LaunchResult, linear_tangent_optimum, solve_launch
from .problem import ApproachProblem
from .result import ApproachResult, SolveStatus
from .scaling import STANDARD_GRAVITY, Scaling, bank_angle, bank_rate, curvature_from_bank, max_curvature

__all__ = [
    "STANDARD_GRAVITY",
    "ApproachProblem",
    "ApproachResult",
    "DirectOptions",
    "DirectResult",
    "LaunchResult",
    "HomotopyOptions",
    "Scaling",
    "SolveStatus",
    "TurnPair",
    "bank_angle",
    "bank_rate",
    "curvature_from_bank",
    "guess_heading",
    "linear_solve_count",
    "linear_tangent_optimum",
    "max_curvature",
    "regrid_guess",
    "solve",
    "solve_approach",
    "solve_both_turns",
    "solve_direct",
    "solve_launch",
    "straight_line_guess",
    "turn_branches",
    "warm_up",
]


def warm_up(nodes: int = 100) -> None:
    """Compile the kernels and touch every code path once (call before real-time use).

    One solve from the straight line and one warm-started from it (its own compiled entry).
    """
    problem, options = ApproachProblem(-1.0, -0.5, 2.0, 2.0, nodes), HomotopyOptions(steps=1, newton_steps=1)
    solve(problem, options, guess=solve(problem, options))
