"""Energy of an engine-out glide: the glide model, the height a plan has to spend, the stabilised final.

No ROS import. SI units; positions in the runway frame (threshold at the origin, landing toward +x).

**Glide model.** At the airspeed the autopilot holds, a bank phi raises the load factor to
n = 1 / cos(phi) and the induced drag with n**2; with f the induced share of the drag::

    E(phi) = E0 / (1 + f tan(phi)**2)

so the height lost along a path is ``dh = (1 + f tan(phi)**2) ds / E0``; with the coordinated
turn ``tan(phi) = -kappa V**2 / g`` (seed Eq. 18) that is ``(L + f (V**2 / g)**2 int kappa**2 ds) / E0``.
E0 is the still-air, wings-level glide ratio (``glide_ratio``), f ``glide.induced_share``
(about 1/2 at best-glide speed; JSBSim's c172p fits 0.55-0.74).

**Height to spend.** Energy height ``h + V**2 / (2 g)`` above the runway, so that speed to lose is
not lost: the state's height above the threshold, plus ``(V_state**2 - V**2) / (2 g)`` (V the
airspeed planned with, the ``airspeed`` parameter when set), minus the arrival height over the
threshold (``runway.arrival_height``) and the reserve (``glide.reserve``, kept for model error and
for the path following, never spent on path length).

**Stabilised final.** The plan ends at the final point ``(-final, 0)`` on the extended centreline,
on the runway course with zero curvature, and flies the last ``final`` metres straight and wings
level. :func:`final_length` shortens it for an aircraft that is already close: the final is at
most half the aircraft's along-track distance before the threshold (``-x``), so the turn onto it
keeps room, and none for an aircraft abeam or past the threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import homotopy_core as hc

FINAL_SHARE = 0.5
"""Most of the aircraft's along-track distance before the threshold the final may take (:func:`final_length`)."""


@dataclass(frozen=True)
class GlideModel:
    """E(phi) = ratio / (1 + induced_share tan(phi)**2) (module docstring)."""

    ratio: float
    """E0: still-air, wings-level glide ratio."""
    induced_share: float
    """f: induced share of the drag at the airspeed flown."""

    def ratio_at(self, bank: np.ndarray | float) -> np.ndarray | float:
        """Glide ratio at bank angle ``bank`` [rad]."""
        return self.ratio / (1.0 + self.induced_share * np.tan(bank) ** 2)

    def height_lost(self, arc: np.ndarray, bank: np.ndarray) -> float:
        """Height [m] lost along samples at arc lengths ``arc`` [m] flown at ``bank`` [rad] (trapezoid)."""
        rate = 1.0 / self.ratio_at(np.asarray(bank, dtype=float))
        return float(np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(arc)))

    def height_profile(self, arc: np.ndarray, bank: np.ndarray, start: float) -> np.ndarray:
        """Height [m] at each sample, from ``start`` at the first (same rule as :meth:`height_lost`)."""
        rate = 1.0 / self.ratio_at(np.asarray(bank, dtype=float))
        return start - np.concatenate(([0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(arc))))

    def turn_length(self, kappa_squared_integral: float, airspeed: float, g: float = hc.STANDARD_GRAVITY) -> float:
        """The extra wings-level length [m] the turns of a path cost: ``f (V**2 / g)**2 int kappa**2 ds``."""
        return self.induced_share * (airspeed**2 / g) ** 2 * kappa_squared_integral


def kappa_squared_integral(arc: np.ndarray, kappa: np.ndarray) -> float:
    """int kappa**2 ds [1/m] of a sampled path (trapezoid)."""
    k2 = np.asarray(kappa, dtype=float) ** 2
    return float(np.sum(0.5 * (k2[1:] + k2[:-1]) * np.diff(arc)))


def speed_height(state_airspeed: float, airspeed: float, g: float = hc.STANDARD_GRAVITY) -> float:
    """(V_state**2 - V**2) / (2 g) [m]: the height a speed above the planned airspeed is worth."""
    return (state_airspeed**2 - airspeed**2) / (2.0 * g)


def height_to_spend(height: float, speed: float, arrival_height: float, reserve: float) -> float:
    """Energy height [m] a plan may spend (module docstring): ``height`` above the threshold [m] plus the
    speed's (:func:`speed_height`), less the arrival height and the reserve."""
    return height + speed - arrival_height - reserve


def final_length(x: float, y: float, final: float) -> float:
    """The stabilised final [m] for an aircraft at (x, y) [m] in the runway frame (module docstring)."""
    del y  # the rule looks at the along-track distance only
    return min(final, FINAL_SHARE * max(0.0, -x))


def with_final(arc: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray, kappa: np.ndarray,
               u: np.ndarray, final: float, samples: int) -> tuple[np.ndarray, ...]:
    """A runway-frame path to the final point ``(-final, 0)`` followed by the final itself.

    The final is ``samples`` straight, wings-level intervals along +x to the threshold (none when
    ``final`` is 0). Returns (arc, x, y, psi, kappa, u), the path's last sample shared.
    """
    if final <= 0.0 or samples < 1:
        return arc, x, y, psi, kappa, u
    t = np.linspace(0.0, final, samples + 1)[1:]
    zeros = np.zeros(samples)
    return (np.concatenate((arc, arc[-1] + t)), np.concatenate((x, x[-1] + t)), np.concatenate((y, zeros + y[-1])),
            np.concatenate((psi, zeros + psi[-1])), np.concatenate((kappa, zeros)), np.concatenate((u, zeros)))


def final_samples(final: float, path_length: float, nodes: int) -> int:
    """Intervals of the published final: the path's spacing, at least one (0 without a final)."""
    if final <= 0.0:
        return 0
    return max(1, int(math.ceil(final / (path_length / nodes))))
