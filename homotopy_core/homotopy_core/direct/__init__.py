"""The paper's second example: the direct homotopy with constraints (section 5) and its launch problem.

Seiya Ueno, "Numerical Methods for Trajectory Optimization of Aircraft", Eq. 28-30:
:mod:`.method` (STEP-1 onto the constraint set, STEP-2 along it to the fold of A A^T) and
:mod:`.launch` (the launch problem it is shown on). Not part of the on-board path.
"""

from .launch import LaunchResult, linear_tangent_optimum, solve_launch
from .method import DirectOptions, DirectResult, solve_direct

__all__ = ["DirectOptions", "DirectResult", "LaunchResult", "linear_tangent_optimum", "solve_direct", "solve_launch"]
