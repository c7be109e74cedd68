"""The Dubins bound D (homotopy_core.approach.dubins): exact, a lower bound, cheap.

Independent checks: a second implementation from tangent points of the circles (not the
Shkel & Lumelsky formulas the module uses), the returned word integrated piece by piece,
random curvature-bounded paths (D may never exceed their length), symmetries and
closed-form cases.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from homotopy_core.approach.dubins import WORDS, radius_for, shortest_length, shortest_path
from homotopy_core.scaling import STANDARD_GRAVITY

SEED = 20240611
STATES = 2000
REL_TOL = 1e-9
TWO_PI = 2.0 * math.pi


def _mod2pi(a: float) -> float:
    return a % TWO_PI


def _random_states(rng: np.random.Generator, n: int) -> list[tuple[float, float, float, float]]:
    """(x0, y0, psi0, R): 0.05-40 radii from the threshold, any bearing and heading."""
    out = []
    for _ in range(n):
        radius = rng.uniform(150.0, 1200.0)
        dist = radius * math.exp(rng.uniform(math.log(0.05), math.log(40.0)))
        bearing, psi = rng.uniform(-math.pi, math.pi, size=2)
        out.append((dist * math.cos(bearing), dist * math.sin(bearing), float(psi), radius))
    return out


def _reference_length(x0: float, y0: float, psi0: float, radius: float) -> float:
    """Shortest of the six Dubins words built from tangent points (both CCC middle circles)."""
    left0 = np.array([x0 - radius * math.sin(psi0), y0 + radius * math.cos(psi0)])
    right0 = np.array([x0 + radius * math.sin(psi0), y0 - radius * math.cos(psi0)])
    left1, right1 = np.array([0.0, radius]), np.array([0.0, -radius])
    lengths = []
    pairs = ((left0, left1, 1, 1), (right0, right1, -1, -1), (left0, right1, 1, -1), (right0, left1, -1, 1))
    for c0, c1, d0, d1 in pairs:
        delta = c1 - c0
        dist = float(np.hypot(*delta))
        beta = math.atan2(delta[1], delta[0])
        if d0 == d1:
            phi, straight = beta, dist
        elif dist >= 2.0 * radius:
            # tangent points p0 = c0 - d0 R n(phi), p1 = c1 + d0 R n(phi): delta . n(phi) = -2 d0 R
            phi, straight = beta + d0 * math.asin(2.0 * radius / dist), math.sqrt(dist**2 - 4.0 * radius**2)
        else:
            continue
        turns = _mod2pi(d0 * (phi - psi0)) + _mod2pi(d1 * (0.0 - phi))
        lengths.append(radius * turns + straight)
    for c0, c1, d in ((left0, left1, 1), (right0, right1, -1)):
        delta = c1 - c0
        dist = float(np.hypot(*delta))
        if dist > 4.0 * radius or dist == 0.0:
            continue
        rise = math.sqrt(4.0 * radius**2 - 0.25 * dist**2) / dist * np.array([-delta[1], delta[0]])
        for sign in (1.0, -1.0):
            middle = 0.5 * (c0 + c1) + sign * rise
            u1, u2 = (middle - c0) / (2 * radius), (c1 - middle) / (2 * radius)
            phi1 = math.atan2(u1[1], u1[0]) + d * math.pi / 2  # heading where the outer circle meets the middle one
            phi2 = math.atan2(u2[1], u2[0]) - d * math.pi / 2
            turns = _mod2pi(d * (phi1 - psi0)) + _mod2pi(-d * (phi2 - phi1)) + _mod2pi(d * (0.0 - phi2))
            lengths.append(radius * turns)
    return min(lengths)


def _fly(pose: tuple[float, float, float], piece: str, length: float, radius: float) -> tuple[float, float, float]:
    """Pose after a Dubins piece (L, R: arc of that length on the radius; S: straight)."""
    x, y, psi = pose
    if piece == "S":
        return x + length * math.cos(psi), y + length * math.sin(psi), psi
    d = 1.0 if piece == "L" else -1.0
    turn = d * length / radius
    return (
        x + d * radius * (math.sin(psi + turn) - math.sin(psi)),
        y - d * radius * (math.cos(psi + turn) - math.cos(psi)),
        psi + turn,
    )


@pytest.fixture(scope="module")
def states() -> list[tuple[float, float, float, float]]:
    return _random_states(np.random.default_rng(SEED), STATES)


def test_matches_an_independent_tangent_construction(states) -> None:
    worst = max(abs(shortest_length(*s) - _reference_length(*s)) / (math.hypot(s[0], s[1]) + s[3]) for s in states)
    assert worst < REL_TOL


def test_each_returned_word_ends_on_the_threshold(states) -> None:
    for x0, y0, psi0, radius in states:
        path = shortest_path(x0, y0, psi0, radius)
        assert path.word in WORDS
        assert all(seg >= 0.0 for seg in path.segments)
        assert math.isclose(sum(path.segments), path.length, rel_tol=1e-12)
        pose = (x0, y0, psi0)
        for piece, length in zip(path.word, path.segments, strict=True):
            pose = _fly(pose, piece, length, radius)
        scale = math.hypot(x0, y0) + radius
        assert math.hypot(pose[0], pose[1]) < REL_TOL * scale
        assert abs((pose[2] + math.pi) % TWO_PI - math.pi) < 1e-9


def test_never_exceeds_the_length_of_a_random_bounded_curvature_path() -> None:
    """Random paths of pieces with |kappa| <= 1/R flown from the threshold's pose, then moved
    rigidly so that they end there: D from their start is at most their length."""
    rng = np.random.default_rng(SEED + 1)
    radius = 500.0
    for _ in range(STATES):
        pose, length = (0.0, 0.0, 0.0), 0.0
        for _ in range(rng.integers(1, 6)):
            piece, seg = rng.choice(["L", "R", "S"]), rng.uniform(0.0, 4000.0)
            pose, length = _fly(pose, str(piece), seg, radius), length + seg
        xe, ye, psie = pose
        c, s = math.cos(psie), math.sin(psie)
        start = (-(c * xe + s * ye), s * xe - c * ye, -psie)  # the origin seen from the end's frame
        assert shortest_length(*start, radius) <= length * (1.0 + 1e-12) + 1e-9


def test_at_least_the_distance_and_equal_to_it_straight_in(states) -> None:
    for x0, y0, psi0, radius in states:
        assert shortest_length(x0, y0, psi0, radius) >= math.hypot(x0, y0) * (1.0 - 1e-12)
    for dist in (1.0, 800.0, 12_000.0):
        path = shortest_path(-dist, 0.0, 0.0, 600.0)
        assert path.length == pytest.approx(dist, rel=1e-14)
        assert path.segments[0] == path.segments[2] == 0.0


def test_mirror_branch_and_scale_invariance(states) -> None:
    for x0, y0, psi0, radius in states[:500]:
        d = shortest_length(x0, y0, psi0, radius)
        assert shortest_length(x0, -y0, -psi0, radius) == pytest.approx(d, rel=1e-9)
        assert shortest_length(x0, y0, psi0 + 4.0 * math.pi, radius) == pytest.approx(d, rel=1e-9)
        assert shortest_length(3.0 * x0, 3.0 * y0, psi0, 3.0 * radius) == pytest.approx(3.0 * d, rel=1e-9)


@pytest.mark.parametrize(
    ("state", "expected"),
    [
        ((0.0, 1200.0, math.pi), math.pi * 600.0),  # downwind abeam at 2R: one half circle
        ((3000.0, 1200.0, math.pi), 3000.0 + math.pi * 600.0),  # downwind, then the half circle
        ((-2500.0, 1200.0, math.pi), math.pi * 600.0 + 2500.0),  # half circle, then straight in
        ((0.0, 0.0, math.pi), 7.0 * math.pi / 3.0 * 600.0),  # reversal on the spot: LRL, 60 + 300 + 60 deg
    ],
)
def test_closed_form_cases(state, expected) -> None:
    assert shortest_length(*state, 600.0) == pytest.approx(expected, rel=1e-12)


def test_radius_for_a_30_degree_bank() -> None:
    assert radius_for(60.0, math.radians(30.0)) == pytest.approx(635.8, abs=0.05)
    assert radius_for(60.0, math.radians(30.0)) == 60.0**2 / (STANDARD_GRAVITY * math.tan(math.radians(30.0)))


@pytest.mark.parametrize("bad", [(math.nan, 0.0, 0.0, 500.0), (0.0, math.inf, 0.0, 500.0), (1.0, 0.0, 0.0, 0.0)])
def test_invalid_input_gives_nan(bad) -> None:
    assert math.isnan(shortest_length(*bad))
    assert shortest_path(*bad).word == ""


def test_cheap_enough_for_every_plan(states) -> None:
    calls = states[:1000]
    t0 = time.perf_counter()
    for s in calls:
        shortest_length(*s)
    per_call = (time.perf_counter() - t0) / len(calls)
    print(f"\nshortest_length: {per_call * 1e6:.1f} us per call")
    assert per_call < 100e-6  # ~5 us measured; the bound leaves room for slow CI machines
