"""Dubins shortest path to the threshold: the bound D on the length of any flyable path.

A flyable path has curvature ``|kappa| <= 1 / R`` with ``R = V**2 / (g tan(max_bank))``
(:func:`radius_for`). Dubins (1957) proved that the shortest such path between two poses
is one of six words of at most three pieces, each a turn on a circle of radius R (L: left,
R: right) or a straight (S): LSL, RSR, LSR, RSL, RLR, LRL. A roll-rate limit or an initial
bank only removes paths, so the Dubins length D from the aircraft's pose (x0, y0, psi0) to
the threshold (0, 0, heading 0) is a lower bound on the length of every flyable path: a
downrange shorter than D has no solution.

Method: the closed-form word lengths of Shkel & Lumelsky (2001), in the normalised frame
where the start is at the origin, the goal at (d, 0) with ``d = distance / R`` and the
headings are ``alpha`` and ``beta`` measured from the start-to-goal direction. Each word
gives its three segment lengths (turn angles, or the straight's length over R) or does not
exist; D is R times the smallest total. The squared distances between the turn circles
are evaluated as sums of squares (not as 2 + d**2 - 2 cos(alpha - beta) + ..., which
cancels for d << 1), so D is exact to rounding. Circles that coincide within rounding
give a single arc, circles that touch (or lie 4 R apart) within rounding a straight (or a
middle arc) at its limit: the shorter reading, so D stays a lower bound. Pure ``math`` on
floats: about 5 us per call (see ``tests/core/test_dubins.py``).

Conventions (runway frame): heading counter-clockwise from +x, the threshold at the
origin, landing toward +x; a left turn is counter-clockwise.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..scaling import STANDARD_GRAVITY

TWO_PI = 2.0 * math.pi

WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
"""The six Dubins words, in the order they are tried (ties go to the first)."""
ROUND = 1e-12
"""Relative rounding allowed in a squared length before a word is taken not to exist."""
COINCIDENT = 1e-9
"""Circles closer than this (over R) are one circle: an LSL / RSR word is then one arc."""


class DubinsPath(NamedTuple):
    """A Dubins shortest path to the threshold.

    Attributes
    ----------
    word : str
        One of :data:`WORDS`, e.g. ``"LSR"``: the turn direction or straight of each piece.
    segments : tuple of float, shape (3,)
        Length [m] of each piece in flight order (a turn's length is R times its angle).
    length : float
        Total length D [m].
    """

    word: str
    segments: tuple[float, float, float]
    length: float


def radius_for(airspeed: float, max_bank: float, g: float = STANDARD_GRAVITY) -> float:
    """Smallest turn radius [m] of a level coordinated turn: ``V**2 / (g tan(max_bank))``.

    Parameters
    ----------
    airspeed : float
        True airspeed V [m/s].
    max_bank : float
        Bank-angle limit [rad], in (0, pi/2).
    g : float
        Gravity [m/s**2].
    """
    return airspeed**2 / (g * math.tan(max_bank))


def _mod2pi(angle: float) -> float:
    """``angle`` in [0, 2 pi); a value that rounds to 2 pi is taken as 0 (no turn)."""
    a = angle % TWO_PI
    return 0.0 if a >= TWO_PI else a


class _Normalised(NamedTuple):
    """The problem in the start-to-goal frame, lengths over R (Shkel & Lumelsky)."""

    d: float
    alpha: float
    beta: float
    sa: float
    ca: float
    sb: float
    cb: float
    cab: float


def _normalise(x0: float, y0: float, psi0: float, radius: float) -> _Normalised:
    theta = math.atan2(-y0, -x0)
    alpha = _mod2pi(psi0 - theta)
    beta = _mod2pi(-theta)
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    return _Normalised(math.hypot(x0, y0) / radius, alpha, beta, sa, ca, sb, cb, math.cos(alpha - beta))


def _inner(p2: float, n: _Normalised) -> float | None:
    """Straight of an LSR / RSL word from its squared length (None if the circles overlap).

    ``p2`` is (distance between the circles)**2 - 4: a negative value within rounding is a
    straight of length 0 (the circles touch).
    """
    if p2 < -ROUND * (4.0 + n.d * n.d):
        return None
    return math.sqrt(max(p2, 0.0))


def _same_side(a: float, b: float) -> tuple[float, float] | None:
    """Heading of the straight of an LSL / RSR word and its length, from the circle offset (a, b).

    None when the two circles coincide within rounding: the word is then a single arc (a
    direction of the straight from a zero-length offset would be noise).
    """
    p = math.hypot(a, b)
    return None if p < COINCIDENT else (math.atan2(b, a), p)


def _lsl(n: _Normalised) -> tuple[float, float, float]:
    # (a, b): offset of the left circles over R; a sum of squares, not 2 + d**2 - 2 cos(...): no cancellation
    line = _same_side(n.d + n.sa - n.sb, n.cb - n.ca)
    if line is None:
        return _mod2pi(n.beta - n.alpha), 0.0, 0.0
    phi, p = line
    return _mod2pi(phi - n.alpha), p, _mod2pi(n.beta - phi)


def _rsr(n: _Normalised) -> tuple[float, float, float]:
    line = _same_side(n.d - n.sa + n.sb, n.ca - n.cb)
    if line is None:
        return _mod2pi(n.alpha - n.beta), 0.0, 0.0
    phi, p = line
    return _mod2pi(n.alpha - phi), p, _mod2pi(phi - n.beta)


def _lsr(n: _Normalised) -> tuple[float, float, float] | None:
    a, b = n.d + n.sa + n.sb, -n.ca - n.cb
    p = _inner(a * a + b * b - 4.0, n)
    if p is None:
        return None
    phi = math.atan2(b, a) - math.atan2(-2.0, p)
    return _mod2pi(phi - n.alpha), p, _mod2pi(phi - n.beta)


def _rsl(n: _Normalised) -> tuple[float, float, float] | None:
    a, b = n.d - n.sa - n.sb, n.ca + n.cb
    p = _inner(a * a + b * b - 4.0, n)
    if p is None:
        return None
    phi = math.atan2(b, a) - math.atan2(2.0, p)
    return _mod2pi(n.alpha - phi), p, _mod2pi(n.beta - phi)


def _rlr(n: _Normalised) -> tuple[float, float, float] | None:
    a, b = n.d - n.sa + n.sb, n.ca - n.cb  # the right circles, as for RSR
    c = 1.0 - (a * a + b * b) / 8.0  # cosine of the middle arc's complement; < -1: circles > 4 R apart
    if c < -1.0 - ROUND:
        return None
    p = TWO_PI - math.acos(max(c, -1.0))  # the middle arc of an optimal CCC word exceeds pi
    t = _mod2pi(n.alpha - math.atan2(b, a) + 0.5 * p)
    return t, p, _mod2pi(n.alpha - n.beta - t + p)


def _lrl(n: _Normalised) -> tuple[float, float, float] | None:
    a, b = n.d + n.sa - n.sb, n.ca - n.cb  # the left circles, as for LSL (b with the sign of the formula)
    c = 1.0 - (a * a + b * b) / 8.0
    if c < -1.0 - ROUND:
        return None
    p = TWO_PI - math.acos(max(c, -1.0))
    t = _mod2pi(-n.alpha - math.atan2(b, a) + 0.5 * p)
    return t, p, _mod2pi(n.beta - n.alpha - t + p)


_WORD_LENGTHS = {"LSL": _lsl, "RSR": _rsr, "LSR": _lsr, "RSL": _rsl, "RLR": _rlr, "LRL": _lrl}


def shortest_path(x0: float, y0: float, psi0: float, radius: float) -> DubinsPath:
    """Dubins shortest path from (x0, y0, psi0) to the threshold (0, 0, heading 0).

    Parameters
    ----------
    x0, y0 : float
        Start position [m], runway frame.
    psi0 : float
        Start heading [rad], any branch (only psi0 mod 2 pi matters).
    radius : float
        Smallest turn radius R > 0 [m] (:func:`radius_for`).

    Returns
    -------
    DubinsPath
        The word, its three segment lengths [m] and the total D [m]. For non-finite input
        or a non-positive radius: word ``""``, NaN lengths.
    """
    if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(psi0) and 0.0 < radius < math.inf):
        return DubinsPath("", (math.nan, math.nan, math.nan), math.nan)
    n = _normalise(x0, y0, psi0, radius)
    best_word, best, best_total = "", (math.nan, math.nan, math.nan), math.inf
    for word in WORDS:
        pieces = _WORD_LENGTHS[word](n)
        if pieces is not None and sum(pieces) < best_total:
            best_word, best, best_total = word, pieces, sum(pieces)
    segments = (best[0] * radius, best[1] * radius, best[2] * radius)
    return DubinsPath(best_word, segments, best_total * radius)


def shortest_length(x0: float, y0: float, psi0: float, radius: float) -> float:
    """Length D [m] of the Dubins shortest path from (x0, y0, psi0) to the threshold.

    The lower bound on the length of any flyable path with turn radius >= ``radius``
    (see :func:`shortest_path` for the parameters); NaN for invalid input.
    """
    return shortest_path(x0, y0, psi0, radius).length
