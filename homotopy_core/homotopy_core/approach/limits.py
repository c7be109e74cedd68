"""The aircraft's bank and roll-rate limits, in the approach problem's nondimensional units.

A plan is flyable when, at every point, the bank ``|phi| <= max_bank`` and the roll rate
``|dphi/dt| <= max_roll_rate`` at the state's airspeed V (level coordinated turn, seed
Eq. 18: ``tan phi = kappa V**2 / g``)::

    |kappa| <= K = g tan(max_bank) / V**2                      (bank)
    |u| <= S (1 + tan(phi)**2),  S = max_roll_rate g / V**3    (roll rate, u = dkappa/ds)

in SI, times the length unit L (kappa L, u L**2) in the problem's units. :class:`Limits`
holds K, S and max_bank; :meth:`Limits.violation` checks a result exactly.

**Inside the optimisation** (``solve(..., barrier=BarrierOptions())``, the method of the
constrained planning): the bank limit becomes a logarithmic barrier in the Lagrangian,
``L = u**2/2 + mu B(kappa)``, ``B = -ln(1 - (kappa/K)**2)``, and the roll-rate limit a
saturation of the input that minimises the Hamiltonian, ``u = -lam1 / (1 + (lam1/S)**m)**(1/m)``
with m = 8, which keeps ``|u| < S`` (a sufficient bound: 1 + tan**2 >= 1). Both are terms of the
Hamiltonian, so the banded structure and the compiled kernels stay
(:mod:`homotopy_core.approach._limits`, :mod:`homotopy_core.approach._linear`). The barrier's weight is scaled
to the problem: ``mu = weight K S / rF`` (the cost of rolling once to the bank limit at the
roll-rate limit is K S / 2), then reduced by ``reduction_factor`` a few times with Newton
steps (the barrier's central path), so that the optimum approaches the constrained one.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..scaling import STANDARD_GRAVITY
from ._limits import EXPONENT, K_MAX, MU, S_MAX, unconstrained


@dataclass(frozen=True)
class Limits:
    """Bank and roll-rate limits of one problem, nondimensional (module docstring).

    Parameters
    ----------
    kappa_max : float
        K, the largest |kappa| (> 0).
    rate_max : float
        S, the largest |u| that keeps the roll rate within its limit at any bank (> 0).
    max_bank : float
        The bank limit [rad], 0 < max_bank < pi / 2 (for the exact roll-rate check).
    """

    kappa_max: float
    rate_max: float
    max_bank: float

    @classmethod
    def of_aircraft(cls, max_bank: float, max_roll_rate: float, airspeed: float, length: float,
                    g: float = STANDARD_GRAVITY) -> Limits:
        """The limits [rad, rad/s] at an airspeed [m/s] in a problem whose length unit is ``length`` [m]."""
        kappa = g * math.tan(max_bank) / airspeed**2
        rate = max_roll_rate * g / airspeed**3
        return cls(kappa * length, rate * length * length, max_bank)

    def invalid_reason(self) -> str:
        """Why these limits cannot be used, or ''."""
        values = (self.kappa_max, self.rate_max, self.max_bank)
        if not all(isinstance(v, numbers.Real) and math.isfinite(v) and v > 0.0 for v in values):
            return f"limits must be finite and positive, got {values}"
        if not self.max_bank < 0.5 * math.pi:
            return f"max_bank must be below pi / 2, got {self.max_bank}"
        return ""

    @property
    def radius(self) -> float:
        """The smallest turn radius 1 / K (the Dubins radius of the bound D)."""
        return 1.0 / self.kappa_max

    def violation(self, kappa: np.ndarray, u: np.ndarray) -> str:
        """Why a path (curvature and its rate at the nodes) exceeds the limits, or ''.

        Exact: ``tan(phi) = (kappa / K) tan(max_bank)`` and the roll-rate bound
        ``S (1 + tan(phi)**2)``; the worst ratio to the limit is named.
        """
        tan_phi = kappa / self.kappa_max * math.tan(self.max_bank)
        bank = float(np.max(np.abs(np.arctan(tan_phi)))) if len(kappa) else 0.0
        rate = float(np.max(np.abs(u) / (self.rate_max * (1.0 + tan_phi * tan_phi)))) if len(u) else 0.0
        if not bank <= self.max_bank:
            return f"needs {math.degrees(bank):.1f} deg bank > limit {math.degrees(self.max_bank):.1f}"
        if not rate <= 1.0:
            return f"needs {100.0 * rate:.0f} % of the roll-rate limit"
        return ""


@dataclass(frozen=True)
class BarrierOptions:
    """How the limits enter the necessary conditions (module docstring).

    Parameters
    ----------
    weight : float
        mu = weight K S / rF at the first solve.
    reductions : int
        Times mu is divided by ``reduction_factor`` after the first solve converged.
    reduction_factor : float
    reduction_newton : int
        Newton budget of each reduction (it stops at the tolerance).
    exponent : float
        m of the input's saturation (even).
    step_budget_factor : float
        RK4 steps the step control may take, as a multiple of the options' steps.
    """

    weight: float = 1e-2
    reductions: int = 2
    reduction_factor: float = 10.0
    reduction_newton: int = 3
    exponent: float = 8.0
    step_budget_factor: float = 1.5

    def __post_init__(self) -> None:
        positive = (self.weight, self.reduction_factor, self.exponent, self.step_budget_factor)
        if not all(isinstance(v, numbers.Real) and math.isfinite(v) and v > 0.0 for v in positive):
            raise ValueError(f"barrier options must be finite and positive, got {self}")
        if self.reduction_factor < 1.0 or self.step_budget_factor < 1.0:
            raise ValueError("reduction_factor and step_budget_factor must be >= 1")
        for name in ("reductions", "reduction_newton"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 0):
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")

    def step_budget(self, steps: int) -> int:
        """RK4 steps the step control may take for ``steps`` nominal ones."""
        return int(math.ceil(self.step_budget_factor * steps))

    def extra_solves(self) -> int:
        """Linear solves of the reductions, at most."""
        return self.reductions * self.reduction_newton


def constraint_array(limits: Limits | None, mu: float, exponent: float = 8.0) -> np.ndarray:
    """``con`` of the compiled kernels: the barrier and saturation of ``limits`` (None: neither)."""
    con = unconstrained()
    if limits is not None:
        con[K_MAX], con[MU], con[S_MAX], con[EXPONENT] = limits.kappa_max, mu, limits.rate_max, exponent
    return con
