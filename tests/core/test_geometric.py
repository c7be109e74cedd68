"""The geometric fallback (homotopy_core.approach.geometric): verified, flyable, exactly L long.

Every path built must pass homotopy_core.approach.verify (no false OK), over a seeded envelope of
2000 states and hand-picked ones; where nothing is built the state must be one the module
documents as possibly having no path (within 4 turn radii of the threshold). The search is
bounded (two scans, ROOT_BUDGET root searches), the compiled scan agrees with the scalar
words and its Fresnel series with scipy's, the turn option and lengths in units of the distance work. Run with
``-s`` for the coverage summary, the ratio of the shortest buildable length to the Dubins
bound D, and the cost per call.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import fresnel

from homotopy_core.approach import _geometric_scan, geometric
from homotopy_core.approach.dubins import radius_for, shortest_length
from homotopy_core.approach.geometric import GeometricPath, flyable_path, shortest_flyable_length
from homotopy_core.approach.verify import verify_path
from homotopy_core.scaling import STANDARD_GRAVITY

G = STANDARD_GRAVITY
MAX_BANK = math.radians(30.0)
MAX_ROLL_RATE = math.radians(20.0)
SEED = 7
STATES = 2000
NEAR_FIELD = 4.0
"""Distance to the threshold, in smallest turn radii, within which a length may have no path."""
MAX_UNBUILT = 0.01
"""Largest fraction of the envelope left without a path (about 0.5 % measured, all near-field)."""
LENGTH_TOL = 1e-9
TWO_PI = 2.0 * math.pi


def _limits(airspeed: float) -> tuple[float, float]:
    """(kappa_max, sigma_max) of the bank and roll-rate limits at this airspeed."""
    return G * math.tan(MAX_BANK) / airspeed**2, MAX_ROLL_RATE * G / airspeed**3


def _feasible_low(dubins: float, airspeed: float, bank0: float) -> float:
    """The project's least downrange deemed feasible: D with a margin for rolling."""
    return max(
        1.15 * dubins, dubins + 4.0 * airspeed * MAX_BANK / MAX_ROLL_RATE + airspeed * abs(bank0) / MAX_ROLL_RATE
    )


@dataclass(frozen=True)
class Case:
    x0: float
    y0: float
    psi0: float
    airspeed: float
    bank0: float
    length: float

    @property
    def kappa0(self) -> float:
        return -G * math.tan(self.bank0) / self.airspeed**2

    @property
    def distance(self) -> float:
        return math.hypot(self.x0, self.y0)

    @property
    def dubins(self) -> float:
        return shortest_length(self.x0, self.y0, self.psi0, radius_for(self.airspeed, MAX_BANK))

    def fly(self, nodes: int = 100, turn: int = 0) -> GeometricPath:
        return flyable_path(self.x0, self.y0, self.psi0, self.kappa0, self.length, *_limits(self.airspeed), nodes, turn)

    def shortest(self) -> float:
        return shortest_flyable_length(self.x0, self.y0, self.psi0, self.kappa0, *_limits(self.airspeed))


def _envelope(n: int, seed: int) -> list[Case]:
    """Distance 1-12 km, any bearing and heading, 30-80 m/s, bank0 within +-15 deg, L uniform in
    [the project's feasible minimum, 6 x distance] (states where that is empty are skipped)."""
    rng = np.random.default_rng(seed)
    cases: list[Case] = []
    while len(cases) < n:
        dist, bearing, psi0 = (
            rng.uniform(1000.0, 12000.0),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(-math.pi, math.pi),
        )
        airspeed, bank0 = rng.uniform(30.0, 80.0), rng.uniform(-0.5 * MAX_BANK, 0.5 * MAX_BANK)
        probe = Case(dist * math.cos(bearing), dist * math.sin(bearing), psi0, airspeed, bank0, 0.0)
        low, high = _feasible_low(probe.dubins, airspeed, bank0), 6.0 * dist
        if low <= high:
            cases.append(Case(probe.x0, probe.y0, psi0, airspeed, bank0, rng.uniform(low, high)))
    return cases


def _verify(case: Case, path: GeometricPath):
    bank = np.arctan(-path.kappa * case.airspeed**2 / G)
    return verify_path(
        path.s,
        path.x,
        path.y,
        path.psi,
        path.kappa,
        path.u,
        bank,
        start=(case.x0, case.y0, case.psi0),
        end=(0.0, 0.0, 0.0),
        length=case.length,
        airspeed=case.airspeed,
        max_bank=MAX_BANK,
        max_roll_rate=MAX_ROLL_RATE,
    )


@dataclass(frozen=True)
class Outcome:
    case: Case
    path: GeometricPath
    seconds: float
    shortest: float


@pytest.fixture(scope="module")
def envelope() -> list[Outcome]:
    outcomes = []
    for case in _envelope(STATES, SEED):
        t0 = time.perf_counter()
        path = case.fly()
        outcomes.append(Outcome(case, path, time.perf_counter() - t0, case.shortest()))
    return outcomes


def test_every_path_built_in_the_envelope_verifies(envelope) -> None:
    false_ok = [
        (o.case, _verify(o.case, o.path).failures) for o in envelope if o.path.ok and not _verify(o.case, o.path).ok
    ]
    assert not false_ok, false_ok[:3]
    for o in envelope:
        if o.path.ok:
            assert abs(o.path.length - o.case.length) <= LENGTH_TOL * o.case.length
            assert o.path.s[-1] == o.case.length


def test_envelope_coverage_leaves_out_only_near_field_states(envelope) -> None:
    unbuilt = [o for o in envelope if not o.path.ok]
    ratio = np.array([o.shortest / o.case.dubins for o in envelope])
    above_feasible = sum(o.shortest > _feasible_low(o.case.dubins, o.case.airspeed, o.case.bank0) for o in envelope)
    ms = np.array([o.seconds for o in envelope if o.path.ok]) * 1e3
    print(f"\n{len(envelope) - len(unbuilt)}/{len(envelope)} states verified, {len(unbuilt)} without a path:")
    for o in unbuilt:
        c, radius = o.case, radius_for(o.case.airspeed, MAX_BANK)
        print(
            f"  ({c.x0:.0f}, {c.y0:.0f}, {c.psi0:.3f}) V={c.airspeed:.1f} bank0={math.degrees(c.bank0):.1f} deg "
            f"L={c.length:.0f} D={c.dubins:.0f} d/R={c.distance / radius:.2f}: {o.path.message}"
        )
    print(
        f"shortest buildable / D: min {ratio.min():.4f} median {np.median(ratio):.4f} p90 "
        f"{np.percentile(ratio, 90):.4f} p99 {np.percentile(ratio, 99):.4f} max {ratio.max():.3f}; "
        f"above the project's feasible minimum in {above_feasible} states"
    )
    print(
        f"flyable_path: median {np.median(ms):.2f} ms, p90 {np.percentile(ms, 90):.2f}, p99 {np.percentile(ms, 99):.2f}"
    )
    for o in unbuilt:
        assert o.case.distance < NEAR_FIELD * radius_for(o.case.airspeed, MAX_BANK), o.path.message
    assert len(unbuilt) <= MAX_UNBUILT * len(envelope)


def test_shortest_buildable_length_is_at_least_the_dubins_bound(envelope) -> None:
    for o in envelope:
        assert o.shortest >= o.case.dubins * (1.0 - 1e-12)


HAND_PICKED = {
    "straight in on the centreline": (-8000.0, 0.0, 0.0, 0.0),
    "abeam downwind": (0.0, 3000.0, math.pi, 0.0),
    "behind the threshold heading away": (-6000.0, 500.0, math.pi, 0.0),
    "1 km behind heading away: 180 deg turn": (-1000.0, 0.0, math.pi, 0.0),
    "1 km past the threshold over the runway": (1000.0, 0.0, 0.0, 0.0),
    "banked 15 deg right, downwind on the right": (500.0, -2500.0, 0.0, math.radians(-15.0)),
}


@pytest.mark.parametrize("airspeed", [40.0, 80.0])
@pytest.mark.parametrize("name", list(HAND_PICKED))
def test_hand_picked_states_from_the_feasible_minimum_to_10_times_the_distance(name, airspeed) -> None:
    x0, y0, psi0, bank0 = HAND_PICKED[name]
    probe = Case(x0, y0, psi0, airspeed, bank0, 0.0)
    low = _feasible_low(probe.dubins, airspeed, bank0)
    for length in (low, 0.5 * (low + 10.0 * probe.distance), 10.0 * probe.distance):
        case = Case(x0, y0, psi0, airspeed, bank0, length)
        path = case.fly()
        assert path.ok, (length, path.message)
        assert _verify(case, path).ok, _verify(case, path).failures


@pytest.mark.parametrize("airspeed", [40.0, 80.0])
@pytest.mark.parametrize("name", list(HAND_PICKED))
def test_the_shortest_buildable_length_is_built(name, airspeed) -> None:
    """At exactly the shortest length the turns must be at the limits (any snapping to the
    samples lengthens the path): 1001 samples resolve them; 101 do, or say so."""
    x0, y0, psi0, bank0 = HAND_PICKED[name]
    case = Case(x0, y0, psi0, airspeed, bank0, Case(x0, y0, psi0, airspeed, bank0, 0.0).shortest())
    path = case.fly(1000)
    assert path.ok, path.message
    assert _verify(case, path).ok, _verify(case, path).failures
    coarse = case.fly()
    assert (coarse.ok and _verify(case, coarse).ok) or "use more nodes" in coarse.message


def test_straight_in_at_the_distance_is_the_straight_line() -> None:
    case = Case(-8000.0, 0.0, 0.0, 60.0, 0.0, 8000.0)
    path = case.fly()
    assert path.ok and path.turn_direction == 0
    assert path.segments == (("straight", 8000.0, 0.0, 0.0),)
    np.testing.assert_allclose(path.y, 0.0, atol=1e-9)


def test_near_the_threshold_a_length_with_no_path_is_reported_not_faked() -> None:
    """Straight in from 1 km at 80 m/s (R = 1.13 km): an S-turn within the 1 km corridor is at
    most about 4 R asin(1 km / 4 R) = 1.01 km long, a path with a loop at least about
    1 km + 2 pi R = 8.1 km, so 3 km (deemed feasible by D = 1 km plus the margin) has no path."""
    path = Case(-1000.0, 0.0, 0.0, 80.0, 0.0, 3000.0).fly()
    assert not path.ok
    assert "no continuous-curvature path of length 3000 m" in path.message
    longer = Case(-1000.0, 0.0, 0.0, 80.0, 0.0, 9000.0)
    assert longer.fly().ok and _verify(longer, longer.fly()).ok


@pytest.mark.parametrize(
    "case",
    [
        Case(3000.0, -4000.0, 2.0, 50.0, math.radians(12.0), 16000.0),
        Case(-2000.0, 6000.0, -1.0, 70.0, math.radians(-10.0), 9000.0),
    ],
)
def test_path_structure(case) -> None:
    kappa_max, sigma_max = _limits(case.airspeed)
    path = case.fly()
    assert path.ok, path.message
    assert path.s.shape == path.x.shape == path.psi.shape == path.u.shape == (101,)
    np.testing.assert_allclose(np.diff(path.s), case.length / 100, rtol=1e-12)
    assert path.psi[0] == case.psi0 and path.psi[-1] % TWO_PI == 0.0
    assert path.turn_direction == int(np.sign(path.psi[-1] - path.psi[0]))
    assert path.kappa[0] == pytest.approx(case.kappa0, rel=1e-12) and abs(path.kappa[-1]) < 1e-15
    kinds, lengths, k_start, k_end = zip(*path.segments, strict=True)
    assert set(kinds) <= {"straight", "arc", "clothoid"}
    assert math.isclose(sum(lengths), case.length, rel_tol=LENGTH_TOL)
    assert k_start[0] == pytest.approx(case.kappa0) and k_end[-1] == 0.0
    np.testing.assert_allclose(k_end[:-1], k_start[1:], atol=1e-15)  # continuous curvature
    assert max(map(abs, k_start + k_end)) <= kappa_max * (1.0 + 1e-12)
    rates = [(b - a) / n for a, b, n in zip(k_start, k_end, lengths, strict=True)]
    assert max(map(abs, rates)) <= sigma_max * (1.0 + 1e-9)
    assert set(np.round(path.u / sigma_max, 9)) <= set(np.round(np.array(rates) / sigma_max, 9))


def _segment_rhs(s0: float, kappa0: float, rate: float):
    """d(psi, x, y)/ds on a segment whose curvature is kappa0 + rate (s - s0)."""
    return lambda s, z: [kappa0 + rate * (s - s0), math.cos(z[0]), math.sin(z[0])]


def test_positions_match_an_independent_integration() -> None:
    """Each segment's curvature profile integrated by DOP853 (restarted at every segment, where
    the curvature rate jumps) lands on the Fresnel-integrated samples."""
    case = Case(2500.0, 3500.0, -2.5, 45.0, math.radians(-8.0), 14000.0)
    path = case.fly()
    assert path.ok, path.message
    state, start, positions = [case.psi0, case.x0, case.y0], 0.0, []
    for _, length, k_a, k_b in path.segments:
        end = start + length
        inside = path.s[(path.s >= start) & (path.s < end)]
        rhs = _segment_rhs(start, k_a, (k_b - k_a) / length)
        sol = solve_ivp(
            rhs, (start, end), state, method="DOP853", t_eval=np.append(inside, end), rtol=1e-13, atol=1e-10
        )
        positions.append(sol.y[:, :-1])
        state, start = list(sol.y[:, -1]), end
    psi, x, y = np.hstack(positions)
    np.testing.assert_allclose(psi, path.psi[:-1], atol=1e-9)
    np.testing.assert_allclose(x, path.x[:-1], atol=1e-6)
    np.testing.assert_allclose(y, path.y[:-1], atol=1e-6)
    assert math.hypot(state[1], state[2]) < 1e-6 and math.hypot(path.x[-1], path.y[-1]) < 1e-6


def test_heading_branch_only_shifts_psi() -> None:
    case = Case(-3000.0, -2000.0, 0.7, 55.0, 0.0, 9000.0)
    other = Case(-3000.0, -2000.0, 0.7 + 2.0 * TWO_PI, 55.0, 0.0, 9000.0)
    a, b = case.fly(), other.fly()
    np.testing.assert_allclose(b.x, a.x, atol=1e-9)
    np.testing.assert_allclose(b.psi - a.psi, 2.0 * TWO_PI, atol=1e-9)
    assert b.psi[0] == other.psi0


@pytest.mark.parametrize("nodes", [50, 400, 2000])
def test_other_sample_counts_verify(nodes) -> None:
    case = Case(4000.0, 2500.0, 1.2, 60.0, math.radians(10.0), 20000.0)
    path = case.fly(nodes)
    assert path.ok, path.message
    assert path.s.shape == (nodes + 1,)
    assert _verify(case, path).ok


def test_an_initial_bank_is_continued_when_the_turn_goes_that_way() -> None:
    """Banked 10 deg left, downwind on the left: the left turn onto final continues the bank."""
    case = Case(2000.0, 3000.0, math.pi, 60.0, math.radians(-10.0), 9000.0)
    path = case.fly()
    assert path.ok and path.turn_direction == 1
    assert path.segments[0][0] == "clothoid" and path.segments[0][3] > path.segments[0][2] > 0.0


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        ((math.nan, 0.0, 0.0, 0.0, 5000.0), "x0 must be a finite number"),
        ((-4000.0, 0.0, 0.0, 0.0, -1.0), "length must be positive"),
        ((-4000.0, 0.0, 0.0, 0.0, 3000.0), "below the Dubins bound"),
        ((-4000.0, 0.0, 0.0, 1.0, 5000.0), "initial curvature"),
        ((-4000.0, 0.0, 0.0, 0.0, math.inf), "length must be a finite number"),
    ],
)
def test_invalid_input_is_a_failure_not_an_exception(args, phrase) -> None:
    path = flyable_path(*args, *_limits(60.0))
    assert not path.ok and phrase in path.message
    assert path.s.shape == (0,) and math.isnan(path.length)


def test_bad_limits_nodes_and_turn() -> None:
    assert "kappa_max must be positive" in flyable_path(-4000.0, 0.0, 0.0, 0.0, 5000.0, 0.0, 1e-5).message
    assert "nodes must be a positive integer" in flyable_path(-4000.0, 0.0, 0.0, 0.0, 5000.0, 1e-3, 1e-5, 0).message
    for turn in (2, 0.5, True, "left"):
        assert "turn must be" in flyable_path(-4000.0, 0.0, 0.0, 0.0, 5000.0, 1e-3, 1e-5, 100, turn).message
    assert math.isnan(shortest_flyable_length(0.0, 0.0, math.nan, 0.0, 1e-3, 1e-5))


NO_PATH = [
    Case(-1000.0, 0.0, 0.0, 80.0, 0.0, 3000.0),  # near field: no path of this length
    Case(-1300.0, 1549.0, -1.254, 77.6, math.radians(7.5), 5185.0),  # the envelope's unbuilt states
    Case(-1397.0, -804.0, 1.505, 67.4, math.radians(4.0), 5866.0),
    Case(-11237.0, -1349.0, -1.513, 30.0, math.radians(28.0), 178190.0),  # 15 x the distance at 30 m/s
]
"""States with no path at nodes=100: the search tries everything its budget allows."""


def _tight(n: int, seed: int) -> list[Case]:
    """Near-Dubins states: L within 5 % above the shortest buildable length."""
    rng = np.random.default_rng(seed)
    cases = []
    for case in _envelope(n, seed):
        shortest = case.shortest()
        if math.isfinite(shortest):
            length = shortest * (1.0 + rng.uniform(0.0, 0.05))
            cases.append(Case(case.x0, case.y0, case.psi0, case.airspeed, case.bank0, length))
    return cases


def _best_ms(case: Case, repeats: int = 3) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        case.fly()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def test_cheap_enough_to_run_inside_a_plan() -> None:
    """Best of 3 calls per state (the machine may be shared): 200 envelope states, 100 near-Dubins
    states and the states with no path. The module docstring quotes these figures."""
    NO_PATH[0].fly()  # the first call pays for lazy imports
    for label, cases in (
        ("envelope", _envelope(200, SEED + 1)),
        ("near-Dubins", _tight(100, SEED + 7)),
        ("no path", NO_PATH),
    ):
        ms = np.array([_best_ms(case) for case in cases])
        print(
            f"\nflyable_path at nodes=100, {label}: median {np.median(ms):.2f} ms, p90 {np.percentile(ms, 90):.2f}, "
            f"p99 {np.percentile(ms, 99):.2f}, max {ms.max():.2f}",
            end="",
        )
        if label == "envelope":
            assert np.median(ms) < 5.0  # ~0.5 ms measured
        else:
            assert ms.max() < 30.0  # bounded search: ~3 ms measured (10-60 ms before the budget)


class _Counts:
    """Counts of the search's scans, root searches, scalar word evaluations and samplings."""

    def __init__(self, monkeypatch) -> None:
        self.scans = self.roots = self.words = self.samplings = 0
        for name, counter in (("_scan", "scans"), ("_root", "roots"), ("_word", "words"), ("_sample", "samplings")):
            monkeypatch.setattr(geometric, name, self._counted(getattr(geometric, name), counter))

    def _counted(self, function, counter: str):
        def counted(*args, **kwargs):
            setattr(self, counter, getattr(self, counter) + 1)
            return function(*args, **kwargs)

        return counted


@pytest.mark.parametrize("case", NO_PATH)
def test_the_search_is_bounded_where_no_path_is_built(case, monkeypatch) -> None:
    """Two vectorised scans, at most ROOT_BUDGET root searches of at most ROOT_ITERATIONS steps, as
    many samplings, REFINE_BUDGET refinements of REFINE_STEPS scalar words (a scalar word per
    step, plus one per root to check it)."""
    counts = _Counts(monkeypatch)
    path = case.fly()
    assert not path.ok
    assert counts.scans <= 2 and counts.roots <= geometric.ROOT_BUDGET
    assert counts.samplings <= counts.roots
    refining = geometric.REFINE_BUDGET * geometric.REFINE_STEPS
    assert counts.words <= counts.roots * (geometric.ROOT_ITERATIONS + 2) + refining
    print(f"\n{counts.scans} scans, {counts.roots} roots, {counts.words} scalar words, {counts.samplings} samplings")


def test_a_typical_state_takes_one_scan_and_one_root(monkeypatch) -> None:
    counts = _Counts(monkeypatch)
    assert Case(3000.0, -4000.0, 2.0, 50.0, math.radians(12.0), 16000.0).fly().ok
    assert (counts.scans, counts.roots, counts.samplings) == (1, 1, 1)


def test_the_compiled_scan_matches_the_scalar_words() -> None:
    """Every member of every family at every level, each of the 8 words: the same existence,
    the same length to 1e-12 and the same turning as the scalar construction the roots use."""
    for case in _envelope(12, SEED + 2) + [Case(-1000.0, 0.0, 0.0, 80.0, 0.0, 3000.0)]:
        search = geometric._Search(
            (case.x0, case.y0, case.psi0), case.kappa0, case.length, _limits(case.airspeed), 100, 0
        )
        for level in range(len(search.levels)):
            families = search.final(level) + search.others(level)
            with np.errstate(all="ignore"):
                scan = geometric._scan(families)
            column = 0
            for family in families:
                for lam in family.grid:
                    setting = family.member(float(lam))
                    for w, name in enumerate(geometric.WORDS):
                        word = geometric._word(name, setting, family.shape)
                        assert (word is None) == math.isnan(scan.length[w, column]), (family.label, lam, name)
                        if word is not None:
                            assert scan.length[w, column] == pytest.approx(setting.extra + word.length, rel=1e-12)
                            turning = setting.turning + sum(delta for _, delta in word.turns)
                            scanned = scan.turning[column] + scan.deflections[:, w, column].sum()
                            assert scanned == pytest.approx(turning, abs=1e-9)
                    column += 1


def test_the_scans_fresnel_series_is_scipys_to_rounding() -> None:
    """_geometric_scan.fresnel_small against scipy.special.fresnel over its whole range (an elementary
    turn's sqrt(delta / pi) < sqrt 2), NaN outside it."""
    x = np.linspace(0.0, _geometric_scan.FRESNEL_X_MAX, 4001)
    series = np.array([_geometric_scan.fresnel_small(float(v)) for v in x])
    np.testing.assert_allclose(series, np.column_stack(fresnel(x)), rtol=0.0, atol=2e-15)
    for outside in (-1e-12, _geometric_scan.FRESNEL_X_MAX * (1.0 + 1e-12), math.nan):
        assert all(math.isnan(v) for v in _geometric_scan.fresnel_small(outside))


def test_a_checked_level_is_its_unchecked_twin_without_the_unresolved_turns() -> None:
    """The levels 'limits snapped, resolved elementary turns only' and 'limits snapped, any' are
    scanned once (_twin_scan): the derived lengths equal a direct scan of the checked level."""
    compared = 0
    for case in _envelope(40, SEED + 3):
        search = geometric._Search(
            (case.x0, case.y0, case.psi0), case.kappa0, case.length, _limits(case.airspeed), 100, 0
        )
        families = [f for level in range(1, len(search.levels)) for f in search.final(level) + search.others(level)]
        scanned = [f for f in families if f.level not in search.twins]
        with np.errstate(all="ignore"):
            twin = geometric._twin_scan(geometric._scan(scanned), scanned, families, search.twins)
            direct = geometric._scan(families)
        for level in search.twins:
            columns = np.isin(twin.family, [i for i, f in enumerate(families) if f.level == level])
            np.testing.assert_allclose(twin.length[:, columns], direct.length[:, columns], rtol=1e-12)
            compared += columns.sum()
    assert compared > 0


def test_the_chord_deficit_bound_is_below_the_sampled_one() -> None:
    """_chord_deficit rejects a candidate without sampling it: it must never exceed L - polyline."""
    checked = 0
    for case in _envelope(60, SEED + 4):
        path = case.fly()
        if path.ok:
            polyline = float(np.hypot(np.diff(path.x), np.diff(path.y)).sum())
            assert geometric._chord_deficit(list(path.segments), case.length, 100) <= case.length - polyline + 1e-9
            checked += 1
    assert checked > 50


@pytest.mark.parametrize("turn", [1, -1])
def test_the_turn_option_builds_only_paths_turning_that_way(turn) -> None:
    """+1: net left (psi[-1] > psi[0]); -1: net right or none. A state with no such path of
    the length says so (the other way round is usually 2 pi R longer)."""
    cases = _envelope(150, SEED + 5)
    built = 0
    for case in cases:
        path = case.fly(turn=turn)
        if path.ok:
            built += 1
            assert _verify(case, path).ok, _verify(case, path).failures
            net = path.psi[-1] - path.psi[0]
            assert (net > 0.0) if turn > 0 else (net <= 0.0)
            assert path.turn_direction == (1 if turn > 0 else (-1 if net < 0.0 else 0))
        else:
            assert "turning left" in path.message if turn > 0 else "turning right or not at all" in path.message
    print(f"\nturn {turn:+d}: {built}/{len(cases)} built")
    assert built >= 0.9 * len(cases)  # 94-98 % measured


def test_straight_in_on_the_centreline_turning_left_flies_an_orbit() -> None:
    """The planner's branches: no net turn counts as right (psi0 mod 2 pi in [0, 2 pi)), so a left
    path from straight in must turn 2 pi."""
    case = Case(-8000.0, 0.0, 0.0, 60.0, 0.0, 8000.0 + 2.5 * math.pi * radius_for(60.0, MAX_BANK))
    right, left = case.fly(turn=-1), case.fly(turn=1)
    assert right.ok and right.psi[-1] <= 0.0 and _verify(case, right).ok
    assert left.ok and left.psi[-1] == pytest.approx(TWO_PI) and _verify(case, left).ok
    straight = Case(-8000.0, 0.0, 0.0, 60.0, 0.0, 8000.0).fly(turn=-1)
    assert straight.ok and straight.turn_direction == 0


@pytest.mark.parametrize("index", range(8))
def test_lengths_in_units_of_the_distance_give_the_same_path(index) -> None:
    """The planner calls flyable_path nondimensionally (x0**2 + y0**2 = 1, kappa in 1 / distance):
    every tolerance is relative, so the path is the metric one scaled, to rounding."""
    case = _envelope(8, SEED + 6)[index]
    kappa_max, sigma_max = _limits(case.airspeed)
    d = case.distance
    metric = case.fly()
    unit = flyable_path(
        case.x0 / d, case.y0 / d, case.psi0, case.kappa0 * d, case.length / d, kappa_max * d, sigma_max * d * d
    )
    assert unit.ok == metric.ok and unit.message == metric.message
    np.testing.assert_allclose(unit.x * d, metric.x, rtol=0.0, atol=1e-9 * case.length)
    np.testing.assert_allclose(unit.y * d, metric.y, rtol=0.0, atol=1e-9 * case.length)
    np.testing.assert_allclose(unit.psi, metric.psi, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(unit.kappa / d, metric.kappa, rtol=1e-9, atol=1e-15)
