"""Compile-time mathematics of fuzzy sets over a universe: pieces, areas, moments, centroids.

One source of truth for every number that a backend folds into generated code and that the
reference interpreter uses at run time: the linear pieces of a piecewise-linear set over the
universe ``[lo, hi]``, the closed-form area ``A = ∫ mu`` and moment ``M = ∫ x·mu`` (gaussian
via ``math.erf``), a set's centroid for the weighted average, and the area and moment of a
linear piece clipped at a firing degree, ``∫ min(w, mu)``, for the exact centroid of min
implication.  Pure Python floats; nothing here sees an input value.
"""

# ruff: noqa: FURB136 - min/max/clamp are spelled out: the text is the definition (NaN order)
from __future__ import annotations

import itertools
import math
from functools import lru_cache

from fbdsl.ir import PIECEWISE_LINEAR, FuzzySet, Shape

#: A linear piece of a membership function: from (x0, y0) to (x1, y1), x0 < x1.
Piece = tuple[float, float, float, float]


def knots(fs: FuzzySet) -> tuple[tuple[tuple[float, float], ...], float, float]:
    """The knots ``((x, y), ...)`` of a piecewise-linear set, and its constant values left
    of the first and right of the last knot (heights applied).  Equal x in a row is a
    vertical jump."""
    pts, left, right = _unit_knots(fs)
    h = fs.height
    if h == 1.0:
        return pts, left, right
    return tuple((x, h * y) for x, y in pts), h * left, h * right


def _unit_knots(fs: FuzzySet) -> tuple[tuple[tuple[float, float], ...], float, float]:
    p = fs.params
    shape = fs.shape
    if shape is Shape.TRIANGLE:
        a, b, c = p
        return ((a, 0.0), (b, 1.0), (c, 0.0)), 0.0, 0.0
    if shape is Shape.TRAPEZOID:
        a, b, c, d = p
        return ((a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)), 0.0, 0.0
    if shape is Shape.LEFT_SHOULDER:
        a, b = p
        return ((a, 1.0), (b, 0.0)), 1.0, 0.0
    if shape is Shape.RIGHT_SHOULDER:
        a, b = p
        return ((a, 0.0), (b, 1.0)), 0.0, 1.0
    if shape is Shape.RECTANGLE:
        a, b = p
        return ((a, 0.0), (a, 1.0), (b, 1.0), (b, 0.0)), 0.0, 0.0
    if shape is Shape.POINTS:
        pts = tuple((p[i], p[i + 1]) for i in range(0, len(p), 2))
        return pts, pts[0][1], pts[-1][1]
    raise ValueError(f"set '{fs.name}' ({shape.value}) is not piecewise linear")


@lru_cache(maxsize=4096)
def pieces(fs: FuzzySet, lo: float, hi: float) -> tuple[Piece, ...]:
    """The linear pieces of ``fs`` restricted to ``[lo, hi]``, left to right.

    The constant extensions (a shoulder's plateau, the ends of a ``points`` list) are
    included where they fall inside the universe; zero-width pieces (vertical jumps) are
    dropped because they carry no area.  Together the pieces cover ``[lo, hi]`` exactly.
    """
    pts, left, right = knots(fs)
    full: list[Piece] = [(-math.inf, pts[0][0], left, left)]
    full += [(x0, x1, y0, y1) for (x0, y0), (x1, y1) in itertools.pairwise(pts) if x0 < x1]
    full.append((pts[-1][0], math.inf, right, right))
    out: list[Piece] = []
    for x0, x1, y0, y1 in full:
        a, b = max(x0, lo), min(x1, hi)
        if not a < b:
            continue
        out.append((a, b, _at(x0, x1, y0, y1, a), _at(x0, x1, y0, y1, b)))
    return tuple(out)


def _at(x0: float, x1: float, y0: float, y1: float, x: float) -> float:
    """The value at ``x`` of the line through (x0, y0), (x1, y1); constant pieces stay so."""
    if y0 == y1 or x == x0:
        return y0
    if x == x1:
        return y1
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def trapezoid_integrals(xa: float, xb: float, ya: float, yb: float) -> tuple[float, float]:
    """Area and moment of the linear function from (xa, ya) to (xb, yb):
    ``A = (xb-xa)(ya+yb)/2``, ``M = (xb-xa)/6 · (xa(2ya+yb) + xb(ya+2yb))``."""
    L = xb - xa
    return L * (ya + yb) / 2.0, L / 6.0 * (xa * (2.0 * ya + yb) + xb * (ya + 2.0 * yb))


@lru_cache(maxsize=4096)
def area_moment(fs: FuzzySet, lo: float, hi: float) -> tuple[float, float]:
    """``(∫ mu, ∫ x·mu)`` over ``[lo, hi]`` in closed form.

    Gaussian(m, s): ``A = s·sqrt(pi/2)·(erf((hi-m)/(s√2)) - erf((lo-m)/(s√2)))`` and
    ``M = m·A + s²·(g(lo) - g(hi))``.  A singleton has measure zero: ``(0, 0)``.
    """
    if fs.shape is Shape.SINGLETON:
        return 0.0, 0.0
    if fs.shape is Shape.GAUSSIAN:
        m, s = fs.params
        r2 = math.sqrt(2.0)
        area = s * math.sqrt(math.pi / 2.0) * (math.erf((hi - m) / (s * r2))
                                               - math.erf((lo - m) / (s * r2)))
        g_lo = math.exp(-0.5 * ((lo - m) / s) ** 2)
        g_hi = math.exp(-0.5 * ((hi - m) / s) ** 2)
        area, moment = area, m * area + s * s * (g_lo - g_hi)
        h = fs.height
        return (area, moment) if h == 1.0 else (h * area, h * moment)
    area = moment = 0.0
    for x0, x1, y0, y1 in pieces(fs, lo, hi):
        a, mo = trapezoid_integrals(x0, x1, y0, y1)
        area += a
        moment += mo
    return area, moment


@lru_cache(maxsize=4096)
def centroid(fs: FuzzySet, lo: float, hi: float) -> float:
    """The point ``p`` a set stands for in the weighted average: a singleton's value, else
    its centroid ``M/A`` over ``[lo, hi]``.  A set of zero area there (a degenerate
    triangle, say) stands for the middle of its highest knots, clamped to the universe."""
    if fs.shape in (Shape.SINGLETON, Shape.CONSTANT):
        return fs.params[0]
    area, moment = area_moment(fs, lo, hi)
    if area > 0.0:
        return moment / area
    if fs.shape is Shape.GAUSSIAN:
        p = fs.params[0]
    else:
        pts, _, _ = knots(fs)
        top = max(y for _, y in pts)
        xs = [x for x, y in pts if y == top]
        p = (xs[0] + xs[-1]) / 2.0
    return lo if p < lo else (hi if p > hi else p)


def clipped_piece(w: float, piece: Piece) -> tuple[float, float]:
    """Area and moment of ``min(w, y(x))`` over one linear piece ``(x0, x1, y0, y1)``.

    ``min(w, y)`` is linear on each side of the crossing ``y(x) = w``: with
    ``t = clip((w - y0) / (y1 - y0), 0, 1)`` and ``xc = x0 + (x1 - x0)·t``, the clipped
    function is the trapezoid from (x0, min(w, y0)) to (xc, mc) plus the one from
    (xc, mc) to (x1, min(w, y1)), where ``mc = min(w, y0 + (y1 - y0)·t)`` (equal to ``w``
    when the crossing is inside the piece).  A flat piece is the single trapezoid of
    height ``min(w, y0)``.
    """
    x0, x1, y0, y1 = piece
    m0 = y0 if y0 < w else w
    m1 = y1 if y1 < w else w
    if y0 == y1:
        return trapezoid_integrals(x0, x1, m0, m1)
    dy = y1 - y0
    t = (w - y0) / dy
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    yc = y0 + dy * t
    mc = yc if yc < w else w
    xc = x0 + (x1 - x0) * t
    a1, mo1 = trapezoid_integrals(x0, xc, m0, mc)
    a2, mo2 = trapezoid_integrals(xc, x1, mc, m1)
    return a1 + a2, mo1 + mo2


def clipped_area_moment(w: float, fs: FuzzySet, lo: float, hi: float) -> tuple[float, float]:
    """``(∫ min(w, mu), ∫ x·min(w, mu))`` over ``[lo, hi]`` for a piecewise-linear set."""
    if fs.shape not in PIECEWISE_LINEAR:
        raise ValueError(f"exact min-implication centroid needs a piecewise-linear set; "
                         f"'{fs.name}' is {fs.shape.value}")
    area = moment = 0.0
    for piece in pieces(fs, lo, hi):
        a, mo = clipped_piece(w, piece)
        area += a
        moment += mo
    return area, moment
