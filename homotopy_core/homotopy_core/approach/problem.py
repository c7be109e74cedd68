"""The emergency-approach optimal-control problem (seed Eq. 19-25), nondimensional.

Independent variable: downrange r in [0, rF] (the path length in level flight).
States: curvature kappa, heading psi, position (x, y) = (xi, eta); input u = d kappa/dr::

    d kappa/dr = u,   d psi/dr = kappa,   dx/dr = cos psi,   dy/dr = sin psi   (19-22)
    kappa(0) = kappa0, psi(0) = psi0, x(0) = x0, y(0) = y0                     (23)
    kappa(rF) = psi(rF) = x(rF) = y(rF) = 0                                     (24)
    minimise J = integral_0^rF u**2 / 2 dr                                      (25)

The threshold is the origin and the landing direction is +x (heading 0). The seed takes
kappa0 = 0 ("if the initial bank angle is 0"); a replan in flight starts from the
aircraft's current curvature instead, so that the bank command is continuous. psi0 is not
reduced modulo 2*pi: psi0 and psi0 - 2*pi are different problems (a right and a left
turn onto the same final heading, seed Fig. 3).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from .limits import Limits

MIN_NODES = 4
"""Fewest intervals for which the discretisation is meaningful."""


@dataclass(frozen=True)
class ApproachProblem:
    """Initial state and downrange of one approach problem.

    Parameters
    ----------
    x0, y0 : float
        Initial position, threshold at the origin, landing direction +x.
    psi0 : float
        Initial heading [rad], counter-clockwise from +x; its 2*pi branch chooses the turn.
    rf : float
        Path length to fly (final downrange); must exceed the distance to the threshold.
    nodes : int
        Number of intervals N of the discretisation.
    kappa0 : float
        Initial curvature (seed: 0), positive for a left turn.
    limits : Limits, optional
        The aircraft's bank and roll-rate limits in the problem's units (constrained planning);
        a solve puts them inside the necessary conditions only when asked (``barrier``).
    """

    x0: float
    y0: float
    psi0: float
    rf: float
    nodes: int = 100
    kappa0: float = 0.0
    limits: Limits | None = None

    def __post_init__(self) -> None:
        # Accept numpy scalars and whole-number floats; anything else is left as given
        # for invalid_reason() to report (a solve reports, it does not raise).
        for name in ("x0", "y0", "psi0", "rf", "kappa0"):
            v = getattr(self, name)
            if type(v) is not float and isinstance(v, numbers.Real) and not isinstance(v, bool):
                object.__setattr__(self, name, float(v))
        n = self.nodes
        if type(n) is int:
            return
        if isinstance(n, numbers.Real) and not isinstance(n, bool) and math.isfinite(n) and n == int(n):
            object.__setattr__(self, "nodes", int(n))

    @property
    def distance(self) -> float:
        """Straight-line distance from the initial position to the threshold."""
        return math.hypot(self.x0, self.y0)

    def invalid_reason(self) -> str:
        """Why the data are outside the domain of the method, or '' if they are fine."""
        values = (self.x0, self.y0, self.psi0, self.rf, self.kappa0)
        if not all(isinstance(v, float) and math.isfinite(v) for v in values):
            return f"non-finite or non-numeric problem data {values}"
        if not isinstance(self.nodes, int) or self.nodes < MIN_NODES:
            return f"nodes must be an integer >= {MIN_NODES}, got {self.nodes!r}"
        if self.rf <= 0.0:
            return f"downrange must be positive, got {self.rf}"
        return ""

    def infeasible_reason(self) -> str:
        """Why no path of length rf can exist, or '' (a path must be longer than the chord)."""
        if self.rf <= self.distance:
            return f"downrange {self.rf:.6g} is not longer than the distance {self.distance:.6g} to the threshold"
        return ""
