"""A flyable path of exactly a given length: the fallback when the optimiser fails.

The path joins the aircraft state (x0, y0, psi0, kappa0) to the threshold (0, 0, heading
0 mod 2 pi, kappa 0) with continuous curvature: kappa is piecewise linear in s with
``|dkappa/ds| <= sigma_max`` and ``|kappa| <= kappa_max`` (straights, circular arcs and
clothoids), so a coordinated turn flown along it stays within the bank and roll-rate
limits. Its length is the requested L to rounding.

Method: exact continuous-curvature (CC) Dubins words
-----------------------------------------------------
Each turn is a CC turn of Fraichard & Scheuer (IEEE T-RO 20(6), 2004): a clothoid from
kappa 0 to the arc curvature kappa_c, an arc, a clothoid back to 0. For a given
(kappa_c, sigma), every CC turn starts and ends on one circle of radius R_Omega about the
arc's centre, its start and end headings making the angle mu with that circle, whatever
its deflection delta. Deflections below kappa_c**2 / sigma use F&S's *elementary* turn
(two clothoids with a smaller sharpness, chosen so that the end stays on the same
circle); delta = 0 is the circle's chord, a straight of length 2 R_Omega sin(mu). So the
CSC words (LSL, RSR, LSR, RSL: tangents between two such circles) and CCC words (LRL,
RLR: a third circle at distance 2 R_Omega from both) have closed-form segment lengths,
exactly as Dubins words have, and their lengths are continuous in the end poses. This
was chosen over a Newton solve on segment lengths because it has no starting-point or
convergence failure: every word either exists (and is exact) or provably does not.
Clothoid positions are exact Fresnel integrals (``scipy.special.fresnel``).

A current bank (kappa0 != 0) is handled in two ways: *continue* the current turn (the
first turn of a word turning that way starts part-way up its entry clothoid: the word is
solved from the virtual start where that clothoid would have had kappa 0), preferred when
it reaches L; or *roll out* (a clothoid to kappa 0, then any word). The shortest path is
the shorter of the two.

Lengthening rule
----------------
For L above the shortest word, the path is a member of one of these one-parameter
families, tried in this order (within a family, the word turning least first):

1. *final approach extended*: a word to the point m before the threshold on the extended
   centreline, then the straight final of length m (a longer final, the "trombone");
2. *initial leg extended*: a straight of length e on the heading after the roll-out, then
   a word;
3. *dogleg*: a turn of alpha <= 90 deg to either side, then a word (S-turns for small
   alpha), then, at alpha = 90 deg, a straight of length e before the word.

(An earlier version also tried family 1 with one or two full orbits added to the first
turn: it built no path in the test envelope or the stress sets below that these do not.)

Continuity: for a fixed word the segment lengths are continuous in the parameter (circle
tangents and deflections are), except where a deflection wraps through 2 pi or the word
ceases to exist. For LSL and RSR words with regular turns the first variation of the
tangent construction gives exactly dL/dm = 1 - cos(delta_last) >= 0 in family 1 and
dL/de = 1 - cos(delta_first) >= 0 in family 2 (growing like 2 m for large m); LSR and RSL
add 2 (1/kappa_c - R_Omega cos(mu)) dphi, a clothoid-sized term. The solver relies on
continuity only: the parameter is found by Brent's method in a bracket found by scanning
it, and a bracket that straddles a jump is detected (the residual does not vanish) and
skipped. So a returned path always has the requested length (``LENGTH_TOL``), and its
integrated end is checked against the threshold.

When nothing reaches L the result is ``ok=False`` with the reason. Over the tested
envelope that happens only within 4 R of the threshold (0.3-0.5 % of the states), where
the lengths of curvature-bounded paths need not form an interval [D, inf): straight in
from d < 4 R, an S-turn inside the corridor is at most about 4 R asin(d / 4 R) long and a
path with a loop at least about d + 2 pi R. The optimiser finds no flyable path for those
states either.

Search and budget
-----------------
The members of the families are evaluated all at once (:func:`_scan`: every member with
each of the 8 words in one compiled loop, :mod:`._geometric_scan`, positions as complex
numbers; the construction of the scalar words to rounding), on a grid of the parameter: 0
and ``SCAN_POINTS`` lengths from ``SCAN_FIRST`` L to L in geometric progression, the dogleg
angle in ``DOGLEG_STEPS`` steps.
A *bracket* is a pair of neighbouring members of a family between which a word's length
crosses L. It is *smooth* when the word's end heading is on the same revolution at both
ends and no deflection changes by pi or more; otherwise a deflection may wrap through 2 pi
inside it, where the length jumps, and it is first bisected on the scalar word (at most
``REFINE_STEPS`` times) down to a smooth part where the length still crosses L, or dropped.
Brackets are tried best first: smooth before refined, then level, family, least turning,
smaller parameter, word order; each is solved for L by Brent's method on the scalar words
(the ends' residuals from the scan) and sampled, and the first whose samples resolve it is
returned. The work per call is bounded, whatever the state:

- scan 1: family 1 at the first level, 17 members (34 when the current turn can be
  continued) x 8 words; most states end here with one root search and one sampling;
- scan 2, only if scan 1 gives no path: every other family at every level, about 300-460
  members x 8 words (at most 3,700 word evaluations). A level is used only if its shortest
  word (family 1 at m = 0) is at most L. The two "limits snapped" levels, which differ only
  in whether an elementary turn the samples do not resolve may be used, are scanned once
  (:func:`_twin_scan`);
- at most ``ROOT_BUDGET`` = 4 root searches in all, each at most ``ROOT_ITERATIONS`` = 20
  Brent steps (a smooth bracket needs <= 13) and one sampling, and ``REFINE_BUDGET`` = 8
  refinements of ``REFINE_STEPS`` = 3 scalar words: at most 2 scans, 4 x 21 + 8 x 3 = 108
  scalar words and 4 samplings. After the first candidate whose samples do not resolve it (its numbers go into
  the message), a candidate whose kinks of kappa alone spoil the trapezoid heading (computed
  exactly from the segments) or whose curvature alone makes the polyline too short (a lower
  bound by Schur's comparison theorem) is rejected without sampling.

Effect of the budget on coverage, measured against the unbounded search of the previous
version when the budget was introduced: the same 1995 of the 2000 test-envelope states are
built, and on 500-state stress sets (L within 5 % of the shortest CC length; 30-45 m/s with
L 10-30 times the distance; within 4 R of the threshold; the envelope at 0.97 of the limits,
as planning stage 4 calls it) this search builds 4 near-Dubins states the old did not and
misses 1 near-Dubins and 1 long-downrange state it built (the old tried every bracket of
every level). A budget of 3 roots would miss 2 more near-Dubins states; 6 or 8 roots, or
16 refinements, gain none.

Units and turn direction
------------------------
Any consistent length unit works (metres, or lengths over the distance to the threshold, as
the planner calls it): every tolerance is relative to L (``LENGTH_TOL``, ``END_TOL``, the
root's ``ROOT_XTOL`` on a length parameter) or to the turn radius (``ROUND``), or is an
angle or a dimensionless per-sample bound. ``turn`` = +1 keeps only paths with a net left
(counter-clockwise) turn, psi[-1] > psi[0]; -1 only a net right turn or none, psi[-1] <=
psi[0], the planner's split of the heading into turn branches; the net turn of a word is
known from its deflections, so the filter costs nothing.

Sampling and turn sizes
-----------------------
The path is sampled at ``nodes + 1`` points uniform in s (spacing h = L / nodes). The
published samples must pass :mod:`homotopy_core.approach.verify`, whose trapezoid integral of kappa
over s must match the heading change within 0.01 rad: a kink of kappa at a fraction t of
an interval spoils it by |jump of u| t (1 - t) h**2 / 2. Every clothoid of a regular turn,
of the roll-out and of a continued turn is therefore made a whole number of samples long
(the sharpness lowered to fit): its two kinks then cancel exactly, whatever the phase. An
elementary turn errs by at most sigma' h**2 / 4. The turns are sized in levels, the first
whose path resolves is used:

1. kappa_c <= ``ARC_PER_SAMPLE`` / h (0.26 % chord error on arcs), clothoids snapped,
   only elementary turns within ``ELEMENTARY_TOL``: standard-looking turns, wider on long
   paths (on a short path these are the limits);
2. gentle: kappa_c <= ``GENTLE_ARC_PER_SAMPLE`` / h and sigma <=
   ``GENTLE_SHARPNESS_PER_SAMPLE`` / h**2, so that every elementary turn is resolved;
3. the limits with clothoids snapped, first with resolved elementary turns only, then any;
4. the limits as given.

A path is accepted when its samples' trapezoid heading mismatch and polyline length are
within ``RESOLUTION_MARGIN`` of verify's tolerances (always so on levels 1, 2 and the
first of 3, by the bounds above; measured on the rest). Otherwise ``ok=False`` says the
samples do not resolve the turns.

Sample values: kappa is exact at each sample; ``u`` is the curvature rate of the segment
the sample lies in, segments taken as half-open [start, end) and the last sample in the
last segment.

Cost at nodes=100, best of 3 calls per state, wall clock on a shared 2-core VM
(``python -m pytest tests/core/test_geometric.py -q -s -k cheap_enough`` prints it; it
varies with the machine's load by up to 1.5x): median about 0.5 ms and p99 about 1.5 ms on
the test envelope, 2-3 ms at most where no path is built (the previous, unbounded search:
0.6 ms median, 10-130 ms where no path is built).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq
from scipy.special import fresnel

from ._geometric_scan import CHECK, ENTRY_ALONG, EXTRA, FIRST, LAST, ROW_FIELDS, scan_words
from .dubins import shortest_length
from .verify import HEADING_INTEGRAL_TOL, LENGTH_REL_TOL

TWO_PI = 2.0 * math.pi

ARC_PER_SAMPLE = 0.25
"""Largest kappa h [rad per sample] of the turns sized to the sampling (chord error <= 0.26 %)."""
GENTLE_ARC_PER_SAMPLE = 0.15
"""kappa h of the gentle turns sized to the sampling (chord error <= 0.1 %) ..."""
GENTLE_SHARPNESS_PER_SAMPLE = 0.008
"""... and their largest sigma h**2, so that every elementary turn errs <= ELEMENTARY_TOL."""
ELEMENTARY_TOL = 0.002
"""rad: largest trapezoid error sigma' h**2 / 4 allowed of an elementary turn on snapped levels."""
RESOLUTION_MARGIN = 0.9
"""A sampled path is accepted within this fraction of verify's heading and length tolerances."""
LENGTH_TOL = 1e-10
"""Relative tolerance on the length of a solved path."""
END_TOL = 1e-8
"""Tolerance on the integrated end position, relative to the length."""
HEADING_END_TOL = 1e-9
"""rad: tolerance on the integrated end heading."""
SCAN_POINTS = 16
"""Geometric scan of a length parameter over [SCAN_FIRST * L, L], plus 0."""
SCAN_FIRST = 2e-3
ROOT_BUDGET = 4
"""Most root searches (brackets solved for the length, each then sampled) per call."""
BRACKET_LIMIT = 64
"""Most brackets of one scan considered (best first)."""
REFINE_BUDGET = 8
"""Most brackets that may hide a jump refined per call (see _refine) ..."""
REFINE_STEPS = 3
"""... each by at most this many bisections (scalar words)."""
ROOT_ITERATIONS = 20
"""Most Brent steps of one root search (a smooth bracket needs <= 13)."""
ROOT_XTOL = 1e-13
"""Tolerance on a root's parameter, relative to its scale (L for a length, 1 rad for an angle)."""
DOGLEG_MAX = 0.5 * math.pi
"""Largest dogleg angle [rad]; beyond it the dogleg family extends its leg."""
DOGLEG_STEPS = 6
"""Scan of the dogleg angle: DOGLEG_MAX / DOGLEG_STEPS apart."""
ROUND = 1e-9
"""Relative slack on comparisons of constructed lengths and angles (rounding)."""

WORDS = ("LSL", "RSR", "LSR", "RSL", "LRLa", "LRLb", "RLRa", "RLRb")
"""CC words; a and b are the two middle circles of a CCC word."""
_DIRECTION = {"L": 1, "R": -1}

Segment = tuple[str, float, float, float]
"""(kind, length [m], kappa at its start [1/m], kappa at its end [1/m]); kind is
'straight', 'arc' or 'clothoid'."""
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class GeometricPath:
    """A continuous-curvature path to the threshold, sampled uniformly in arc length.

    Attributes
    ----------
    ok : bool
        The path was built, has the requested length, ends on the threshold and its
        samples resolve its turns (see the module docstring).
    message : str
        What was built (family and word) or why nothing was.
    s, x, y, psi, kappa, u : ndarray, shape (nodes + 1,)
        Arc length [m], position [m], unwrapped heading [rad] (``psi[0]`` is psi0 as given,
        ``psi[-1]`` the multiple of 2 pi reached), curvature [1/m] and curvature rate
        [1/m**2] (of the segment each sample lies in). Empty when nothing was built.
    segments : tuple of Segment
        (kind, length, kappa_start, kappa_end) in flight order.
    turn_direction : int
        +1 net left (counter-clockwise) turn, -1 net right, 0 none.
    length : float
        Sum of the segment lengths [m] (NaN when nothing was built).
    """

    ok: bool
    message: str
    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray
    u: np.ndarray
    segments: tuple[Segment, ...] = ()
    turn_direction: int = 0
    length: float = math.nan


# ---------------------------------------------------------------------------------------
# Clothoid geometry


def _offsets(kappa_a: np.ndarray, rate: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Positions after arc length ``s`` along segments starting at the origin, heading 0.

    Parameters
    ----------
    kappa_a : ndarray, shape (k,)
        Curvature at the segment start [1/m].
    rate : ndarray, shape (k,)
        Curvature rate [1/m**2]; 0 for an arc or a straight.
    s : ndarray, shape (k,)
        Arc lengths from the segment start [m].

    Returns
    -------
    ndarray of complex, shape (k,)
        dx + i dy.
    """
    # arcs and straights: the chord s sin(kappa s / 2) / (kappa s / 2), at half the heading change
    half = 0.5 * kappa_a * s
    bent = half != 0.0
    out = np.where(bent, s * np.sin(half) / np.where(bent, half, 1.0), s) * np.exp(1j * half)
    clothoid = rate != 0.0
    if clothoid.any():
        # psi(s) = psi_star + rate tau**2 / 2 with tau = s + kappa_a / rate: Fresnel integrals
        r, k, t = rate[clothoid], kappa_a[clothoid], s[clothoid]
        scale = np.sqrt(math.pi / np.abs(r))
        tau0 = k / r
        s_b, c_b = fresnel((t + tau0) / scale)
        s_a, c_a = fresnel(tau0 / scale)
        out[clothoid] = (scale * np.exp(-0.5j * k * tau0)) * ((c_b - c_a) + 1j * np.sign(r) * (s_b - s_a))
    return out


def _offset(kappa_a: float, rate: float, s: float) -> tuple[float, float]:
    """Scalar :func:`_offsets` (one segment; math on floats, no array overhead)."""
    if rate == 0.0:
        half = 0.5 * kappa_a * s
        chord = s * math.sin(half) / half if half != 0.0 else s
        return chord * math.cos(half), chord * math.sin(half)
    scale = math.sqrt(math.pi / abs(rate))
    tau0 = kappa_a / rate
    psi_star = -0.5 * kappa_a * tau0
    s_b, c_b = fresnel((s + tau0) / scale)
    s_a, c_a = fresnel(tau0 / scale) if tau0 != 0.0 else (0.0, 0.0)  # a clothoid from kappa 0: S(0) = C(0) = 0
    dc, ds = float(c_b - c_a), math.copysign(1.0, rate) * float(s_b - s_a)
    cs, sn = math.cos(psi_star), math.sin(psi_star)
    return scale * (cs * dc - sn * ds), scale * (sn * dc + cs * ds)


def _rate(segment: Segment) -> float:
    """Curvature rate [1/m**2] along a segment."""
    kind, length, ka, kb = segment
    return (kb - ka) / length if kind == "clothoid" else 0.0


def _advance(pose: Pose, offset: tuple[float, float], heading_change: float) -> Pose:
    """``pose`` moved by an offset given in its own frame, turned by heading_change."""
    x, y, psi = pose
    c, s = math.cos(psi), math.sin(psi)
    return x + c * offset[0] - s * offset[1], y + s * offset[0] + c * offset[1], psi + heading_change


def _segment_end(pose: Pose, segment: Segment) -> Pose:
    """Pose at the end of ``segment`` flown from ``pose``."""
    _, length, ka, kb = segment
    return _advance(pose, _offset(ka, _rate(segment), length), 0.5 * (ka + kb) * length)


class _Shape(NamedTuple):
    """Geometry of the CC turns of one arc curvature and sharpness (F&S 2004)."""

    kappa: float
    """Arc curvature [1/m]."""
    sigma: float
    """Sharpness of the clothoids [1/m**2]."""
    radius: float
    """R_Omega: distance of a turn's start and end from the arc's centre [m]."""
    mu: float
    """Angle between a turn's start (end) heading and the tangent to that circle [rad]."""
    ramp: float
    """Clothoid length kappa / sigma [m]."""
    regular: float
    """kappa**2 / sigma: least deflection of a clothoid-arc-clothoid turn [rad]."""
    along: float
    """R_Omega sin(mu): the circle's centre ahead of a turn's start [m]."""
    side: float
    """R_Omega cos(mu): the circle's centre beside a turn's start [m]."""
    spacing: float
    """Sample spacing h [m] the elementary turns must be resolved on (0: not checked)."""


def _shape(kappa: float, sigma: float, spacing: float = 0.0) -> _Shape:
    """CC-turn geometry from the end of the clothoid 0 -> kappa and the arc's centre."""
    ramp = kappa / sigma
    x_end, y_end = _offset(0.0, sigma, ramp)
    half = 0.5 * kappa * ramp
    x_c, y_c = x_end - math.sin(half) / kappa, y_end + math.cos(half) / kappa
    radius, mu = math.hypot(x_c, y_c), math.atan2(x_c, y_c)
    return _Shape(kappa, sigma, radius, mu, ramp, 2.0 * half, x_c, y_c, spacing)


def _elementary_sharpness(delta: float, shape: _Shape) -> float:
    """Sharpness of the two-clothoid turn of deflection delta whose end stays on the CC circle.

    A symmetric pair of clothoids of sharpness k turning by delta has the chord
    2 sqrt(pi / k) (cos(delta/2) C + sin(delta/2) S), C, S the Fresnel integrals at
    sqrt(delta / pi); the chord of the circle is 2 R_Omega sin(delta / 2 + mu).
    """
    half = 0.5 * delta
    fs, fc = fresnel(math.sqrt(delta / math.pi))
    d1 = math.cos(half) * fc + math.sin(half) * fs
    chord = 2.0 * shape.radius * math.sin(half + shape.mu)
    return 4.0 * math.pi * d1 * d1 / (chord * chord) if chord > 0.0 else math.inf


def _turn_length(delta: float, shape: _Shape) -> float:
    """Length [m] of the CC turn of deflection delta >= 0, NaN if it cannot be built."""
    if delta >= shape.regular:
        return 2.0 * shape.ramp + (delta - shape.regular) / shape.kappa
    if delta <= 0.0:
        return 2.0 * shape.along
    if delta >= TWO_PI:
        return math.nan
    sharp = _elementary_sharpness(delta, shape)
    if sharp > shape.sigma * (1.0 + ROUND) or 0.25 * sharp * shape.spacing**2 > ELEMENTARY_TOL:
        return math.nan
    return 2.0 * math.sqrt(delta / sharp)


def _turn_segments(d: int, delta: float, shape: _Shape) -> list[Segment]:
    """Segments of a symmetric CC turn (direction d = +1 left, -1 right)."""
    k = d * shape.kappa
    if delta >= shape.regular:
        arc = (delta - shape.regular) / shape.kappa
        return [("clothoid", shape.ramp, 0.0, k), ("arc", arc, k, k), ("clothoid", shape.ramp, k, 0.0)]
    if delta <= 0.0:
        return [("straight", 2.0 * shape.along, 0.0, 0.0)]
    sharp = _elementary_sharpness(delta, shape)
    half = math.sqrt(delta / sharp)
    peak = d * sharp * half
    return [("clothoid", half, 0.0, peak), ("clothoid", half, peak, 0.0)]


# ---------------------------------------------------------------------------------------
# Starts and words


class _Start(NamedTuple):
    """Where a word begins: after the roll-out, on the turn being continued, or later."""

    pose: Pose
    """kappa = 0 pose the word starts from (virtual when a turn is continued)."""
    entry: _Shape
    """Shape of the first turn's entry clothoid (the words' shape unless continuing)."""
    direction: int
    """0: any first turn; +-1: the first turn continues the current one (regular only)."""
    kappa0: float
    """Curvature at the aircraft [1/m]."""
    flown: float
    """Length of the first turn's entry clothoid already behind the aircraft [m]."""
    prefix: tuple[Segment, ...]
    """Segments flown before ``pose`` (roll-out)."""
    prefix_length: float


def _rollout(pose: Pose, kappa0: float, shape: _Shape, sigma0: float) -> _Start:
    """Start after rolling kappa0 out to 0 at sharpness sigma0."""
    prefix: tuple[Segment, ...] = ()
    if kappa0 != 0.0:
        prefix = (("clothoid", abs(kappa0) / sigma0, kappa0, 0.0),)
        pose = _segment_end(pose, prefix[0])
    return _Start(pose, shape, 0, kappa0, 0.0, prefix, sum(seg[1] for seg in prefix))


def _continuation(pose: Pose, kappa0: float, shape: _Shape, sigma1: float) -> _Start | None:
    """Start that continues the current turn: the virtual kappa = 0 pose behind the aircraft.

    The entry clothoid of the first turn has sharpness sigma1 (its exit, sigma); flying it
    backwards from the aircraft for |kappa0| / sigma1 reaches kappa 0.
    """
    if kappa0 == 0.0 or abs(kappa0) > shape.kappa:
        return None
    flown = abs(kappa0) / sigma1
    x, y, psi = _segment_end((pose[0], pose[1], pose[2] + math.pi), ("clothoid", flown, -kappa0, 0.0))
    entry = _shape(shape.kappa, sigma1, shape.spacing)
    return _Start((x, y, psi - math.pi), entry, 1 if kappa0 > 0.0 else -1, kappa0, flown, (), 0.0)


def _plain(pose: Pose, shape: _Shape) -> _Start:
    """A kappa = 0 start with nothing before it."""
    return _Start(pose, shape, 0, 0.0, 0.0, (), 0.0)


def _centre(pose: Pose, shape: _Shape, d: int, entering: bool) -> tuple[float, float]:
    """Centre of the CC circle of a turn (direction d) entered / left at ``pose``."""
    x, y, psi = pose
    c, s = math.cos(psi), math.sin(psi)
    along = shape.along if entering else -shape.along
    side = d * shape.side
    return x + along * c - side * s, y + along * s + side * c


def _first_turn_length(delta: float, start: _Start, shape: _Shape) -> float:
    """Length of a word's first turn from ``start`` (NaN if it cannot be built)."""
    if start.direction == 0:
        return _turn_length(delta, shape)
    least = 0.5 * (start.entry.regular + shape.regular)
    if delta < least * (1.0 - ROUND):
        return math.nan
    return _remaining_ramp(start, shape) + shape.ramp + max(delta - least, 0.0) / shape.kappa


def _remaining_ramp(start: _Start, shape: _Shape) -> float:
    """Length of the continued turn's entry clothoid ahead of the aircraft (kappa0 to kappa_c).

    (kappa_c - |kappa0|) / sigma1 rather than ramp - flown, which cancels when the aircraft
    is already near kappa_c and would give the segment a wrong curvature rate.
    """
    return (shape.kappa - abs(start.kappa0)) / start.entry.sigma


class _Setting(NamedTuple):
    """One member of a family of paths, without its word."""

    start: _Start
    """The aircraft's start (its prefix is flown first)."""
    origin: _Start
    """Where the word starts: ``start``, or the end of the pieces in ``before``."""
    goal: Pose
    """Where the word ends."""
    before: tuple[tuple, ...]
    """Pieces between the start and the origin: ("turn", d, delta) or ("straight", length)."""
    extra: float
    """Length of the pieces before and after the word and of the start's prefix [m]."""
    turning: float
    """Deflections of the pieces before the word [rad]."""
    after: float
    """Straight final after the word [m]."""


def _setting(start: _Start, origin: _Start, goal: Pose, shape: _Shape, **pieces) -> _Setting:
    """A family member; ``pieces``: before, before_length, turning, after (default none)."""
    after = pieces.get("after", 0.0)
    extra = start.prefix_length + pieces.get("before_length", 0.0) + after
    return _Setting(start, origin, goal, pieces.get("before", ()), extra, pieces.get("turning", 0.0), after)


def _circles(setting: _Setting, shape: _Shape, first: int, last: int) -> tuple[tuple[float, float], ...]:
    """Centres of the CC circles of a first turn toward ``first`` entered at the origin, of a last
    turn toward ``last`` left at the goal."""
    origin = setting.origin
    return _centre(origin.pose, origin.entry, first, True), _centre(setting.goal, shape, last, False)


class _Word(NamedTuple):
    """A CC word from a setting's origin to its goal."""

    name: str
    turns: tuple[tuple[int, float], ...]
    """(direction, deflection [rad]) of each turn in flight order."""
    straight: float
    """Length of the straight between the turns of a CSC word [m] (0 for CCC)."""
    length: float
    """Length of the word, its first turn counted from the origin [m]."""


def _deflection(d: int, heading_from: float, heading_to: float) -> float:
    """Turn [rad] in [0, 2 pi) from one heading to another in direction d (+1 left, -1 right)."""
    a = (d * (heading_to - heading_from)) % TWO_PI
    return 0.0 if a >= TWO_PI else a


def _tangent(c1, c2, d2: int, same: bool, shape: _Shape) -> tuple[float, float] | None:
    """Heading and length of the straight from a CC circle c1 to c2 (None if none exists)."""
    vx, vy = c2[0] - c1[0], c2[1] - c1[1]
    if same:
        along, phi = math.hypot(vx, vy), math.atan2(vy, vx)
    else:
        side = 2.0 * shape.side
        along2 = vx * vx + vy * vy - side * side
        if along2 < 0.0:
            return None
        along = math.sqrt(along2)
        phi = math.atan2(vy, vx) - math.atan2(d2 * side, along)
    straight = along - 2.0 * shape.along
    if straight < -ROUND * shape.radius:
        return None
    return phi, max(straight, 0.0)


def _csc(name: str, setting: _Setting, shape: _Shape) -> _Word | None:
    d1, d2 = _DIRECTION[name[0]], _DIRECTION[name[2]]
    tangent = _tangent(*_circles(setting, shape, d1, d2), d2, d1 == d2, shape)
    if tangent is None:
        return None
    phi, straight = tangent
    delta1 = _deflection(d1, setting.origin.pose[2], phi)
    delta2 = _deflection(d2, phi, setting.goal[2])
    length = _first_turn_length(delta1, setting.origin, shape) + straight + _turn_length(delta2, shape)
    return None if math.isnan(length) else _Word(name, ((d1, delta1), (d2, delta2)), straight, length)


def _ccc(name: str, setting: _Setting, shape: _Shape) -> _Word | None:
    d = _DIRECTION[name[0]]
    (x1, y1), (x3, y3) = _circles(setting, shape, d, d)
    vx, vy = x3 - x1, y3 - y1
    dist2 = vx * vx + vy * vy
    rise2 = 4.0 * shape.radius**2 - 0.25 * dist2
    if rise2 < 0.0 or dist2 == 0.0:
        return None
    rise = math.sqrt(rise2 / dist2) * (1.0 if name[3] == "a" else -1.0)
    xm, ym = 0.5 * (x1 + x3) - rise * vy, 0.5 * (y1 + y3) + rise * vx
    phi12 = math.atan2(ym - y1, xm - x1) - math.atan2(-d * shape.side, shape.along)
    phi23 = math.atan2(y3 - ym, x3 - xm) - math.atan2(d * shape.side, shape.along)
    deltas = (
        _deflection(d, setting.origin.pose[2], phi12),
        _deflection(-d, phi12, phi23),
        _deflection(d, phi23, setting.goal[2]),
    )
    length = _first_turn_length(deltas[0], setting.origin, shape) + _turn_length(deltas[1], shape)
    length += _turn_length(deltas[2], shape)
    turns = ((d, deltas[0]), (-d, deltas[1]), (d, deltas[2]))
    return None if math.isnan(length) else _Word(name, turns, 0.0, length)


def _word(name: str, setting: _Setting, shape: _Shape) -> _Word | None:
    """The CC word ``name`` from the setting's origin to its goal (None if it does not exist)."""
    if math.isnan(setting.extra):
        return None  # a piece before the word cannot be built (e.g. an unresolved elementary turn)
    if setting.origin.direction and _DIRECTION[name[0]] != setting.origin.direction:
        return None
    return (_csc if name[1] == "S" else _ccc)(name, setting, shape)


# ---------------------------------------------------------------------------------------
# Families of paths of growing length

Family = Callable[[float], _Setting]
"""A one-parameter family of settings (parameter: a length [m] or an angle [rad])."""


def _final_extension(start: _Start, shape: _Shape) -> Family:
    """Family 1: the word to (-m, 0, 0), then the straight final of length m."""
    return lambda m: _setting(start, start, (-m, 0.0, 0.0), shape, after=m)


def _initial_extension(start: _Start, shape: _Shape) -> Family:
    """Family 2: a straight of length e on the heading after the roll-out, then the word."""
    x, y, psi = start.pose
    c, s = math.cos(psi), math.sin(psi)

    def member(e: float) -> _Setting:
        origin = _plain((x + e * c, y + e * s, psi), shape)
        return _setting(start, origin, (0.0, 0.0, 0.0), shape, before=(("straight", e),), before_length=e)

    return member


def _dogleg(start: _Start, shape: _Shape, d: int, leg: bool) -> Family:
    """Family 3: a turn of alpha toward d (then, if ``leg``, a straight e at alpha = DOGLEG_MAX), the word."""
    cx, cy = _centre(start.pose, shape, d, True)

    def member(lam: float) -> _Setting:
        alpha, e = (DOGLEG_MAX, lam) if leg else (lam, 0.0)
        psi = start.pose[2] + d * alpha
        c, s = math.cos(psi), math.sin(psi)
        x = cx + shape.along * c + d * shape.side * s + e * c
        y = cy + shape.along * s - d * shape.side * c + e * s
        before = (("turn", d, alpha), ("straight", e))
        extra = _turn_length(alpha, shape) + e
        origin = _plain((x, y, psi), shape)
        return _setting(start, origin, (0.0, 0.0, 0.0), shape, before=before, before_length=extra, turning=alpha)

    return member


_UNIT_GRID = np.concatenate(([0.0], SCAN_FIRST ** np.linspace(1.0, 0.0, SCAN_POINTS)))


def _length_grid(length: float) -> np.ndarray:
    """0, then SCAN_POINTS lengths in geometric progression from SCAN_FIRST * L to L."""
    grid = length * _UNIT_GRID
    grid[-1] = length
    return grid


ANGLE_GRID = np.linspace(0.0, DOGLEG_MAX, DOGLEG_STEPS + 1)
"""Scan of the dogleg angle [rad]."""


class _Family(NamedTuple):
    """One lengthening family at one level: its members one at a time (root search) and its scan."""

    label: str
    level: int
    """Index of its level in :func:`_levels` order."""
    shape: _Shape
    member: Family
    grid: np.ndarray
    scale: float
    """Size of the parameter (L for a length, 1 rad for an angle): the root's tolerance is relative to it."""
    row: tuple[float, ...]
    """The family's row (columns: :data:`._geometric_scan.ROW_FIELDS`)."""
    probe: bool
    """Family 1: its member at m = 0 is the shortest word from its start."""


def _shape_part(shape: _Shape, check: float) -> tuple[float, ...]:
    """The last columns of a row: kappa ... spacing (the fields of _Shape, in its order), check."""
    return (*shape, check)


def _entry_part(origin: _Start, shape: _Shape) -> tuple[float, ...]:
    """The columns of a row for words starting like ``origin`` (entry_along ... remaining)."""
    if origin.direction == 0:
        return origin.entry.along, origin.entry.side, 0.0, 0.0, 0.0
    least = 0.5 * (origin.entry.regular + shape.regular)
    return origin.entry.along, origin.entry.side, float(origin.direction), least, _remaining_ramp(origin, shape)


def _row(base: Pose, extra: float, tail: tuple[float, ...], **columns: float) -> tuple[float, ...]:
    """A family's row: origin ``base``, ``extra``, the given columns (others 0, extra_rate 1), then ``tail``
    (:func:`_entry_part` + :func:`_shape_part`)."""
    values = dict(_ROW_DEFAULTS, base_x=base[0], base_y=base[1], base_psi=base[2], extra=extra, **columns)
    return (*values.values(), *tail)


_ROW_DEFAULTS = dict.fromkeys(ROW_FIELDS[:ENTRY_ALONG], 0.0) | {"extra_rate": 1.0}


def _final_families(level: int, starts: list[_Start], shape: _Shape, grid: np.ndarray, check: float) -> list[_Family]:
    """Family 1 from each start, a continued turn first; ``grid``: the final's lengths m, from 0."""
    tail = _shape_part(shape, check)
    return [
        _Family(
            "final approach extended",
            level,
            shape,
            _final_extension(start, shape),
            grid,
            float(grid[-1]),
            _row(start.pose, start.prefix_length, _entry_part(start, shape) + tail, goal_advance=1.0),
            True,
        )
        for start in starts[::-1]
    ]


def _other_families(level: int, starts: list[_Start], shape: _Shape, grid: np.ndarray, check: float) -> list[_Family]:
    """Families 2 and 3 in order of preference (family 1 is :func:`_final_families`); ``grid``: the lengths."""
    rollout, scale = starts[0], float(grid[-1])
    tail = _entry_part(_plain(rollout.pose, shape), shape) + _shape_part(shape, check)
    prefix = rollout.prefix_length
    row = _row(rollout.pose, prefix, tail, advance=1.0)
    out = [_Family("initial leg extended", level, shape, _initial_extension(rollout, shape), grid, scale, row, False)]
    psi = rollout.pose[2]
    for d, side in ((1, "left"), (-1, "right")):
        cx, cy = _centre(rollout.pose, shape, d, True)
        circle = {"circle_along": shape.along, "circle_side": d * shape.side}
        row = _row((cx, cy, psi), prefix, tail, rotation=d, extra_rate=0.0, dogleg_turn=1.0, **circle)
        turn = _dogleg(rollout, shape, d, False)
        out.append(_Family(f"dogleg {side}", level, shape, turn, ANGLE_GRID, 1.0, row, False))
        psi1 = psi + d * DOGLEG_MAX
        c, s = math.cos(psi1), math.sin(psi1)
        corner = (cx + shape.along * c + d * shape.side * s, cy + shape.along * s - d * shape.side * c, psi1)
        row = _row(corner, prefix + _turn_length(DOGLEG_MAX, shape), tail, advance=1.0, turning=DOGLEG_MAX)
        leg = _dogleg(rollout, shape, d, True)
        out.append(_Family(f"dogleg {side} and leg", level, shape, leg, grid, scale, row, False))
    return out


# ---------------------------------------------------------------------------------------
# Scan of the families

_FIRST, _LAST = FIRST[:, None], LAST[:, None]
"""Direction of each word's first and last turn (WORDS order), as columns."""
_ENDS = np.array([[0], [1]])
"""The two ends of a bracket: members j and j + 1."""


class _Scan(NamedTuple):
    """Every member of some families with each of the 8 words: arrays of shape (8, members)."""

    family: np.ndarray
    """Shape (members,): index of the member's family."""
    lam: np.ndarray
    """Shape (members,): the member's parameter."""
    length: np.ndarray
    """Path length [m] (NaN: the word does not exist there)."""
    deflections: np.ndarray
    """Shape (3, 8, members): of the first, the last and the middle turn [rad] (middle: 0 for CSC)."""
    psi: np.ndarray
    """Shape (members,): heading at the word's origin [rad]."""
    turning: np.ndarray
    """Shape (members,): deflections of the pieces before the word [rad]."""
    resolved: np.ndarray | None
    """Where a row has a ``check`` spacing: the word's elementary turns are all resolved there (else None)."""


def _scan(families: list[_Family]) -> _Scan:
    """Lengths of all members of the families with every word, in one compiled pass (:mod:`._geometric_scan`).

    The construction of :func:`_csc` and :func:`_ccc` (see there), to rounding: it finds the
    brackets; the roots are then solved with the scalar functions.
    """
    sizes = [len(f.grid) for f in families]
    family = np.repeat(np.arange(len(families)), sizes)
    rows = np.array([f.row for f in families])
    lam = np.concatenate([f.grid for f in families])
    length, deflections, psi, turning, unresolved = scan_words(rows, family, lam, ROUND, ELEMENTARY_TOL)
    resolved = ~unresolved if rows[:, CHECK].any() else None
    return _Scan(family, lam, length, deflections, psi, turning, resolved)


def _twin_scan(scan: _Scan, scanned: list[_Family], families: list[_Family], twins: dict[int, int]) -> _Scan:
    """The scan of ``families`` from that of ``scanned``, which leaves out the checked twin levels.

    ``twins``: {checked level: its unchecked twin}. The two differ only in whether an
    elementary turn the samples do not resolve is allowed, so a checked family's members are
    its twin's, NaN where a turn is unresolved (or the dogleg-and-leg's fixed turn is).
    """
    starts = list(itertools.accumulate((len(f.grid) for f in scanned), initial=0))[:-1]
    offset = {id(f): o for f, o in zip(scanned, starts, strict=True)}
    partner = {}
    for level, twin in twins.items():
        mine, theirs = [f for f in families if f.level == level], [f for f in scanned if f.level == twin]
        partner.update({id(f): g for f, g in zip(mine, theirs, strict=True)})
    sources = [partner.get(id(f), f) for f in families]
    sizes = [len(f.grid) for f in families]
    start = list(itertools.accumulate(sizes, initial=0))[:-1]
    # member k of family i is member k of its source: index = position + (source offset - own offset)
    index = np.arange(sum(sizes)) + np.repeat([offset[id(g)] - s for g, s in zip(sources, start, strict=True)], sizes)
    shift = np.repeat([f.row[EXTRA] - g.row[EXTRA] for f, g in zip(families, sources, strict=True)], sizes)
    checked = np.repeat([g is not f for f, g in zip(families, sources, strict=True)], sizes)
    length = scan.length[:, index] + shift
    if scan.resolved is not None:  # None: no twins
        length[~scan.resolved[:, index] & checked] = np.nan
    family = np.repeat(np.arange(len(families)), sizes)
    return _Scan(
        family, scan.lam[index], length, scan.deflections[:, :, index], scan.psi[index], scan.turning[index], None
    )


def _brackets(scan: _Scan, length: float, psi0: float, turn: int, eligible: np.ndarray, limit: int):
    """The first ``limit`` brackets where a word's length crosses L between neighbouring members.

    Yields (family, word, smooth, low, high, residual at low, residual at high, (first, last,
    middle deflection, revolutions of the end heading) at low and at high). Best first: the
    smooth ones, then the family's order (level, then family), the least turning, the smaller
    parameter, the word's order. A bracket is kept only if its family is ``eligible`` and the
    net turn at one of its ends is the one asked for. ``smooth``: the end heading is on the
    same revolution at both ends and no deflection changes by pi or more; otherwise a
    deflection may wrap through 2 pi inside, where the length jumps (:func:`_refine` looks
    for the crossing).
    """
    residual = scan.length - length
    pair = residual[:, 1:] * residual[:, :-1] <= 0.0
    pair &= (scan.family[1:] == scan.family[:-1]) & eligible[scan.family[:-1]]
    word, j = pair.nonzero()
    if not word.size:
        return
    ends = j + _ENDS  # (2, brackets): the members at both ends
    deflections = scan.deflections[:, word, ends]  # (3, 2, brackets)
    first, last, middle = deflections
    heading = scan.psi[ends] + _FIRST[word, 0] * (first - middle) + _LAST[word, 0] * last
    revolutions = np.rint(heading * (1.0 / TWO_PI))
    order = np.lexsort((word, scan.lam[j], (scan.turning[ends] + deflections.sum(axis=0)).max(axis=0), scan.family[j]))
    if turn:  # the net turn 2 pi revolutions - psi0 of either end is the one asked for
        net = TWO_PI * revolutions - psi0
        order = order[(((net > 0.0) if turn > 0 else (net <= 0.0)).any(axis=0))[order]]
    smooth = (revolutions[0] == revolutions[1]) & (np.abs(deflections[:, 1] - deflections[:, 0]).max(axis=0) < math.pi)
    order = order[np.argsort(~smooth[order], kind="stable")][:limit]  # the smooth ones first
    ends = np.concatenate((deflections, revolutions[None]), axis=0)
    for i in order.tolist():
        w, m = int(word[i]), int(j[i])
        yield (
            int(scan.family[m]),
            w,
            bool(smooth[i]),
            float(scan.lam[m]),
            float(scan.lam[m + 1]),
            float(residual[w, m]),
            float(residual[w, m + 1]),
            (tuple(ends[:, 0, i]), tuple(ends[:, 1, i])),
        )


def _net_turn_ok(scan: _Scan, word: np.ndarray, member: np.ndarray, psi0: float, turn: int) -> np.ndarray:
    """Whether each (word, member) turns the way asked (turn: +1 net left, -1 net right or none, 0 any)."""
    first, last, middle = scan.deflections[:, word, member]
    heading = scan.psi[member] + _FIRST[word, 0] * (first - middle) + _LAST[word, 0] * last
    net = TWO_PI * np.rint(heading * (1.0 / TWO_PI)) - psi0
    return np.ones(net.shape, dtype=bool) if turn == 0 else (net > 0.0) if turn > 0 else (net <= 0.0)


def _shortest_by_level(scan: _Scan, families: list[_Family], levels: int, psi0: float = 0.0, turn: int = 0):
    """Shortest word from any start at m = 0 of each level's family 1 (inf where none), turning as asked."""
    offsets = list(itertools.accumulate((len(f.grid) for f in families), initial=0))
    probes = [i for i, f in enumerate(families) if f.probe]
    members = np.array([offsets[i] for i in probes])
    lengths = scan.length[:, members]
    if turn:
        lengths = np.where(_net_turn_ok(scan, np.arange(len(WORDS))[:, None], members, psi0, turn), lengths, np.nan)
    best = np.full(levels, np.inf)
    for i, value in zip(probes, np.fmin.reduce(lengths, axis=0).tolist(), strict=True):  # NaN: no word
        level = families[i].level
        best[level] = value if value < best[level] else best[level]
    return best


# ---------------------------------------------------------------------------------------
# Solving for the length


class _Candidate(NamedTuple):
    """A family member with its word: a complete path."""

    setting: _Setting
    word: _Word

    @property
    def length(self) -> float:
        return self.setting.extra + self.word.length

    @property
    def turning(self) -> float:
        return self.setting.turning + sum(delta for _, delta in self.word.turns)


class _WordVanishedError(Exception):
    """The word ceased to exist inside a bracket."""


def _member(family: Family, lam: float, name: str, shape: _Shape) -> _Candidate | None:
    """The family member at ``lam`` with word ``name`` (None if that word does not exist there)."""
    setting = family(lam)
    word = _word(name, setting, shape)
    return None if word is None else _Candidate(setting, word)


def _turns(candidate: _Candidate) -> tuple[float, float, float, float]:
    """(first, last, middle deflection, revolutions of the end heading) of a member, as in a scan."""
    turns = candidate.word.turns
    end = candidate.setting.origin.pose[2] + sum(d * delta for d, delta in turns)
    return turns[0][1], turns[-1][1], turns[1][1] if len(turns) == 3 else 0.0, float(round(end / TWO_PI))


def _smooth(low: tuple, high: tuple) -> bool:
    """The same revolution and no deflection changing by pi or more between two members' _turns."""
    return low[3] == high[3] and max(abs(a - b) for a, b in zip(low[:3], high[:3], strict=True)) < math.pi


def _refine(family: _Family, name: str, bracket: tuple, ends: tuple, length: float) -> tuple | None:
    """A part of a bracket that is smooth (_smooth) and where the length still crosses L, or None.

    Bisection on the scalar word, keeping the half where the length crosses L, at most
    REFINE_STEPS times: a jump (where deflections wrap through 2 pi) stays inside.
    """
    (low, high, f_low, f_high), (t_low, t_high) = bracket, ends
    for _ in range(REFINE_STEPS):
        mid = 0.5 * (low + high)
        candidate = _member(family.member, mid, name, family.shape)
        if candidate is None:
            return None
        f_mid, t_mid = candidate.length - length, _turns(candidate)
        if f_low * f_mid <= 0.0:
            high, f_high, t_high = mid, f_mid, t_mid
        else:
            low, f_low, t_low = mid, f_mid, t_mid
        if _smooth(t_low, t_high):
            return low, high, f_low, f_high
    return None


def _root(family: _Family, name: str, bracket: tuple[float, float, float, float], length: float) -> _Candidate | None:
    """Family member with word ``name`` in the bracket that is ``length`` long (None if none).

    ``bracket``: (low, high, residual at low, residual at high), the residuals (length - L)
    from the scan. Brent's method on the scalar words, at most ROOT_ITERATIONS steps, the
    parameter to ROOT_XTOL of its scale; an end already within LENGTH_TOL / 2 is taken as
    it is. The member found is evaluated once more and must be within LENGTH_TOL.
    """
    shape = family.shape
    low, high, f_low, f_high = bracket
    known = {low: f_low, high: f_high}

    def residual(lam: float) -> float:
        if lam in known:
            return known[lam]
        candidate = _member(family.member, lam, name, shape)
        if candidate is None:
            raise _WordVanishedError
        return candidate.length - length

    tol = LENGTH_TOL * length
    if min(abs(f_low), abs(f_high)) <= 0.5 * tol:
        lam = low if abs(f_low) <= abs(f_high) else high
    else:
        try:
            lam = brentq(
                residual,
                low,
                high,
                xtol=ROOT_XTOL * family.scale,
                rtol=4.0 * np.finfo(float).eps,
                maxiter=ROOT_ITERATIONS,
            )
        except (_WordVanishedError, ValueError, RuntimeError):  # RuntimeError: no convergence
            return None
    candidate = _member(family.member, lam, name, shape)
    if candidate is None or abs(candidate.length - length) > tol:
        return None  # the bracket straddled a jump of the length
    return candidate


def _shortest(starts: list[_Start], shape: _Shape) -> float:
    """Length of the shortest word from any of the starts to the threshold."""
    best = math.inf
    for start in starts:
        setting = _final_extension(start, shape)(0.0)
        for name in WORDS:
            word = _word(name, setting, shape)
            if word is not None:
                best = min(best, setting.extra + word.length)
    return best


# ---------------------------------------------------------------------------------------
# Segments and samples


def _segments(candidate: _Candidate, shape: _Shape) -> list[Segment]:
    """The candidate as segments: the start's prefix, the pieces before the word, the word, the final."""
    setting, word = candidate
    segments = list(setting.start.prefix)
    for piece in setting.before:
        is_turn = piece[0] == "turn"
        segments += _turn_segments(piece[1], piece[2], shape) if is_turn else [("straight", piece[1], 0.0, 0.0)]
    for i, (d, delta) in enumerate(word.turns):
        continued = i == 0 and setting.origin.direction != 0
        segments += _continued_turn(setting.origin, delta, shape) if continued else _turn_segments(d, delta, shape)
        if i == 0 and word.name[1] == "S":
            segments.append(("straight", word.straight, 0.0, 0.0))
    segments.append(("straight", setting.after, 0.0, 0.0))
    merged: list[Segment] = []
    for seg in segments:
        if seg[1] <= 0.0:
            continue
        if merged and seg[0] == merged[-1][0] == "straight":
            merged[-1] = ("straight", merged[-1][1] + seg[1], 0.0, 0.0)
        else:
            merged.append(seg)
    return merged


def _continued_turn(start: _Start, delta: float, shape: _Shape) -> list[Segment]:
    """Segments of the first turn when it continues the aircraft's current turn."""
    k = start.direction * shape.kappa
    arc = max(delta - 0.5 * (start.entry.regular + shape.regular), 0.0) / shape.kappa
    return [
        ("clothoid", _remaining_ramp(start, shape), start.kappa0, k),
        ("arc", arc, k, k),
        ("clothoid", shape.ramp, k, 0.0),
    ]


class _Samples(NamedTuple):
    """Sampled path, arrays of shape (nodes + 1,), and the exact end pose of its segments."""

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray
    u: np.ndarray
    end: Pose


def _sample(segments: list[Segment], pose: Pose, length: float, nodes: int) -> _Samples:
    """Uniform samples s = 0, h, ..., L of the path flown from ``pose``; ``end``: its exact end."""
    rows = [(n, ka, (kb - ka) / n if kind == "clothoid" else 0.0, 0.5 * (ka + kb) * n) for kind, n, ka, kb in segments]
    lengths, kappa_a, rate, turned = np.array(rows).T
    bounds = np.concatenate(([0.0], np.cumsum(lengths)))
    s = np.arange(nodes + 1) * (length / nodes)  # np.linspace's values, without its overhead
    s[-1] = length
    index = np.minimum(np.searchsorted(bounds, s, side="right") - 1, len(segments) - 1)
    ka, u, tau = kappa_a[index], rate[index], s - bounds[index]
    # one pass of _offsets: each segment's end, then each sample from its segment's start
    k = len(segments)
    offsets = _offsets(np.concatenate((kappa_a, ka)), np.concatenate((rate, u)), np.concatenate((lengths, tau)))
    # pose at the start of each segment (and at the end of the last), accumulated in flight order
    heading = np.cumsum(np.concatenate(([pose[2]], turned)))
    start = np.cumsum(np.concatenate(([complex(pose[0], pose[1])], np.exp(1j * heading[:-1]) * offsets[:k])))
    psi0 = heading[index]
    z = start[index] + np.exp(1j * psi0) * offsets[k:]
    psi = psi0 + tau * (ka + 0.5 * u * tau)
    end = (float(start[-1].real), float(start[-1].imag), float(heading[-1]))
    return _Samples(s, z.real.copy(), z.imag.copy(), psi, ka + u * tau, u, end)


# ---------------------------------------------------------------------------------------
# Public functions


class _Level(NamedTuple):
    """Turn curvature and sharpness of one attempt, and the sample spacing clothoids snap to."""

    kappa: float
    sigma: float
    spacing: float
    """Clothoids are made whole multiples of this [m] (0: not snapped)."""
    checked: bool
    """Elementary turns that the samples may not resolve (ELEMENTARY_TOL) are not used."""


def _snapped(kappa_change: float, sigma: float, spacing: float) -> float:
    """Sharpness <= sigma making a ramp of kappa_change a whole number of ``spacing`` long."""
    if spacing <= 0.0 or kappa_change <= 0.0:
        return sigma
    steps = max(math.ceil(kappa_change / (sigma * spacing) - ROUND), 1)
    return kappa_change / (steps * spacing)


def _levels(length: float, nodes: int, kappa_max: float, sigma_max: float) -> list[_Level]:
    """Attempts in order: turns sized to the sampling (standard, then gentle), then the limits.

    The sized levels snap every clothoid to whole samples and use only the elementary turns
    the samples resolve; then the limits, snapped with any elementary turn, then not snapped
    (the samples of those last two are accepted only if they happen to resolve the turns).
    """
    h = length / nodes
    kappa = min(kappa_max, ARC_PER_SAMPLE / h)
    gentle = min(kappa_max, GENTLE_ARC_PER_SAMPLE / h)
    snapped_limit = _snapped(kappa_max, sigma_max, h)
    levels = [
        _Level(kappa, _snapped(kappa, sigma_max, h), h, True),
        _Level(gentle, _snapped(gentle, min(sigma_max, GENTLE_SHARPNESS_PER_SAMPLE / h**2), h), h, True),
        _Level(kappa_max, snapped_limit, h, True),
        _Level(kappa_max, snapped_limit, h, False),
        _Level(kappa_max, sigma_max, 0.0, False),
    ]
    return [lv for i, lv in enumerate(levels) if lv not in levels[:i]]


def _starts(pose: Pose, kappa0: float, level: _Level) -> tuple[list[_Start], _Shape]:
    """Roll-out start, and the continued-turn start when the aircraft is turning."""
    shape = _shape(level.kappa, level.sigma, level.spacing if level.checked else 0.0)
    starts = [_rollout(pose, kappa0, shape, _snapped(abs(kappa0), level.sigma, level.spacing))]
    sigma1 = _snapped(level.kappa - abs(kappa0), level.sigma, level.spacing)
    continued = _continuation(pose, kappa0, shape, sigma1)
    if continued is not None:
        starts.append(continued)
    return starts, shape


def _input_reason(values: dict[str, float], kappa0: float, kappa_max: float) -> str:
    """Why the numbers cannot be used (non-finite, non-positive limits, kappa0 beyond), or ''."""
    for name, value in values.items():
        if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)):
            return f"{name} must be a finite number, got {value!r}"
    for name in ("kappa_max", "sigma_max"):
        if not values[name] > 0.0:
            return f"{name} must be positive, got {values[name]!r}"
    if abs(kappa0) > kappa_max * (1.0 + ROUND):
        return f"initial curvature {kappa0:.4g} 1/m exceeds the limit {kappa_max:.4g} 1/m"
    return ""


def shortest_flyable_length(
    x0: float, y0: float, psi0: float, kappa0: float, kappa_max: float, sigma_max: float
) -> float:
    """Length [m] of the shortest CC word this module builds to the threshold.

    At least the Dubins bound D (radius 1 / kappa_max); a path of any length from this up
    is attempted by :func:`flyable_path`. NaN for invalid input, inf if no word exists.

    Parameters
    ----------
    x0, y0 : float
        Aircraft position [m], runway frame.
    psi0 : float
        Heading [rad].
    kappa0 : float
        Current curvature [1/m], |kappa0| <= kappa_max.
    kappa_max : float
        Curvature limit [1/m] (g tan(max_bank) / V**2).
    sigma_max : float
        Curvature-rate limit [1/m**2] (max_roll_rate g / V**3).
    """
    values = {"x0": x0, "y0": y0, "psi0": psi0, "kappa0": kappa0, "kappa_max": kappa_max, "sigma_max": sigma_max}
    if _input_reason(values, kappa0, kappa_max):
        return math.nan
    kappa0 = max(-kappa_max, min(kappa_max, kappa0))
    starts, shape = _starts((x0, y0, psi0), kappa0, _Level(kappa_max, sigma_max, 0.0, False))
    return _shortest(starts, shape)


def _failed(message: str) -> GeometricPath:
    """A result with nothing built."""
    empty = np.empty(0)
    return GeometricPath(False, message, empty, empty, empty, empty, empty, empty)


def _chord_deficit(segments: list[Segment], length: float, nodes: int) -> float:
    """A lower bound on L minus the polyline length of the samples (the chords of the intervals).

    An interval inside one segment, its curvature of one sign and its turn at most pi, has a
    chord no longer than the arc of its least |kappa| (Schur's comparison theorem): it is at
    least h - 2 sin(kappa h / 2) / kappa shorter than h. Every other chord is at most h.
    """
    h = length / nodes
    bounds = np.cumsum([0.0] + [seg[1] for seg in segments])
    curvature = np.array([segments[0][2]] + [seg[3] for seg in segments])
    s = np.arange(nodes + 1) * h
    kappa = np.abs(np.interp(s, bounds, curvature))
    signs = np.sign(np.interp(s, bounds, curvature))
    inside = np.diff(np.searchsorted(bounds, s, side="right")) == 0
    least = np.minimum(kappa[1:], kappa[:-1])
    inside &= (signs[1:] * signs[:-1] >= 0.0) & (np.maximum(kappa[1:], kappa[:-1]) * h <= math.pi) & (least > 0.0)
    least = least[inside]
    return float((h - 2.0 * np.sin(0.5 * least * h) / least).sum())


def _heading_mismatch(segments: list[Segment], length: float, nodes: int) -> float:
    """The samples' trapezoid integral of kappa minus the heading change, from the segments alone.

    kappa is piecewise linear: a kink (curvature rate jumping by du) at a fraction t of a sample
    interval adds du h**2 t (1 - t) / 2 to the trapezoid sum; elsewhere the sum is exact.
    """
    h = length / nodes
    total, start, rate = 0.0, 0.0, None
    for kind, n, ka, kb in segments:
        here = (kb - ka) / n if kind == "clothoid" else 0.0
        if rate is not None and here != rate:
            t = start / h - math.floor(start / h)
            total += (here - rate) * h * h * t * (1.0 - t) / 2.0
        start, rate = start + n, here
    return abs(total)


def _build(pose: Pose, candidate: _Candidate, shape: _Shape, length: float, nodes: int, measure: bool = True):
    """Samples of the candidate and the reason they cannot be used ('' if they can).

    ``measure=False``: a candidate whose kinks of kappa alone spoil the trapezoid heading, or
    whose curvature alone makes the polyline too short, is rejected before sampling (samples
    None), without the numbers in the reason.
    """
    segments = _segments(candidate, shape)
    if not measure and (
        _heading_mismatch(segments, length, nodes) > RESOLUTION_MARGIN * HEADING_INTEGRAL_TOL
        or _chord_deficit(segments, length, nodes) > RESOLUTION_MARGIN * LENGTH_REL_TOL * length
    ):
        return segments, None, f"{nodes + 1} samples do not resolve the turns: use more nodes"
    samples = _sample(segments, pose, length, nodes)
    turns = round(samples.end[2] / TWO_PI)
    end_error = math.hypot(samples.end[0], samples.end[1])
    if end_error > END_TOL * length or abs(samples.end[2] - TWO_PI * turns) > HEADING_END_TOL:
        return segments, samples, f"internal error: the path ends {end_error:.3g} m from the threshold"
    samples.psi[0], samples.psi[-1] = pose[2], TWO_PI * turns
    s, kappa = samples.s, samples.kappa
    mismatch = abs(float((0.5 * (kappa[1:] + kappa[:-1]) * (s[1:] - s[:-1])).sum()) - (samples.psi[-1] - pose[2]))
    polyline = float(np.hypot(samples.x[1:] - samples.x[:-1], samples.y[1:] - samples.y[:-1]).sum())
    if mismatch > RESOLUTION_MARGIN * HEADING_INTEGRAL_TOL or abs(polyline - length) > (
        RESOLUTION_MARGIN * LENGTH_REL_TOL * length
    ):
        return (
            segments,
            samples,
            (
                f"{nodes + 1} samples do not resolve the turns (heading mismatch {mismatch:.3g} rad, "
                f"polyline {polyline - length:+.3g} m): use more nodes"
            ),
        )
    return segments, samples, ""


def flyable_path(
    x0: float,
    y0: float,
    psi0: float,
    kappa0: float,
    length: float,
    kappa_max: float,
    sigma_max: float,
    nodes: int = 100,
    turn: int = 0,
) -> GeometricPath:
    """Continuous-curvature path of exactly ``length`` from the aircraft to the threshold.

    Any consistent length unit works (metres, or lengths over the distance to the threshold):
    every tolerance is relative to the length or to the turn radius.

    Parameters
    ----------
    x0, y0 : float
        Aircraft position [m], runway frame (threshold at the origin, landing toward +x).
    psi0 : float
        Heading [rad], any branch (returned as ``psi[0]``).
    kappa0 : float
        Current curvature [1/m] (-g tan(bank) / V**2), |kappa0| <= kappa_max.
    length : float
        Path length L [m] to fly.
    kappa_max : float
        Curvature limit [1/m].
    sigma_max : float
        Curvature-rate limit [1/m**2].
    nodes : int
        Number of sample intervals; the samples are at s = i L / nodes.
    turn : {0, 1, -1}
        0: any path; +1: only a net left (counter-clockwise) turn, ``psi[-1] > psi[0]``; -1:
        only a net right turn or none, ``psi[-1] <= psi[0]``. This is the planner's split of
        the heading into turn branches (:func:`homotopy_core.turn_branches`: the
        right branch psi0 mod 2 pi in [0, 2 pi) includes no turn), so a path found for a turn
        is on that turn's branch.

    Returns
    -------
    GeometricPath
        ``ok`` with the samples, or ``ok=False`` and the reason (never raises).
    """
    values = {"x0": x0, "y0": y0, "psi0": psi0, "kappa0": kappa0, "length": length}
    reason = _request_reason(values | {"kappa_max": kappa_max, "sigma_max": sigma_max}, nodes, turn)
    if reason:
        return _failed(reason)
    kappa0 = max(-kappa_max, min(kappa_max, kappa0))
    pose = (float(x0), float(y0), float(psi0))
    return _search(pose, kappa0, float(length), (kappa_max, sigma_max), int(nodes), int(turn))


def _request_reason(values: dict[str, float], nodes: object, turn: object) -> str:
    """Why flyable_path cannot be asked this (invalid input, shorter than D), or ''."""
    reason = _input_reason(values, values["kappa0"], values["kappa_max"])
    if reason:
        return reason
    if not values["length"] > 0.0:
        return f"length must be positive, got {values['length']!r}"
    if isinstance(nodes, bool) or not (isinstance(nodes, (int, np.integer)) and nodes >= 1):
        return f"nodes must be a positive integer, got {nodes!r}"
    if isinstance(turn, bool) or not (isinstance(turn, (int, np.integer)) and turn in (-1, 0, 1)):
        return f"turn must be -1 (right), 0 (any) or +1 (left), got {turn!r}"
    bound = shortest_length(values["x0"], values["y0"], values["psi0"], 1.0 / values["kappa_max"])
    if values["length"] < bound * (1.0 - ROUND):
        return f"length {values['length']:.6g} m is below the Dubins bound D = {bound:.6g} m: no flyable path"
    return ""


class _Search:
    """State of one flyable_path search: the levels' starts (made when first needed) and the budget left."""

    def __init__(self, pose: Pose, kappa0: float, length: float, limits: tuple[float, float], nodes: int, turn: int):
        self.pose, self.kappa0, self.length, self.nodes, self.turn = pose, kappa0, length, nodes, turn
        self.levels = _levels(length, nodes, *limits)
        self._starts: dict[int, tuple[list[_Start], _Shape]] = {}
        self.grid = _length_grid(length)
        levels = self.levels
        self.twins = {i - 1: i for i in range(2, len(levels)) if levels[i - 1] == levels[i]._replace(checked=True)}
        """{checked level: the unchecked level with the same turns}, both after the first: scanned once (_twin_scan)."""
        self.roots_left, self.refines_left = ROOT_BUDGET, REFINE_BUDGET
        self.exhausted = False
        """A bracket was left untried for want of budget."""
        self.rejected = ""
        """Why the first candidate built was rejected ('' if none was)."""

    def starts(self, level: int) -> tuple[list[_Start], _Shape]:
        """The level's starts and shape (a checked twin's: its twin's, the elementary turns checked)."""
        if level not in self._starts:
            if level in self.twins:
                starts, shape = self.starts(self.twins[level])
                spacing = self.levels[level].spacing
                starts = [start._replace(entry=start.entry._replace(spacing=spacing)) for start in starts]
                self._starts[level] = starts, shape._replace(spacing=spacing)
            else:
                self._starts[level] = _starts(self.pose, self.kappa0, self.levels[level])
        return self._starts[level]

    def check(self, level: int) -> float:
        """The spacing a level's scan checks the elementary turns against for its checked twin (0: none)."""
        return self.levels[level].spacing if level in self.twins.values() else 0.0

    def final(self, level: int) -> list[_Family]:
        starts, shape = self.starts(level)
        return _final_families(level, starts, shape, self.grid, self.check(level))

    def others(self, level: int) -> list[_Family]:
        starts, shape = self.starts(level)
        return _other_families(level, starts, shape, self.grid, self.check(level))

    def turns_as_asked(self, revolutions: float) -> bool:
        """Whether a path ending at heading 2 pi revolutions turns the way asked (self.turn != 0)."""
        net = TWO_PI * revolutions - self.pose[2]
        return net > 0.0 if self.turn > 0 else net <= 0.0

    def first_path(self, families: list[_Family], scan: _Scan, eligible: set[int]) -> GeometricPath | None:
        """The first bracket (best first) whose root is found and whose samples resolve it, within the budget."""
        allowed = np.array([f.level in eligible for f in families])
        brackets = _brackets(scan, self.length, self.pose[2], self.turn, allowed, BRACKET_LIMIT)
        for f, w, smooth, *bracket, ends in brackets:
            family = families[f]
            if not smooth:
                if self.refines_left <= 0:
                    self.exhausted = True
                    break
                self.refines_left -= 1
                bracket = _refine(family, WORDS[w], bracket, ends, self.length)
                if bracket is None:
                    continue
            if self.roots_left <= 0:
                self.exhausted = True
                return None
            self.roots_left -= 1
            candidate = _root(family, WORDS[w], bracket, self.length)
            if candidate is None or (self.turn and not self.turns_as_asked(_turns(candidate)[3])):
                continue  # (a bracket across a jump may have its root on the other revolution)
            segments, samples, reason = _build(
                self.pose, candidate, family.shape, self.length, self.nodes, not self.rejected
            )
            if not reason and self.turn and (samples.psi[-1] > self.pose[2]) != (self.turn > 0):
                reason = "internal error: the path turns the wrong way"
            if not reason:
                return _path(samples, segments, self.pose, f"{family.label}, {candidate.turning:.3g} rad of turns")
            self.rejected = self.rejected or reason
        return None


def _search(
    pose: Pose, kappa0: float, length: float, limits: tuple[float, float], nodes: int, turn: int = 0
) -> GeometricPath:
    """The first path in order of preference whose samples resolve it, or why there is none.

    Two scans at most (module docstring, *Search and budget*): family 1 at the
    first level, then, if that gives no path, every other family of every level.
    """
    with np.errstate(all="ignore"):  # a word that does not exist is NaN in a scan
        return _two_scans(_Search(pose, kappa0, length, limits, nodes, turn))


def _two_scans(search: _Search) -> GeometricPath:
    """:func:`_search` with numpy's floating-point warnings off."""
    pose, length, turn = search.pose, search.length, search.turn
    reach = length * (1.0 + LENGTH_TOL)
    first = search.final(0)
    scan = _scan(first)
    shortest = _shortest_by_level(scan, first, len(search.levels))
    path = search.first_path(first, scan, {0} if shortest[0] <= reach else set())
    if path is not None:
        return path
    rest = range(1, len(search.levels))
    families = (search.others(0) if shortest[0] <= reach else []) + [
        f for level in rest for f in search.final(level) + search.others(level)
    ]
    scanned = [f for f in families if f.level not in search.twins]
    scan = _scan(scanned)
    if len(scanned) < len(families):
        scan = _twin_scan(scan, scanned, families, search.twins)
    shortest = np.minimum(shortest, _shortest_by_level(scan, families, len(search.levels)))
    eligible = {level for level in range(len(search.levels)) if shortest[level] <= reach}
    path = search.first_path(families, scan, eligible)
    if path is not None:
        return path
    if search.rejected:
        return _failed(search.rejected)
    # the last level is the limits as given: its shortest is shortest_flyable_length's (for turn=0)
    least = float(_shortest_by_level(scan, families, len(search.levels), pose[2], turn)[-1])
    direction = {1: " turning left", -1: " turning right or not at all"}.get(turn, "")
    if length < least:
        return _failed(
            f"length {length:.6g} m is below the shortest continuous-curvature path{direction} ({least:.6g} m)"
        )
    budget = " within the search budget" if search.exhausted else ""
    return _failed(
        f"no continuous-curvature path of length {length:.6g} m found{direction}{budget} (shortest {least:.6g} m)"
    )


def _path(samples: _Samples, segments: list[Segment], pose: Pose, message: str) -> GeometricPath:
    """The result for an accepted path."""
    net = samples.psi[-1] - pose[2]
    return GeometricPath(
        True,
        message,
        samples.s,
        samples.x,
        samples.y,
        samples.psi,
        samples.kappa,
        samples.u,
        tuple((kind, float(length), float(ka), float(kb)) for kind, length, ka, kb in segments),
        int(np.sign(net)),
        float(sum(seg[1] for seg in segments)),
    )
