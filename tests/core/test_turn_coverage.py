"""Coverage of the two turn directions: the node plans both (turn: auto) and flies the
better converged one, so what matters there is that *some* branch converges."""

from __future__ import annotations

import math

import numpy as np

from homotopy_core import solve_both_turns

SAMPLES = 200
SEED = 1


def test_every_seeded_state_has_a_converged_turn_direction() -> None:
    rng = np.random.default_rng(SEED)
    failures = []
    for _ in range(SAMPLES):
        bearing, psi0 = rng.uniform(-math.pi, math.pi, size=2)
        factor = rng.uniform(1.3, 3.0)
        pair = solve_both_turns(math.cos(bearing), math.sin(bearing), psi0, factor)
        if not (pair.right.converged or pair.left.converged):
            failures.append((bearing, psi0, factor, pair.right.message, pair.left.message))
        for res in pair:
            assert 80 <= res.linear_solves <= res.linear_solve_bound == 86 or not res.converged
    assert not failures, f"{len(failures)}/{SAMPLES} states with no converged branch: {failures[:3]}"
