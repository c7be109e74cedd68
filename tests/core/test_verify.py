"""The independent plan check (homotopy_core.approach.verify): accepts exact paths, rejects corrupted ones.

The reference path is a clothoid-arc-clothoid left turn and a straight, integrated here with
scipy's DOP853 (not with the Fresnel integrals of homotopy_core.approach.geometric) and sampled at
201 points; each corruption breaks one check and must be reported with its number. The
heading change must be np.unwrap's to the bit, and a call must stay cheap (run with ``-s``
for the cost).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from homotopy_core.approach.verify import HEADING_INTEGRAL_TOL, Verification, verify_path
from homotopy_core.scaling import STANDARD_GRAVITY

G = STANDARD_GRAVITY
V = 60.0
MAX_BANK = math.radians(30.0)
MAX_ROLL_RATE = math.radians(20.0)
START = (-4000.0, 1500.0, -0.4)

RAMP, ARC, STRAIGHT = 200.0, 600.0, 2200.0
"""Segment lengths [m] of the reference turn: clothoid, arc, clothoid, straight."""
KAPPA = 1.5e-3
"""Arc curvature [1/m]: 28.8 deg of bank at 60 m/s; roll rate 9.5 deg/s on the clothoids."""
LENGTH = 2.0 * RAMP + ARC + STRAIGHT
SAMPLES = 201
TWO_PI = 2.0 * math.pi


def _kappa(s: np.ndarray) -> np.ndarray:
    return np.interp(s, [0.0, RAMP, RAMP + ARC, 2.0 * RAMP + ARC, LENGTH], [0.0, KAPPA, KAPPA, 0.0, 0.0])


def _rate(s: np.ndarray) -> np.ndarray:
    sigma = KAPPA / RAMP
    return np.select([s < RAMP, s < RAMP + ARC, s < 2.0 * RAMP + ARC], [sigma, 0.0, -sigma], 0.0)


def _reference() -> dict[str, np.ndarray]:
    """The sampled reference path, its bank for a coordinated turn at V, and its end pose."""
    s = np.linspace(0.0, LENGTH, SAMPLES)
    kappa_scalar = lambda t: float(_kappa(np.array([t]))[0])  # noqa: E731
    rhs = lambda t, z: [kappa_scalar(t), math.cos(z[0]), math.sin(z[0])]  # noqa: E731
    sol = solve_ivp(
        rhs,
        (0.0, LENGTH),
        [START[2], START[0], START[1]],
        method="DOP853",
        t_eval=s,
        rtol=1e-12,
        atol=1e-9,
        max_step=10.0,
    )
    psi, x, y = sol.y
    kappa = _kappa(s)
    return {"s": s, "x": x, "y": y, "psi": psi, "kappa": kappa, "u": _rate(s), "bank": np.arctan(-kappa * V**2 / G)}


@pytest.fixture(scope="module")
def path() -> dict[str, np.ndarray]:
    return _reference()


def _arguments(path: dict[str, np.ndarray], **override) -> tuple[list, dict]:
    """verify_path's arrays and options for ``path`` (ending where it ends), with ``override``."""
    arrays = [override.pop(name, path[name]) for name in ("s", "x", "y", "psi", "kappa", "u", "bank")]
    end = (float(path["x"][-1]), float(path["y"][-1]), float(path["psi"][-1]))
    options = {
        "start": START,
        "end": end,
        "length": LENGTH,
        "airspeed": V,
        "max_bank": MAX_BANK,
        "max_roll_rate": MAX_ROLL_RATE,
    } | override
    return arrays, options


def _check(path: dict[str, np.ndarray], **override) -> Verification:
    arrays, options = _arguments(path, **override)
    return verify_path(*arrays, **options)


def test_accepts_a_finely_integrated_clothoid_arc_clothoid_path(path) -> None:
    result = _check(path)
    assert result.ok, result.failures
    assert result.failures == ()
    assert result.start_error == 0.0
    assert result.max_bank == pytest.approx(math.atan(KAPPA * V**2 / G))
    assert result.max_roll_rate == pytest.approx(V**3 * KAPPA / RAMP / G)
    assert result.heading_mismatch < 1e-3


def test_accepts_an_exact_straight_line_and_wrapped_headings() -> None:
    s = np.linspace(0.0, 5000.0, 11)
    zero = np.zeros_like(s)
    result = verify_path(
        s,
        s - 5000.0,
        zero,
        zero + 4.0 * math.pi,
        zero,
        zero,
        zero,
        start=(-5000.0, 0.0, 0.0),
        end=(0.0, 0.0, 0.0),
        length=5000.0,
        airspeed=V,
        max_bank=MAX_BANK,
        max_roll_rate=MAX_ROLL_RATE,
    )
    assert result.ok, result.failures


def test_frame_free_a_rotated_and_translated_copy_passes(path) -> None:
    """The same path in an ENU frame: runway course 1.1 rad, threshold at (300, -7000); psi wrapped."""
    course, shift = 1.1, np.array([300.0, -7000.0])
    c, s = math.cos(course), math.sin(course)
    x, y = c * path["x"] - s * path["y"] + shift[0], s * path["x"] + c * path["y"] + shift[1]
    psi = (path["psi"] + course + math.pi) % (2.0 * math.pi) - math.pi
    start = (c * START[0] - s * START[1] + shift[0], s * START[0] + c * START[1] + shift[1], START[2] + course)
    end = (float(x[-1]), float(y[-1]), float(path["psi"][-1] + course))
    result = _check(path, x=x, y=y, psi=psi, start=start, end=end)
    assert result.ok, result.failures


@pytest.mark.parametrize(
    ("corruption", "phrase"),
    [
        ({"start": (START[0] + 2.0, START[1], START[2])}, "starts 2 m from the aircraft position"),
        ({"start": (START[0], START[1], START[2] + 0.02)}, "starts 0.02 rad off the aircraft heading"),
        ({"max_bank": math.radians(25.0)}, "banks 28.84 deg (limit 25 deg)"),
        ({"max_roll_rate": math.radians(5.0)}, "rolls at 9.465 deg/s (limit 5 deg/s)"),
        ({"length": 1.01 * LENGTH}, "polyline length"),
        ({"length": 1.01 * LENGTH}, "arc length ends at 3200 m, not 3232 m"),
    ],
)
def test_rejects_a_wrong_state_or_limit(path, corruption, phrase) -> None:
    result = _check(path, **corruption)
    assert not result.ok
    assert any(phrase in failure for failure in result.failures), result.failures


def test_rejects_an_end_away_from_the_threshold_with_the_distance(path) -> None:
    end = (float(path["x"][-1]) + 3.2, float(path["y"][-1]), float(path["psi"][-1]))
    result = _check(path, end=end)
    assert result.failures == ("ends 3.2 m from the threshold (tolerance 1 m)",)
    assert result.end_error == pytest.approx(3.2)


def test_rejects_an_end_heading_off_the_runway_course(path) -> None:
    psi = path["psi"].copy()
    psi[-1] += math.radians(0.3)
    result = _check(path, psi=psi)
    assert any("ends 0.3 deg off the runway course" in f for f in result.failures), result.failures


def test_rejects_bank_beyond_the_limit_in_the_data(path) -> None:
    bank = path["bank"].copy()
    bank[100] = -0.6  # 34 deg; kappa changed to match, so only the limit fails
    kappa = path["kappa"].copy()
    kappa[100] = -math.tan(bank[100]) * G / V**2
    result = _check(path, bank=bank, kappa=kappa)
    assert [f for f in result.failures if "banks" in f] == ["banks 34.38 deg (limit 30 deg)"]


def test_rejects_roll_rate_beyond_the_limit_in_the_data(path) -> None:
    result = _check(path, u=3.0 * path["u"])
    assert result.failures == ("rolls at 28.39 deg/s (limit 20 deg/s)",)


def test_rejects_curvature_that_does_not_integrate_to_the_heading(path) -> None:
    kappa = 1.02 * path["kappa"]
    result = _check(path, kappa=kappa, bank=np.arctan(-kappa * V**2 / G))
    assert len(result.failures) == 1 and "differs from the heading change" in result.failures[0]
    assert result.heading_mismatch > HEADING_INTEGRAL_TOL


def test_rejects_a_bank_that_does_not_match_the_curvature(path) -> None:
    result = _check(path, bank=path["bank"] + 1e-6)
    assert len(result.failures) == 1 and "bank does not match the curvature" in result.failures[0]


@pytest.mark.parametrize(
    ("name", "values", "phrase"),
    [
        ("s", lambda s: s + 1.0, "arc length starts at 1 m, not 0"),
        ("s", lambda s: np.concatenate((s[:5], s[4:-1])), "not strictly increasing"),
    ],
)
def test_rejects_a_bad_arc_length_grid(path, name, values, phrase) -> None:
    result = _check(path, **{name: values(path[name])})
    assert any(phrase in f for f in result.failures), result.failures


@pytest.mark.parametrize("name", ["s", "x", "y", "psi", "kappa", "u", "bank"])
def test_rejects_nan_in_any_array(path, name) -> None:
    bad = path[name].copy()
    bad[7] = math.nan
    result = _check(path, **{name: bad})
    assert result.failures == (f"non-finite values in {name}",)
    assert math.isnan(result.end_error)


@pytest.mark.parametrize(
    ("override", "phrase"),
    [
        ({"x": np.zeros(5)}, "differ in shape"),
        ({"s": [[0.0, 1.0]]}, "differ in shape"),
        ({"x": "abc"}, "not numeric"),
        ({"u": None}, "differ in shape"),
        ({"airspeed": 0.0}, "airspeed must be a positive finite number"),
        ({"airspeed": "fast"}, "airspeed must be a positive finite number"),
        ({"length": math.inf}, "length must be a positive finite number"),
        ({"start": (0.0, 0.0)}, "start must be a finite pose"),
        ({"start": None}, "start must be a pose"),
        ({"end": (0.0, math.nan, 0.0)}, "end must be a finite pose"),
    ],
)
def test_malformed_input_is_a_failure_not_an_exception(path, override, phrase) -> None:
    result = _check(path, **override)
    assert not result.ok
    assert any(phrase in f for f in result.failures), result.failures


def test_single_sample_and_absurd_numbers_do_not_raise() -> None:
    one = np.zeros(1)
    result = verify_path(
        one,
        one,
        one,
        one,
        one,
        one,
        one,
        start=(0, 0, 0),
        end=(0, 0, 0),
        length=1.0,
        airspeed=V,
        max_bank=MAX_BANK,
        max_roll_rate=MAX_ROLL_RATE,
    )
    assert result.failures == ("the path arrays must have shape (n,) with n >= 2, got (1,)",)
    s = np.linspace(0.0, 10.0, 3)
    z = np.zeros(3)
    huge = verify_path(
        s,
        s,
        z,
        z,
        z,
        z + 1.0,
        z,
        start=(0, 0, 0),
        end=(10, 0, 0),
        length=10.0,
        airspeed=1e200,
        max_bank=MAX_BANK,
        max_roll_rate=MAX_ROLL_RATE,
    )
    assert not huge.ok and any("rolls at" in f for f in huge.failures)


def _trapezoid(s: np.ndarray, kappa: np.ndarray) -> float:
    return float(np.sum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s)))


@pytest.mark.parametrize("seed", range(4))
def test_the_heading_change_is_np_unwrap_s_to_the_bit(path, seed) -> None:
    """Wrapped, shifted by 2 pi k and by exactly +-pi steps: heading_mismatch is computed from
    np.unwrap's psi[-1] - psi[0] exactly, however the headings are presented."""
    rng = np.random.default_rng(seed)
    psi = path["psi"] + TWO_PI * rng.integers(-3, 4)
    variants = [
        (psi + math.pi) % TWO_PI - math.pi,  # wrapped to [-pi, pi), as the planner publishes ENU headings
        psi + TWO_PI * rng.integers(-2, 3, psi.shape),  # any branch per sample
        np.where(rng.random(psi.shape) < 0.3, psi + math.pi, psi),  # steps of exactly pi
        rng.choice([-math.pi, 0.0, math.pi], psi.shape) + psi[0],
    ]
    for headings in variants:
        result = _check(path, psi=headings, end=(float(path["x"][-1]), float(path["y"][-1]), float(headings[-1])))
        unwrapped = np.unwrap(headings)
        expected = abs(_trapezoid(path["s"], path["kappa"]) - float(unwrapped[-1] - unwrapped[0]))
        assert result.heading_mismatch == expected


def test_lists_and_arrays_give_the_same_verification(path) -> None:
    as_lists = {name: path[name].tolist() for name in ("s", "x", "y", "psi", "kappa", "u", "bank")}
    assert _check(as_lists) == _check(path)


def test_cheap_enough_for_every_plan(path) -> None:
    """Best of 20 passes over 100 calls at n = 101 (the planner's nodes = 100); ~30-40 us measured."""
    idx = np.linspace(0, SAMPLES - 1, 101).round().astype(int)
    arrays, options = _arguments({name: values[idx] for name, values in path.items()})
    best = math.inf
    for _ in range(20):
        t0 = time.perf_counter()
        for _ in range(100):
            verify_path(*arrays, **options)
        best = min(best, (time.perf_counter() - t0) / 100)
    print(f"\nverify_path at n = 101: {best * 1e6:.1f} us per call (best of 20 x 100)")
    assert best < 200e-6
