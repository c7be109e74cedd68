"""The one place where metres and seconds meet the nondimensional problem.

Lengths are divided by a reference length L (metres). The approach problem is
scale-invariant, so L only fixes the units: curvature scales as 1/L, its rate u as
1/L**2, the cost J = integral u**2/2 dr as 1/L**3.

Bank angle of a level coordinated turn (seed Eq. 18 with lift L_f = m g / cos phi):
``kappa = g tan(phi_turn) / V**2``, where phi_turn > 0 banks into a left
(counter-clockwise, kappa > 0) turn. In the aeronautical / REP-103 roll convention
(right wing down positive) a left turn has negative roll, so::

    phi = -atan(kappa V**2 / g),   d phi/dt = -(V**3 / g) u / (1 + (kappa V**2 / g)**2)

with kappa in 1/m, u = d kappa/ds in 1/m**2 and V the true airspeed in m/s (ds/dt = V
in level flight along the path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

STANDARD_GRAVITY = 9.80665
"""m/s**2."""


@dataclass(frozen=True)
class Scaling:
    """Reference length L [m] of the nondimensional problem."""

    length: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.length) and self.length > 0):
            raise ValueError(f"reference length must be positive and finite, got {self.length!r}")

    def to_nondim_length(self, metres: np.ndarray | float) -> np.ndarray | float:
        return metres / self.length

    def to_metres(self, length: np.ndarray | float) -> np.ndarray | float:
        return length * self.length

    def curvature_to_si(self, kappa: np.ndarray | float) -> np.ndarray | float:
        """Curvature [1/m] from nondimensional curvature."""
        return kappa / self.length

    def curvature_rate_to_si(self, u: np.ndarray | float) -> np.ndarray | float:
        """d kappa/ds [1/m**2] from nondimensional u = d kappa/dr."""
        return u / self.length**2

    def cost_to_si(self, cost: float) -> float:
        """Cost [1/m**3] from nondimensional cost."""
        return cost / self.length**3

    def curvature_to_nondim(self, kappa_si: np.ndarray | float) -> np.ndarray | float:
        return kappa_si * self.length


def bank_angle(kappa_si: np.ndarray | float, airspeed: float, g: float = STANDARD_GRAVITY) -> np.ndarray | float:
    """REP-103 roll [rad] (right wing down positive) of a level coordinated turn."""
    return -np.arctan(kappa_si * airspeed**2 / g)


def curvature_from_bank(bank: np.ndarray | float, airspeed: float, g: float = STANDARD_GRAVITY) -> np.ndarray | float:
    """Curvature [1/m] of a level coordinated turn at a REP-103 roll [rad] (inverse of :func:`bank_angle`).

    A scalar uses libm's tan (``math.tan``; numpy's differs in the last bit for ~1 % of angles).
    """
    tan = np.tan(bank) if np.ndim(bank) else math.tan(bank)
    return -g * tan / airspeed**2


def bank_rate(
    kappa_si: np.ndarray | float, u_si: np.ndarray | float, airspeed: float, g: float = STANDARD_GRAVITY
) -> np.ndarray | float:
    """Roll rate [rad/s] flying the path at constant airspeed: d(bank_angle)/ds * V."""
    a = kappa_si * airspeed**2 / g
    return -(airspeed**3 / g) * u_si / (1.0 + a * a)


def max_curvature(max_bank: float, airspeed: float, g: float = STANDARD_GRAVITY) -> float:
    """Largest curvature [1/m] flyable within a bank-angle limit [rad] at an airspeed [m/s]."""
    return g * np.tan(max_bank) / airspeed**2
