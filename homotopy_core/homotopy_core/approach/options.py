"""Method options of the approach homotopy: fixed-step continuation (the paper's Eq. 12-15) with RK4.

With g(xi) = f(xi) - f(xi0) (Eq. 14) the homotopy F = alpha f + (1 - alpha) g has the
solution path (Eq. 15)::

    d xi / d alpha = -(df/dxi)^-1 f(xi0),     xi(0) = xi0,   f(xi(1)) = 0.

Integrating it from alpha = 0 to 1 with ``steps`` fixed RK4 steps, then taking Newton
corrections until the residual is below ``tol`` or ``newton_steps`` are used, costs at most
``4 * steps + newton_steps`` linear solves with the Jacobian, whatever the problem data: the
computation time is bounded before solving (and the same data give the same iterates). The
integration itself is compiled (:mod:`homotopy_core.approach._kernels`).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from ..validation import whole_number

RK4_STAGES = 4
"""Linear solves of one RK4 step (one per stage)."""


@dataclass(frozen=True)
class HomotopyOptions:
    """Method options, separate from the problem (python-control / rockit style).

    Parameters
    ----------
    steps : int
        Fixed RK4 steps over alpha in [0, 1] (the paper: delta alpha = 0.05, so 20).
    newton_steps : int
        Budget of Newton corrector steps after the integration: it stops once the residual
        is below ``tol`` (a converged solve may use fewer).
    tol : float
        Max-norm of f below which the solve is reported converged. Absolute: f's costate
        rows scale like 1 / L**4 with the length unit L, so state a problem in units where
        the distance to the threshold is of order 1 (as ``homotopy_guidance`` does; the
        paper's figures are); Fig. 1 in units 1000 times smaller has |f| = 5e-6 at the same path.
    """

    steps: int = 20
    newton_steps: int = 6
    tol: float = 1e-8

    def __post_init__(self) -> None:
        object.__setattr__(self, "steps", whole_number(self.steps, "steps", 1))
        object.__setattr__(self, "newton_steps", whole_number(self.newton_steps, "newton_steps", 0))
        if not (isinstance(self.tol, numbers.Real) and math.isfinite(self.tol) and self.tol > 0):
            raise ValueError(f"tol must be positive and finite, got {self.tol!r}")

    @property
    def linear_solves(self) -> int:
        """Most linear solves with the Jacobian of one solve: ``4 * steps + newton_steps``."""
        return RK4_STAGES * self.steps + self.newton_steps
