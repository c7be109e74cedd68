"""Compiled scan of the geometric path's families (see :mod:`homotopy_core.approach.geometric`).

Every member of the lengthening families with each of the 8 CC words, one member at a time:
the construction of ``geometric._csc`` and ``geometric._ccc`` on complex positions, then the
turn lengths of ``geometric._turn_length``. A member is described by its family's row, a float
array laid out as :data:`ROW_FIELDS`, and its parameter lam::

    rows      (families, len(ROW_FIELDS))    one row per family
    family    (members,)                     index of the member's row
    lam       (members,)                     the member's parameter
    ->
    length       (8, members)                path length [m], NaN where the word does not exist
    deflections  (3, 8, members)             first, last and middle turn [rad] (middle 0 for CSC)
    psi          (members,)                  heading at the word's origin [rad]
    turning      (members,)                  deflections of the pieces before the word [rad]
    unresolved   (8, members)                an elementary turn that a checked spacing does not resolve

The words are in ``geometric.WORDS`` order: LSL RSR LSR RSL (CSC, 0-3), LRLa LRLb RLRa RLRb
(CCC, 4-7).
"""

from __future__ import annotations

import math

import numba
import numpy as np

ROW_FIELDS = (
    "base_x", "base_y", "base_psi", "rotation", "circle_along", "circle_side", "advance", "goal_advance",
    "extra", "extra_rate", "dogleg_turn", "turning", "entry_along", "entry_side", "direction", "least",
    "remaining", "kappa", "sigma", "radius", "mu", "ramp", "regular", "along", "side", "spacing", "check",
)  # fmt: skip
"""Columns of a family's row.

A member of parameter lam has its word's origin at heading ``base_psi + rotation lam`` and position
``base + circle_along (c, s) + circle_side (s, -c) + advance lam (c, s)`` ((c, s): that heading),
its goal at ``(-goal_advance lam, 0)``, heading 0, and the pieces outside the word
``extra + extra_rate lam`` long (plus a turn of lam where ``dogleg_turn``), which turn by
``turning + dogleg_turn lam``. Then:

- ``entry_along``, ``entry_side``: offset of the origin's CC circle (the entry shape's along, side);
- ``direction``: 0, or the direction of a continued first turn (``geometric._Start``), ``least``
  its least deflection and ``remaining`` its entry clothoid ahead of the aircraft [m] (0 otherwise);
- ``kappa`` ... ``spacing``: the fields of ``geometric._Shape``, in its order;
- ``check``: the spacing the elementary turns of a checked twin level must be resolved on (0: no
  twin), see ``geometric._twin_scan``.
"""
(BASE_X, BASE_Y, BASE_PSI, ROTATION, CIRCLE_ALONG, CIRCLE_SIDE, ADVANCE, GOAL_ADVANCE, EXTRA, EXTRA_RATE,
 DOGLEG_TURN, TURNING, ENTRY_ALONG, ENTRY_SIDE, DIRECTION, LEAST, REMAINING, KAPPA, SIGMA, RADIUS, MU, RAMP,
 REGULAR, ALONG, SIDE, SPACING, CHECK) = range(len(ROW_FIELDS))  # fmt: skip

WORDS_COUNT = 8
FIRST = np.array([1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0, -1.0])
"""Direction of each word's first turn."""
LAST = np.array([1.0, -1.0, -1.0, 1.0, 1.0, 1.0, -1.0, -1.0])
"""Direction of each word's last turn."""
INNER = np.array([0.0, 0.0, 2.0, 2.0])
"""CSC words: the tangent crosses between the circles (turns of opposite directions), 2 sides across."""
MIDDLE = np.array([1.0, -1.0, 1.0, -1.0])
"""CCC words: which of the two middle circles (a, b)."""

TWO_PI = 2.0 * math.pi
FRESNEL_TERMS = 15
"""Terms of each Fresnel series: (pi x**2 / 2)**k / k! < 1e-17 beyond k = 2 FRESNEL_TERMS for x**2 <= 2."""
FRESNEL_X_MAX = math.sqrt(2.0)
"""Largest argument of :func:`fresnel_small` (an elementary turn deflects < 2 pi: x = sqrt(delta / pi))."""
_SERIES = np.array([(-1.0) ** (k // 2) / (math.factorial(k) * (2 * k + 1)) for k in range(2 * FRESNEL_TERMS)])
FRESNEL_C = _SERIES[0::2].copy()
"""C(x) = x sum_n FRESNEL_C[n] z**(2n), z = pi x**2 / 2: (-1)**n / ((2n)! (4n + 1))."""
FRESNEL_S = _SERIES[1::2].copy()
"""S(x) = x z sum_n FRESNEL_S[n] z**(2n): (-1)**n / ((2n + 1)! (4n + 3))."""


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def fresnel_small(x: float) -> tuple:
    """(S(x), C(x)), the Fresnel integrals of ``scipy.special.fresnel``, for 0 <= x <= FRESNEL_X_MAX.

    The power series of C + i S = x sum_k (i z)**k / (k! (2k + 1)), z = pi x**2 / 2, to a fixed
    number of terms by Horner's rule: within a few ulp of scipy there (tests). NaN outside the range.
    """
    if not 0.0 <= x <= FRESNEL_X_MAX:
        return np.nan, np.nan
    z = 0.5 * math.pi * x * x
    z2 = z * z
    c, s = FRESNEL_C[-1], FRESNEL_S[-1]
    for n in range(FRESNEL_TERMS - 2, -1, -1):
        c = c * z2 + FRESNEL_C[n]
        s = s * z2 + FRESNEL_S[n]
    return x * z * s, x * c


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def deflection(signed: float) -> float:
    """``d (heading_to - heading_from)`` in [0, 2 pi); a value that rounds to 2 pi (or just below 0) is 0."""
    a = signed - TWO_PI * math.floor(signed * (1.0 / TWO_PI))
    return 0.0 if (a >= TWO_PI or a < 0.0) else a  # NaN (no word) stays NaN


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def turn_length(delta: float, row: np.ndarray, round_tol: float, elementary_tol: float) -> tuple:
    """(length [m] of the CC turn of deflection delta, NaN if it cannot be built; whether it is an
    elementary turn the row's ``check`` spacing does not resolve)."""
    if delta >= row[REGULAR]:
        return (delta - row[REGULAR]) / row[KAPPA] + 2.0 * row[RAMP], False
    if delta <= 0.0:
        return 2.0 * row[ALONG], False
    if not delta < min(row[REGULAR], TWO_PI):
        return np.nan, False  # also NaN: no word
    # length 2 sqrt(delta / k), k = 4 pi d1**2 / chord**2 (geometric._elementary_sharpness), d1 / chord = ratio
    half, root = 0.5 * delta, math.sqrt(delta * (1.0 / math.pi))
    fs, fc = fresnel_small(root)
    sin_half, cos_half = math.sin(half), math.cos(half)
    chord = sin_half * row[SIDE] + cos_half * row[ALONG]  # half the chord, R_Omega sin(half + mu)
    ratio = 0.5 * (cos_half * fc + sin_half * fs) / chord
    sharp = 4.0 * math.pi * ratio * ratio
    limit = min(row[SIGMA] * (1.0 + round_tol), 4.0 * elementary_tol / row[SPACING] ** 2)
    if not (chord > 0.0 and sharp <= limit):
        return np.nan, False
    return root / abs(ratio), sharp * row[CHECK] ** 2 > 4.0 * elementary_tol


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def word_turns(w: int, v: complex, psi: float, row: np.ndarray, round_tol: float, outer: float) -> tuple:
    """(first, last, middle deflection [rad], straight [m]) of word w from the first circle to the last
    (``v``: between their centres; ``outer``: atan2(side, along)); NaN where the word does not exist.
    CSC: middle 0; CCC: straight 0."""
    dist2 = v.real * v.real + v.imag * v.imag
    if w < 4:  # CSC: the tangent's heading and straight
        cross = INNER[w] * row[SIDE]
        tangent = math.sqrt(dist2 - cross * cross) if dist2 >= cross * cross else np.nan
        phi = math.atan2(v.imag, v.real) - math.atan2(LAST[w] * cross, tangent)
        straight = tangent - 2.0 * row[ALONG]
        straight = max(straight, 0.0) if straight >= -round_tol * row[RADIUS] else np.nan
        return deflection(FIRST[w] * (phi - psi)), deflection(-LAST[w] * phi), 0.0, straight
    # CCC: the middle circle at 2 R_Omega from both; m: from the first circle to it
    r2 = row[RADIUS] * row[RADIUS]
    if not 0.0 < dist2 <= 16.0 * r2:
        return np.nan, np.nan, np.nan, np.nan
    m = v * complex(0.5, math.sqrt((4.0 * r2 - 0.25 * dist2) / dist2) * MIDDLE[w - 4])
    outer = FIRST[w] * outer  # atan2(-d side, along) = -d atan2(side, along)
    phi12 = math.atan2(m.imag, m.real) + outer
    third = v - m
    phi23 = math.atan2(third.imag, third.real) - outer
    middle = deflection(FIRST[w] * (phi12 - phi23))
    return deflection(FIRST[w] * (phi12 - psi)), deflection(-FIRST[w] * phi23), middle, 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def first_turn_length(first: float, w: int, row: np.ndarray, round_tol: float, elementary_tol: float) -> tuple:
    """(length, unresolved) of the word's first turn. A continued first turn (``direction`` != 0) is
    regular only, in the direction of the current turn; its deflection is checked as an elementary turn
    all the same."""
    length, unresolved = turn_length(first, row, round_tol, elementary_tol)
    if row[DIRECTION] == 0.0:
        return length, unresolved
    if row[DIRECTION] == FIRST[w] and first >= row[LEAST] * (1.0 - round_tol):
        return row[REMAINING] + row[RAMP] + max(first - row[LEAST], 0.0) / row[KAPPA], unresolved
    return np.nan, unresolved


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def scan_member(row: np.ndarray, lam: float, tols: tuple, out: tuple, j: int) -> None:
    """Member j (parameter lam) of the family ``row`` with every word: its columns of ``out``
    (length, deflections, psi, turning, unresolved; module docstring)."""
    length, deflections, psis, turning, unresolved = out
    round_tol, elementary_tol = tols
    psi = row[BASE_PSI] + row[ROTATION] * lam
    heading = complex(math.cos(psi), math.sin(psi))
    origin = complex(row[BASE_X], row[BASE_Y])
    origin += heading * complex(row[CIRCLE_ALONG] + row[ADVANCE] * lam, -row[CIRCLE_SIDE])
    extra = row[EXTRA] + row[EXTRA_RATE] * lam
    bad = False
    if row[DOGLEG_TURN] > 0.0:  # the dogleg's turn of lam: its length is part of extra
        before, bad = turn_length(lam, row, round_tol, elementary_tol)
        extra += before
    goal = complex(-row[GOAL_ADVANCE] * lam - row[ALONG], 0.0)
    outer = math.atan2(row[SIDE], row[ALONG])
    for w in range(WORDS_COUNT):
        # the CC circles entered at the origin (first turn) and left at the goal (last turn)
        entered = origin + heading * row[ENTRY_ALONG] + FIRST[w] * (heading * complex(0.0, row[ENTRY_SIDE]))
        first, last, middle, straight = word_turns(w, goal + complex(0.0, LAST[w] * row[SIDE]) - entered, psi,
                                                   row, round_tol, outer)
        a, bad_a = first_turn_length(first, w, row, round_tol, elementary_tol)
        b, bad_b = turn_length(last, row, round_tol, elementary_tol)
        c, bad_c = turn_length(middle, row, round_tol, elementary_tol) if w >= 4 else (straight, False)
        length[w, j] = extra + a + b + c
        deflections[0, w, j], deflections[1, w, j], deflections[2, w, j] = first, last, middle
        unresolved[w, j] = bad or bad_a or bad_b or bad_c
    psis[j] = psi
    turning[j] = row[TURNING] + row[DOGLEG_TURN] * lam


@numba.njit(cache=True, nogil=True, error_model="numpy")
def scan_words(rows: np.ndarray, family: np.ndarray, lam: np.ndarray, round_tol: float,
               elementary_tol: float) -> tuple:
    """Every member with every word (module docstring for the shapes)."""
    n = lam.shape[0]
    out = (np.empty((WORDS_COUNT, n)), np.empty((3, WORDS_COUNT, n)), np.empty(n), np.empty(n),
           np.empty((WORDS_COUNT, n), dtype=np.bool_))
    for j in range(n):
        scan_member(rows[family[j]], lam[j], (round_tol, elementary_tol), out, j)
    return out
