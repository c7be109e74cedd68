"""Independent check of a published plan: the project's definition of a *verified* plan.

:func:`verify_path` looks only at the sampled path (arc length, position, heading,
curvature, curvature rate, bank) and the poses it must join, never at the solver that made
it, so the planner, the tests and the envelope tool judge a plan the same way. A plan
reported OK that fails this check is a *false OK*.

Checks (tolerances are the module constants below):

- every array finite, one-dimensional, of one shape (n,) with n >= 2;
- the start within ``START_POSITION_TOL`` and ``START_HEADING_TOL`` of the aircraft state;
- the end within ``max(END_POSITION_TOL, END_POSITION_REL_TOL * length)`` of the threshold,
  its heading within ``END_HEADING_TOL`` of the runway course (headings compared wrapped);
- ``s[0] == 0``, s strictly increasing, ``s[-1]`` and the polyline length (sum of the
  chords of (x, y)) within ``LENGTH_REL_TOL`` of ``length``;
- ``|bank| <= max_bank`` and roll rate ``V**3 |u| / (g (1 + tan(bank)**2)) <= max_roll_rate``
  at every sample (relative slack ``LIMIT_REL_SLACK`` for rounding only);
- ``tan(bank) == -kappa V**2 / g`` within ``BANK_TAN_TOL`` (absolute, on the tangent);
- the trapezoid integral of kappa over s equal to the heading change (unwrapped
  ``psi[-1] - psi[0]``) within ``HEADING_INTEGRAL_TOL``;
- with ``glide`` (an engine-out glide), the height the path costs by the glide model
  ``E(bank) = E0 / (1 + f tan(bank)**2)`` (trapezoid of ``ds / E``) equal to the height it may
  spend, within ``max(HEIGHT_TOL, HEIGHT_REL_TOL * height)``.

It works in any planar frame (runway or ENU): the expected start and end poses are given
explicitly. It never raises for bad data: a malformed input gives ``ok=False`` and a reason.

It runs on every plan (and on millions of states in the envelope tool), so each check is a
few whole-array numpy operations, the failure sentences are formatted only for the checks
that fail, and the unwrapped heading change is computed from the steps of magnitude >= pi
alone (the same numbers as ``np.unwrap``, to the bit). About 30-40 us per call at n = 101
on a shared 2-core VM (``python -m pytest tests/core/test_verify.py -q -s -k cheap``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scaling import STANDARD_GRAVITY

TWO_PI = 2.0 * math.pi

START_POSITION_TOL = 1.0
"""m: the plan's first sample vs the aircraft position."""
START_HEADING_TOL = 0.01
"""rad: the plan's first heading vs the aircraft heading (wrapped)."""
END_POSITION_TOL = 1.0
"""m: least tolerance on the last sample vs the threshold ..."""
END_POSITION_REL_TOL = 1e-4
"""... which grows to this fraction of the path length."""
END_HEADING_TOL = math.radians(0.2)
"""rad: the last heading vs the runway course (wrapped)."""
LENGTH_REL_TOL = 0.005
"""Relative tolerance on the polyline length and on s[-1] vs the requested length."""
LIMIT_REL_SLACK = 1e-9
"""Relative slack on the bank and roll-rate limits (rounding only)."""
BANK_TAN_TOL = 1e-9
"""Absolute tolerance on tan(bank) + kappa V**2 / g (the tangent is O(1) within the limits)."""
HEADING_INTEGRAL_TOL = 0.01
"""rad: trapezoid integral of kappa over s vs the heading change."""
HEIGHT_TOL = 1.0
"""m: least tolerance on the height a gliding plan costs vs the height it may spend ..."""
HEIGHT_REL_TOL = 0.005
"""... which grows to this fraction of that height."""

ARRAY_NAMES = ("s", "x", "y", "psi", "kappa", "u", "bank")


@dataclass(frozen=True)
class Verification:
    """Outcome of :func:`verify_path`; NaN for a number that could not be measured.

    Attributes
    ----------
    ok : bool
        Every check passed.
    failures : tuple of str
        One sentence per failed check, with the measured number and the tolerance.
    start_error, end_error : float
        Distance [m] of the first / last sample from the expected start / end position.
    start_heading_error, end_heading_error : float
        Absolute wrapped heading difference [rad] at the start / end.
    length_error : float
        Polyline length minus ``length`` [m].
    arc_length_error : float
        ``s[-1]`` minus ``length`` [m].
    max_bank : float
        Largest |bank| [rad].
    max_roll_rate : float
        Largest |roll rate| [rad/s].
    bank_mismatch : float
        Largest |tan(bank) + kappa V**2 / g|.
    heading_mismatch : float
        |trapezoid integral of kappa - (psi[-1] - psi[0])| [rad], psi unwrapped.
    height_error : float
        Height the path costs minus the height it may spend [m] (NaN without ``glide``).
    """

    ok: bool
    failures: tuple[str, ...]
    start_error: float = math.nan
    start_heading_error: float = math.nan
    end_error: float = math.nan
    end_heading_error: float = math.nan
    length_error: float = math.nan
    arc_length_error: float = math.nan
    max_bank: float = math.nan
    max_roll_rate: float = math.nan
    bank_mismatch: float = math.nan
    heading_mismatch: float = math.nan
    height_error: float = math.nan


def _wrapped(a: float) -> float:
    """|a| after wrapping a to [-pi, pi)."""
    return abs((a + math.pi) % TWO_PI - math.pi)


def _arrays(values: tuple[object, ...]) -> tuple[list[np.ndarray], str]:
    """The sample arrays as float arrays of one shape (n,), n >= 2, or a reason."""
    try:
        arrays = [np.asarray(v, dtype=float) for v in values]
    except (TypeError, ValueError, OverflowError) as exc:
        return [], f"the path arrays are not numeric ({exc})"
    shape = arrays[0].shape
    if any(a.shape != shape for a in arrays):
        named = ", ".join(f"{n} {a.shape}" for n, a in zip(ARRAY_NAMES, arrays, strict=True))
        return [], f"the path arrays differ in shape ({named})"
    if len(shape) != 1 or shape[0] < 2:
        return [], f"the path arrays must have shape (n,) with n >= 2, got {shape}"
    if not np.isfinite(np.concatenate(arrays)).all():  # one pass; the names only when something is wrong
        bad = [n for n, a in zip(ARRAY_NAMES, arrays, strict=True) if not np.isfinite(a).all()]
        return [], f"non-finite values in {', '.join(bad)}"
    return arrays, ""


def _scalars_reason(start: object, end: object, numbers: dict[str, object]) -> str:
    """Why the poses or the scalar parameters cannot be used, or ''."""
    for name, pose in (("start", start), ("end", end)):
        try:
            values = [float(v) for v in pose]  # type: ignore[union-attr]
        except (TypeError, ValueError, OverflowError):
            return f"{name} must be a pose (x, y, psi) of numbers"
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            return f"{name} must be a finite pose (x, y, psi), got {pose!r}"
    for name, value in numbers.items():
        try:
            ok = math.isfinite(float(value)) and float(value) > 0.0  # type: ignore[arg-type]
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            return f"{name} must be a positive finite number, got {value!r}"
    return ""


def _glide_reason(glide: object) -> str:
    """Why ``glide`` is not (height, positive ratio, induced share >= 0), or '' (also for None)."""
    if glide is None:
        return ""
    try:
        height, ratio, share = (float(v) for v in glide)  # type: ignore[union-attr]
    except (TypeError, ValueError, OverflowError):
        return f"glide must be (height, ratio, induced share), got {glide!r}"
    if not (math.isfinite(height) and math.isfinite(ratio) and ratio > 0.0 and math.isfinite(share) and share >= 0.0):
        return f"glide must be a finite height, a positive ratio and an induced share >= 0, got {glide!r}"
    return ""


def _boundary(s, x, y, psi, start, end, length) -> tuple[dict[str, float], list[str]]:
    """Start and end pose errors (on Python floats: the same IEEE arithmetic as on numpy scalars, cheaper)."""
    start_error = math.hypot(x.item(0) - start[0], y.item(0) - start[1])
    end_error = math.hypot(x.item(-1) - end[0], y.item(-1) - end[1])
    measured = {
        "start_error": start_error,
        "start_heading_error": _wrapped(psi.item(0) - start[2]),
        "end_error": end_error,
        "end_heading_error": _wrapped(psi.item(-1) - end[2]),
    }
    end_tol = max(END_POSITION_TOL, END_POSITION_REL_TOL * length)
    failures = []
    if not start_error <= START_POSITION_TOL:
        failures.append(f"starts {start_error:.3g} m from the aircraft position (tolerance {START_POSITION_TOL:g} m)")
    if not measured["start_heading_error"] <= START_HEADING_TOL:
        failures.append(
            f"starts {measured['start_heading_error']:.3g} rad off the aircraft heading "
            f"(tolerance {START_HEADING_TOL:g} rad)"
        )
    if not end_error <= end_tol:
        failures.append(f"ends {end_error:.3g} m from the threshold (tolerance {end_tol:.3g} m)")
    if not measured["end_heading_error"] <= END_HEADING_TOL:
        failures.append(
            f"ends {math.degrees(measured['end_heading_error']):.3g} deg off the runway course "
            f"(tolerance {math.degrees(END_HEADING_TOL):g} deg)"
        )
    return measured, failures


def _lengths(ds, x, y, s, length) -> tuple[dict[str, float], list[str]]:
    """Arc-length grid (``ds``: its steps) and polyline length against the requested length."""
    polyline = float(np.hypot(x[1:] - x[:-1], y[1:] - y[:-1]).sum())
    measured = {"length_error": polyline - length, "arc_length_error": float(s[-1]) - length}
    tol = LENGTH_REL_TOL * length
    failures = []
    if s[0] != 0.0:
        failures.append(f"arc length starts at {s[0]:.3g} m, not 0")
    if not (ds > 0.0).all():
        failures.append("arc length is not strictly increasing")
    if not abs(measured["arc_length_error"]) <= tol:
        failures.append(f"arc length ends at {s[-1]:.6g} m, not {length:.6g} m (tolerance {tol:.3g} m)")
    if not abs(measured["length_error"]) <= tol:
        failures.append(f"polyline length {polyline:.6g} m differs from {length:.6g} m (tolerance {tol:.3g} m)")
    return measured, failures


def _limits(kappa, u, bank, airspeed, max_bank, max_roll_rate, g) -> tuple[dict[str, float], list[str]]:
    """Bank and roll-rate limits, and the bank / curvature relation of a coordinated turn."""
    tan_bank = np.tan(bank)
    roll_rate = airspeed**3 * np.abs(u) / (g * (1.0 + tan_bank * tan_bank))
    measured = {
        "max_bank": float(np.abs(bank).max()),
        "max_roll_rate": float(roll_rate.max()),
        "bank_mismatch": float(np.abs(tan_bank + kappa * airspeed**2 / g).max()),
    }
    failures = []
    if not measured["max_bank"] <= max_bank * (1.0 + LIMIT_REL_SLACK):
        failures.append(f"banks {math.degrees(measured['max_bank']):.4g} deg (limit {math.degrees(max_bank):.4g} deg)")
    if not measured["max_roll_rate"] <= max_roll_rate * (1.0 + LIMIT_REL_SLACK):
        failures.append(
            f"rolls at {math.degrees(measured['max_roll_rate']):.4g} deg/s "
            f"(limit {math.degrees(max_roll_rate):.4g} deg/s)"
        )
    if not measured["bank_mismatch"] <= BANK_TAN_TOL:
        failures.append(
            f"bank does not match the curvature: |tan(bank) + kappa V^2/g| = {measured['bank_mismatch']:.3g} "
            f"(tolerance {BANK_TAN_TOL:g})"
        )
    return measured, failures


def _heading_change(psi: np.ndarray) -> float:
    """``psi[-1] - psi[0]`` after ``np.unwrap(psi)``, to the bit, without unwrapping every sample.

    np.unwrap adds to each step of magnitude >= pi the correction that wraps the step to
    [-pi, pi] (+pi for a positive step of exactly pi) and accumulates the corrections in order;
    here only those steps are visited, in the same order and float arithmetic (a wrapped path
    has one per revolution, an unwrapped one none).
    """
    step = psi[1:] - psi[:-1]
    correction = 0.0
    for d in step[np.abs(step) >= math.pi].tolist():
        wrapped = (d + math.pi) % TWO_PI - math.pi
        correction += (math.pi if wrapped == -math.pi and d > 0.0 else wrapped) - d
    return float((psi[-1] + correction) - psi[0])


def _heading_consistency(ds, psi, kappa) -> tuple[dict[str, float], list[str]]:
    """Trapezoid integral of the curvature (``ds``: the arc-length steps) against the unwrapped heading change."""
    turned = float((0.5 * (kappa[1:] + kappa[:-1]) * ds).sum())
    change = _heading_change(psi)
    mismatch = abs(turned - change)
    failures = []
    if not mismatch <= HEADING_INTEGRAL_TOL:
        failures.append(
            f"integrated curvature {turned:.4g} rad differs from the heading change "
            f"{change:.4g} rad by {mismatch:.3g} rad (tolerance {HEADING_INTEGRAL_TOL:g} rad)"
        )
    return {"heading_mismatch": mismatch}, failures


def _height_balance(ds, bank, glide) -> tuple[dict[str, float], list[str]]:
    """The height the path costs by the glide model against the height it may spend."""
    height, ratio, induced_share = glide
    rate = (1.0 + induced_share * np.tan(bank) ** 2) / ratio
    cost = float((0.5 * (rate[1:] + rate[:-1]) * ds).sum())
    error = cost - height
    tol = max(HEIGHT_TOL, HEIGHT_REL_TOL * abs(height))
    failures = []
    if not abs(error) <= tol:
        failures.append(f"costs {cost:.5g} m of height by the glide model, not {height:.5g} m (tolerance {tol:.3g} m)")
    return {"height_error": error}, failures


def verify_path(
    s: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    psi: np.ndarray,
    kappa: np.ndarray,
    u: np.ndarray,
    bank: np.ndarray,
    *,
    start: tuple[float, float, float],
    end: tuple[float, float, float],
    length: float,
    airspeed: float,
    max_bank: float,
    max_roll_rate: float,
    g: float = STANDARD_GRAVITY,
    glide: tuple[float, float, float] | None = None,
) -> Verification:
    """Check a sampled plan against the aircraft state, the runway and the flight limits.

    Parameters
    ----------
    s : array_like, shape (n,)
        Arc length of each sample [m], n >= 2.
    x, y : array_like, shape (n,)
        Position of each sample [m], in the frame of ``start`` and ``end``.
    psi : array_like, shape (n,)
        Track heading [rad] counter-clockwise from +x of that frame; any branch, may be
        wrapped (it is unwrapped here).
    kappa : array_like, shape (n,)
        Curvature [1/m], positive to the left.
    u : array_like, shape (n,)
        Curvature rate d kappa / ds [1/m**2].
    bank : array_like, shape (n,)
        Published bank angle [rad], REP-103 roll (right wing down positive).
    start : tuple of float, shape (3,)
        Aircraft pose (x [m], y [m], heading [rad]).
    end : tuple of float, shape (3,)
        Threshold position and runway course (x [m], y [m], heading [rad]).
    length : float
        Requested path length (downrange) [m].
    airspeed : float
        Speed V [m/s] the plan was made for.
    max_bank : float
        Bank-angle limit [rad].
    max_roll_rate : float
        Roll-rate limit [rad/s].
    g : float
        Gravity [m/s**2].
    glide : tuple of float, shape (3,), optional
        (height [m] the plan may spend, still-air wings-level glide ratio E0, induced share f of
        the drag): check the height balance too (module docstring).

    Returns
    -------
    Verification
        ``ok`` and the failed checks with the measured numbers.
    """
    arrays, reason = _arrays((s, x, y, psi, kappa, u, bank))
    if not reason:
        limits = {"length": length, "airspeed": airspeed, "max_bank": max_bank, "max_roll_rate": max_roll_rate, "g": g}
        reason = _scalars_reason(start, end, limits) or _glide_reason(glide)
    if reason:
        return Verification(False, (reason,))
    s, x, y, psi, kappa, u, bank = arrays
    start_pose, end_pose = tuple(float(v) for v in start), tuple(float(v) for v in end)  # type: ignore[union-attr]
    # numpy scalars: an overflow (absurd airspeed) gives inf and a failed check, not an exception
    length, airspeed, g = np.float64(length), np.float64(airspeed), np.float64(g)
    measured: dict[str, float] = {}
    failures: list[str] = []
    with np.errstate(all="ignore"):
        ds = s[1:] - s[:-1]
        for numbers, failed in (
            _boundary(s, x, y, psi, start_pose, end_pose, length),
            _lengths(ds, x, y, s, length),
            _limits(kappa, u, bank, airspeed, float(max_bank), float(max_roll_rate), g),
            _heading_consistency(ds, psi, kappa),
            _height_balance(ds, bank, glide) if glide is not None else ({}, []),
        ):
            measured.update(numbers)
            failures.extend(failed)
    return Verification(not failures, tuple(failures), **{k: float(v) for k, v in measured.items()})
