"""Benchmark cases: the seed's Fig. 1-3 and a seeded random envelope of initial states.

All cases are nondimensional like the solver (threshold at the origin, landing along +x).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

X0, Y0 = -1.0, -0.5
PSI_RIGHT = 3.0 * math.pi / 4.0
PSI_LEFT = -5.0 * math.pi / 4.0
ENVELOPE_SEED = 20261214
ENVELOPE_DOWNRANGE_RATIO = 2.0
"""Envelope downrange rF as a multiple of the distance to the threshold."""


@dataclass(frozen=True)
class Case:
    """One approach problem: initial state (x0, y0, psi0) and downrange rf."""

    name: str
    x0: float
    y0: float
    psi0: float
    rf: float
    group: str = "seed"


def seed_cases() -> list[Case]:
    """The seed's Fig. 1, Fig. 2 (three rF) and Fig. 3 (left turn; its right turn is Fig. 2's rF = 3)."""
    cases = [Case("fig1", X0, Y0, PSI_RIGHT, 2.0)]
    cases += [Case(f"fig2-rf{rf:g}", X0, Y0, PSI_RIGHT, rf) for rf in (1.5, 2.5)]
    cases.append(Case("fig2/fig3-right-rf3", X0, Y0, PSI_RIGHT, 3.0))
    cases.append(Case("fig3-left-rf3", X0, Y0, PSI_LEFT, 3.0))
    return cases


def envelope_cases(count: int = 200, seed: int = ENVELOPE_SEED) -> list[Case]:
    """Random initial states at distance 1 (the solver's length unit), any bearing and heading.

    Bearing of the aircraft from the threshold and heading are uniform on [-pi, pi); the
    downrange is :data:`ENVELOPE_DOWNRANGE_RATIO` times the distance.
    """
    draws = np.random.default_rng(seed).uniform(-math.pi, math.pi, (count, 2))  # row i: same for any count
    return [
        Case(f"env-{i:03d}", math.cos(b), math.sin(b), float(h), ENVELOPE_DOWNRANGE_RATIO, "envelope")
        for i, (b, h) in enumerate(draws)
    ]
