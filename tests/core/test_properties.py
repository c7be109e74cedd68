"""Property-based tests of the approach solver over random initial states (hypothesis).

Initial states: position at distance 1-3 from the threshold in any direction, heading anywhere
in (-pi, pi], downrange rF = factor * distance with factor in [1.3, 3]. Whatever the state, the
result must be honest: converged implies a finite solution meeting every condition; otherwise
a non-SUCCESS status with a message; and the work done is the fixed, advertised count.

Reproducible in CI: ``derandomize=True`` and no example database, so every run draws the same
examples; ``deadline=None`` because the first example may compile the numba kernels.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from homotopy_core import (
    ApproachProblem,
    ApproachResult,
    SolveStatus,
    linear_solve_count,
    solve_approach,
)
from homotopy_core.approach.layout import KAPPA, LAM1, LAM2, PSI, X, Y, n_unknowns, split
from homotopy_core.reference.discretisation import residual

BOUND = linear_solve_count()  # 86 with the defaults: 80 RK4 solves, at most 6 Newton
BC_TOL = 1e-8
TOL = 1e-8

PROPERTY_SETTINGS = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)

distance = st.floats(1.0, 3.0)
bearing = st.floats(-math.pi, math.pi)
heading = st.floats(-math.pi, math.pi, exclude_min=True) | st.sampled_from([0.0, 1e-12, -1e-9])
factor = st.floats(1.3, 3.0)


def _case(d: float, theta: float, psi0: float, k: float) -> tuple[float, float, float, float]:
    return d * math.cos(theta), d * math.sin(theta), psi0, k * d


def _z_of(res: ApproachResult) -> np.ndarray:
    """Rebuild the unknowns from the result's arrays (to recompute f independently)."""
    nodes = res.r.size - 1
    z = np.empty(n_unknowns(nodes))
    zn, glob = split(z, nodes)
    zn[:, KAPPA], zn[:, PSI], zn[:, X], zn[:, Y] = res.kappa, res.psi, res.x, res.y
    zn[:, LAM1], zn[:, LAM2] = res.lam[:, 0], res.lam[:, 1]
    glob[:] = res.lam[0, 2:]
    return z


def _check_honest(res: ApproachResult, case: tuple[float, float, float, float]) -> None:
    """The invariants every result must satisfy."""
    if res.converged:
        assert res.status is SolveStatus.SUCCESS
        for arr in (res.r, res.kappa, res.psi, res.x, res.y, res.u, res.lam, res.bc_error):
            assert np.isfinite(arr).all()
        assert np.isfinite(res.cost) and res.cost >= 0.0
        assert res.residual_norm <= TOL
        assert np.abs(res.bc_error).max() <= BC_TOL
        # the reported residual is the residual of the returned arrays
        f = residual(_z_of(res), ApproachProblem(*case, nodes=res.r.size - 1))
        assert np.abs(f).max() <= TOL
        assert np.abs(res.lam[:, 2:] - res.lam[0, 2:]).max() == 0.0  # lam3, lam4 constant
    else:
        assert res.status is not SolveStatus.SUCCESS
        assert isinstance(res.message, str) and res.message.strip()
        if res.status is SolveStatus.NOT_CONVERGED:
            assert not res.residual_norm <= TOL
    assert res.linear_solve_bound == BOUND and 0 <= res.linear_solves <= BOUND  # never beyond the bound
    if res.status is SolveStatus.NOT_CONVERGED:
        assert res.linear_solves == BOUND  # ran to completion: Newton used its whole budget
    elif res.status is SolveStatus.SUCCESS:
        assert res.linear_solves >= BOUND - 6


@PROPERTY_SETTINGS
@given(distance, bearing, heading, factor)
def test_every_result_is_honest(d, theta, psi0, k):
    case = _case(d, theta, psi0, k)
    _check_honest(solve_approach(*case), case)


@PROPERTY_SETTINGS
@given(distance, bearing, heading, factor)
def test_other_turn_branch_is_honest_too(d, theta, psi0, k):
    """The same states with the heading on the other 2 pi branch (the other turn, Fig. 3)."""
    other = psi0 - 2.0 * math.pi if psi0 > 0.0 else psi0 + 2.0 * math.pi
    case = _case(d, theta, other, k)
    _check_honest(solve_approach(*case), case)


@PROPERTY_SETTINGS
@given(distance, bearing, heading, factor, st.sampled_from([(5, 1), (10, 0), (20, 2), (40, 3)]))
def test_work_depends_on_the_options_only(d, theta, psi0, k, options):
    """Any option set: the work is bounded by 4 * steps + newton_steps linear solves, known
    before solving; a solve that does not converge used all of it."""
    steps, newton = options
    case = _case(d, theta, psi0, k)
    res = solve_approach(*case, nodes=50, steps=steps, newton_steps=newton)
    assert res.linear_solve_bound == linear_solve_count(steps, newton) == 4 * steps + newton
    assert res.linear_solves <= res.linear_solve_bound
    if res.status is SolveStatus.NOT_CONVERGED:
        assert res.linear_solves == res.linear_solve_bound
    elif res.status is SolveStatus.SUCCESS:
        assert res.linear_solves >= 4 * steps
    assert res.converged == (res.status is SolveStatus.SUCCESS)


@PROPERTY_SETTINGS
@given(distance, bearing, heading, st.floats(0.2, 1.0))
def test_too_short_downrange_is_infeasible(d, theta, psi0, k):
    res = solve_approach(*_case(d, theta, psi0, k))
    assert res.status is SolveStatus.INFEASIBLE
    assert not res.converged and res.message
    assert res.linear_solves == 0


def test_converged_fraction_over_a_seeded_sample():
    """200 states from a fixed seed: every result honest, and at least 65 % converge with the
    seed's defaults (N = 100, 20 RK4 steps, 2 Newton steps) — measured 138/200 = 0.69; the
    rest report NOT_CONVERGED."""
    rng = np.random.default_rng(20261214)
    converged = 0
    statuses = set()
    for _ in range(200):
        d = rng.uniform(1.0, 3.0)
        theta = rng.uniform(-math.pi, math.pi)
        psi0 = math.pi - rng.uniform(0.0, 2.0 * math.pi)  # in (-pi, pi]
        case = _case(d, theta, psi0, rng.uniform(1.3, 3.0))
        res = solve_approach(*case)
        _check_honest(res, case)
        converged += res.converged
        statuses.add(res.status)
    fraction = converged / 200
    print(f"converged fraction over 200 seeded states: {fraction:.3f}; statuses {sorted(s.name for s in statuses)}")
    assert fraction >= 0.65
