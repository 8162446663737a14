"""The reference interpreter: the living definition of fbdsl's numeric semantics.

Small, scalar and pure Python, written to be obviously correct rather than fast.  Every
fast backend is tested against it.  For one row of crisp inputs it computes:

1. **Inputs.**  A crisp value that is NaN becomes the input's ``nan_value``; then it is
   clamped to ``[lo, hi]`` (so ±inf become the bounds).  Derived inputs, in IR order:
   the expression is evaluated over the sanitized values and sanitized the same way.
2. **Expressions** are IEEE double: ``x/0`` gives ±inf or NaN (never an exception),
   ``sqrt(x<0)`` is NaN, ``exp`` overflows to inf, ``cos``/``sin`` take degrees (NaN for
   ±inf).  ``min(a, b) = b if b < a else a``, ``max(a, b) = b if b > a else a``,
   ``clamp(x, lo, hi) = lo if x < lo else (hi if x > hi else x)`` (NaN passes through).
3. **Memberships** (``membership``): triangle(a,b,c) is 0 if x<a or x>c, (x-a)/(b-a) if
   x<b, 1 if x==b, (c-x)/(c-b) if x>b; trapezoid(a,b,c,d) is 0 if x<a or x>d, (x-a)/(b-a)
   if x<b, 1 if b<=x<=c, (d-x)/(d-c) if x>c; left_shoulder(a,b) is 1 if x<=a, 0 if x>=b,
   else (b-x)/(b-a); right_shoulder(a,b) is 0 if x<=a, 1 if x>=b, else (x-a)/(b-a);
   rectangle(a,b) is 1 if a<=x<=b else 0; singleton(v) is 1 if x==v else 0;
   gaussian(m,s) is exp(-0.5*((x-m)/s)**2); points is y0 for x<=x0, yn for x>=xn, else
   y_i + (y_i+1 - y_i)*(x - x_i)/(x_i+1 - x_i) on the first segment with x_i < x_i+1 and
   x_i <= x <= x_i+1 (at a vertical jump the first matching segment wins).
4. **Antecedents.**  Hedges apply innermost first (the ``hedges`` tuple right to left):
   very = mu**2, somewhat = sqrt(mu).  not = 1 - v; and = min or product folded left to
   right; or = max or probsum ``a + b - a*b`` folded left to right.
5. **Firing degree** of a rule = ``weight * antecedent degree``.
6. **Defuzzification** per output, over its own rules in IR order (``_defuzzify``):

   * centroid, EXACT (aggregation sum): product implication gives
     ``sum(w_i*M_i) / sum(w_i*A_i)`` with ``A_i, M_i`` the area and moment of set i over
     the universe (``fbdsl.semantics.setmath.area_moment``); min implication uses the clipped
     ``A_i(w_i), M_i(w_i)`` of ``min(w_i, mu_i)`` (``setmath.clipped_area_moment``).
     Sums run over the rules in order, starting from 0.0.
   * SAMPLED with N cells: ``dx = (hi-lo)/N``, ``x_k = lo + (k+0.5)*dx``;
     ``agg_k`` = fold over the rules, starting at 0.0, of ``AGG(acc, IMP(w_i, mu_i(x_k)))``
     with IMP min -> ``min(w, mu)``, product -> ``w*mu`` and AGG sum ``a+b``, max
     ``max(a, b)``, bounded_sum ``min(1, a+b)``, probsum ``a+b-a*b``.  Cumulative sums
     ``C_k`` run left to right and ``S = C_{N-1}``.  centroid = ``sum(x_k*agg_k) / S``;
     bisector: the smallest k with ``C_k >= S/2``, result
     ``lo + dx*(k + (S/2 - C_{k-1})/agg_k)`` (``C_{-1} = 0``); mean_of_maxima:
     ``m = max agg_k``, the mean of the ``x_k`` with ``agg_k == m``.
   * DIRECT weighted average: ``sum(w_i*p_i) / sum(w_i)`` with ``p_i`` the set's
     centroid over the universe (a singleton: its value; ``setmath.centroid``).

   A zero denominator (``S == 0``, ``m == 0``, ``sum(w_i*A_i) == 0``, ``sum(w_i) == 0``)
   gives the output's ``default``.  An output without rules is its default.
7. **Commands**: ``clamp(expr, lo, hi)`` with the clamp above, over the sanitized inputs
   and the outputs.  Results are ``Controller.result_names``.
"""

# ruff: noqa: FURB136 - min/max/clamp are spelled out: the text is the definition (NaN order)
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from fbdsl import ir
from fbdsl.evaluator import as_batch
from fbdsl.semantics import setmath

# ----------------------------------------------------------------------------- scalars


def fmin(a: float, b: float) -> float:
    """``min(a, b)``: ``b if b < a else a`` (so a NaN ``a`` is kept, a NaN ``b`` is not)."""
    return b if b < a else a


def fmax(a: float, b: float) -> float:
    """``max(a, b)``: ``b if b > a else a``."""
    return b if b > a else a


def clamp(x: float, lo: float, hi: float) -> float:
    """``lo if x < lo else (hi if x > hi else x)``; NaN passes through."""
    return lo if x < lo else (hi if x > hi else x)


def div(a: float, b: float) -> float:
    """IEEE division: ``x/0`` is ±inf, ``0/0`` and ``nan/0`` are NaN."""
    if b == 0.0:
        if a == 0.0 or math.isnan(a):
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)
    return a / b


def sqrt(x: float) -> float:
    """IEEE square root: NaN below zero."""
    return math.sqrt(x) if x >= 0.0 else math.nan


def exp(x: float) -> float:
    """IEEE exponential: overflows to inf."""
    try:
        return math.exp(x)
    except OverflowError:
        return math.inf


def cos_deg(x: float) -> float:
    """Cosine of ``x`` degrees; NaN for ±inf."""
    return math.cos(math.radians(x)) if math.isfinite(x) else math.nan


def sin_deg(x: float) -> float:
    """Sine of ``x`` degrees; NaN for ±inf."""
    return math.sin(math.radians(x)) if math.isfinite(x) else math.nan


FUNCTIONS: dict[str, Callable[..., float]] = {
    "min": fmin, "max": fmax, "abs": abs, "sqrt": sqrt, "exp": exp,
    "cos": cos_deg, "sin": sin_deg, "clamp": clamp,
}

BINARY: dict[str, Callable[[float, float], float]] = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": div,
}


def eval_expr(e: ir.Expr, env: Mapping[str, float],
              leaf: Callable[[object], float] | None = None) -> float:
    """The value of an IR expression over variable values ``env``; ``leaf`` gives the
    values of the leaves only transition conditions have (ScopedVar, Degree)."""
    if isinstance(e, ir.Num):
        return e.value
    if isinstance(e, ir.Var):
        return env[e.name]
    if leaf is not None and isinstance(e, ir.ScopedVar | ir.Degree):
        return leaf(e)
    if isinstance(e, ir.Neg):
        return -eval_expr(e.operand, env, leaf)
    if isinstance(e, ir.BinOp):
        return BINARY[e.op](eval_expr(e.left, env, leaf), eval_expr(e.right, env, leaf))
    if isinstance(e, ir.Call):
        return FUNCTIONS[e.func](*(eval_expr(a, env, leaf) for a in e.args))
    raise NotImplementedError(f"reference: unhandled expression node {e!r}")


def sanitize(inp: ir.Input, x: float) -> float:
    """NaN -> the input's nan value, then clamp to its universe."""
    if math.isnan(x):
        x = inp.nan_value
    return clamp(x, inp.lo, inp.hi)


# ----------------------------------------------------------------------------- memberships


def membership(fs: ir.FuzzySet, x: float) -> float:
    """The membership degree of ``x`` in ``fs`` (semantics item 3)."""
    p = fs.params
    shape = fs.shape
    if shape is ir.Shape.TRIANGLE:
        a, b, c = p
        if x < a or x > c:
            return 0.0
        if x < b:
            return (x - a) / (b - a)
        if x == b:
            return 1.0
        return (c - x) / (c - b)
    if shape is ir.Shape.TRAPEZOID:
        a, b, c, d = p
        if x < a or x > d:
            return 0.0
        if x < b:
            return (x - a) / (b - a)
        if x <= c:
            return 1.0
        return (d - x) / (d - c)
    if shape is ir.Shape.LEFT_SHOULDER:
        a, b = p
        if x <= a:
            return 1.0
        if x >= b:
            return 0.0
        return (b - x) / (b - a)
    if shape is ir.Shape.RIGHT_SHOULDER:
        a, b = p
        if x <= a:
            return 0.0
        if x >= b:
            return 1.0
        return (x - a) / (b - a)
    if shape is ir.Shape.RECTANGLE:
        a, b = p
        return 1.0 if a <= x <= b else 0.0
    if shape is ir.Shape.SINGLETON:
        return 1.0 if x == p[0] else 0.0
    if shape is ir.Shape.GAUSSIAN:
        m, s = p
        z = (x - m) / s
        return math.exp(-0.5 * (z * z))   # z*z, not z**2: Python's ** raises on overflow
    if shape is ir.Shape.POINTS:
        xs, ys = p[0::2], p[1::2]
        if x <= xs[0]:
            return ys[0]
        if x >= xs[-1]:
            return ys[-1]
        for i in range(len(xs) - 1):
            if xs[i] < xs[i + 1] and xs[i] <= x <= xs[i + 1]:
                return ys[i] + (ys[i + 1] - ys[i]) * (x - xs[i]) / (xs[i + 1] - xs[i])
        raise AssertionError("unreachable: x lies between the first and last knot")
    raise NotImplementedError(f"reference: unhandled shape {shape}")


HEDGES: dict[ir.Hedge, Callable[[float], float]] = {
    ir.Hedge.VERY: lambda mu: mu * mu,
    ir.Hedge.SOMEWHAT: sqrt,   # IEEE: NaN below zero (an interpolation can give -5e-17)
}

AND: dict[ir.AndOp, Callable[[float, float], float]] = {
    ir.AndOp.MIN: fmin,
    ir.AndOp.PRODUCT: lambda a, b: a * b,
}

OR: dict[ir.OrOp, Callable[[float, float], float]] = {
    ir.OrOp.MAX: fmax,
    ir.OrOp.PROBSUM: lambda a, b: a + b - a * b,
}

IMPLICATION: dict[ir.Implication, Callable[[float, float], float]] = {
    ir.Implication.MIN: fmin,
    ir.Implication.PRODUCT: lambda w, mu: w * mu,
}

AGGREGATION: dict[ir.Aggregation, Callable[[float, float], float]] = {
    ir.Aggregation.SUM: lambda a, b: a + b,
    ir.Aggregation.MAX: fmax,
    ir.Aggregation.BOUNDED_SUM: lambda a, b: fmin(1.0, a + b),
    ir.Aggregation.PROBSUM: lambda a, b: a + b - a * b,
}


def _set(sets: tuple[ir.FuzzySet, ...], name: str) -> ir.FuzzySet:
    return next(s for s in sets if s.name == name)


def degree(ctl: ir.Controller, ante: ir.Antecedent, values: Mapping[str, float]) -> float:
    """The degree of an antecedent over sanitized input values (semantics item 4)."""
    ops = ctl.operators
    if isinstance(ante, ir.Is):
        mu = membership(_set(ctl.input(ante.var).sets, ante.set), values[ante.var])
        for hedge in reversed(ante.hedges):
            mu = HEDGES[hedge](mu)
        return mu
    if isinstance(ante, ir.Not):
        return 1.0 - degree(ctl, ante.operand, values)
    if isinstance(ante, ir.And | ir.Or):
        fold = AND[ops.and_op] if isinstance(ante, ir.And) else OR[ops.or_op]
        acc = degree(ctl, ante.operands[0], values)
        for operand in ante.operands[1:]:
            acc = fold(acc, degree(ctl, operand, values))
        return acc
    raise NotImplementedError(f"reference: unhandled antecedent node {ante!r}")


# ----------------------------------------------------------------------------- defuzzifiers


def _cells(out: ir.Output, n: int) -> tuple[float, list[float]]:
    dx = (out.hi - out.lo) / n
    return dx, [out.lo + (k + 0.5) * dx for k in range(n)]


@lru_cache(maxsize=256)
def _grid(fs: ir.FuzzySet, out: ir.Output, n: int) -> tuple[float, ...]:
    """``mu(x_k)`` of a set on an output's cells (constant, so computed once)."""
    return tuple(membership(fs, x) for x in _cells(out, n)[1])


def _aggregate(ops: ir.Operators, out: ir.Output, fired: list[tuple[ir.FuzzySet, float]],
               xs: list[float]) -> list[float]:
    imp, agg = IMPLICATION[ops.implication], AGGREGATION[ops.aggregation]
    grids = [(_grid(fs, out, len(xs)), w) for fs, w in fired]
    values = []
    for k in range(len(xs)):
        acc = 0.0
        for grid, w in grids:
            acc = agg(acc, imp(w, grid[k]))
        values.append(acc)
    return values


def _centroid_exact(ops: ir.Operators, out: ir.Output,
                    fired: list[tuple[ir.FuzzySet, float]]) -> float | None:
    if ops.aggregation is not ir.Aggregation.SUM:
        raise NotImplementedError("reference: exact centroid needs aggregation sum, got "
                                  f"{ops.aggregation.value}")
    num = den = 0.0
    for fs, w in fired:
        if ops.implication is ir.Implication.PRODUCT:
            area, moment = setmath.area_moment(fs, out.lo, out.hi)
            num += w * moment
            den += w * area
        else:
            area, moment = setmath.clipped_area_moment(w, fs, out.lo, out.hi)
            num += moment
            den += area
    return num / den if den != 0.0 else None


def _centroid_sampled(ops: ir.Operators, out: ir.Output,
                      fired: list[tuple[ir.FuzzySet, float]]) -> float | None:
    _, xs = _cells(out, ops.samples)
    agg = _aggregate(ops, out, fired, xs)
    num = total = 0.0
    for x, a in zip(xs, agg):
        num += x * a
        total += a
    return num / total if total != 0.0 else None


def _bisector(ops: ir.Operators, out: ir.Output,
              fired: list[tuple[ir.FuzzySet, float]]) -> float | None:
    dx, xs = _cells(out, ops.samples)
    agg = _aggregate(ops, out, fired, xs)
    cumulative, c = [], 0.0
    for a in agg:
        c += a
        cumulative.append(c)
    total = cumulative[-1]
    if total == 0.0:
        return None
    half = total / 2.0
    for k, ck in enumerate(cumulative):
        if ck >= half:
            prev = cumulative[k - 1] if k > 0 else 0.0
            return out.lo + dx * (k + (half - prev) / agg[k])
    raise AssertionError("unreachable: the last cumulative sum is the total")


def _mean_of_maxima(ops: ir.Operators, out: ir.Output,
                    fired: list[tuple[ir.FuzzySet, float]]) -> float | None:
    _, xs = _cells(out, ops.samples)
    agg = _aggregate(ops, out, fired, xs)
    top = agg[0]
    for a in agg[1:]:
        top = fmax(top, a)
    if top == 0.0:
        return None
    at_top = [x for x, a in zip(xs, agg) if a == top]
    return sum(at_top) / len(at_top)


def _weighted_average(ops: ir.Operators, out: ir.Output,
                      fired: list[tuple[ir.FuzzySet, float]]) -> float | None:
    num = den = 0.0
    for fs, w in fired:
        num += w * setmath.centroid(fs, out.lo, out.hi)
        den += w
    return num / den if den != 0.0 else None


Defuzzifier = Callable[[ir.Operators, ir.Output, list[tuple[ir.FuzzySet, float]]],
                       float | None]

#: (defuzzifier, method) -> implementation; ``None`` from one means "use the default".
DEFUZZIFIERS: dict[tuple[ir.Defuzz, ir.Method], Defuzzifier] = {
    (ir.Defuzz.CENTROID, ir.Method.EXACT): _centroid_exact,
    (ir.Defuzz.CENTROID, ir.Method.SAMPLED): _centroid_sampled,
    (ir.Defuzz.BISECTOR, ir.Method.SAMPLED): _bisector,
    (ir.Defuzz.MEAN_OF_MAXIMA, ir.Method.SAMPLED): _mean_of_maxima,
    (ir.Defuzz.WEIGHTED_AVERAGE, ir.Method.DIRECT): _weighted_average,
}


def defuzzifier(ops: ir.Operators) -> Defuzzifier:
    """The implementation of the controller's defuzzifier; fails loudly on a bad pairing."""
    try:
        return DEFUZZIFIERS[ops.defuzz, ops.method]
    except KeyError:
        raise NotImplementedError(f"reference: defuzzifier {ops.defuzz.value} with method "
                                  f"{ops.method.value} is not defined") from None


# ----------------------------------------------------------------------------- evaluation


@dataclass(frozen=True)
class Trace:
    """Everything one evaluation computed, for ``fbdsl explain`` and debugging."""

    inputs: dict[str, float]           # sanitized values, derived inputs included
    degrees: tuple[float, ...]         # firing degree of each rule, in ``ctl.rules`` order
    outputs: dict[str, float]          # defuzzified output values
    defaulted: dict[str, bool]         # True where the output's default applied
    commands: dict[str, float]
    results: dict[str, float]          # ``ctl.result_names`` -> value


def trace(ctl: ir.Controller, inputs: Mapping[str, float]) -> Trace:
    """Evaluate one row and keep every intermediate value."""
    if ctl.machine is not None:
        raise NotImplementedError(f"reference: '{ctl.name}' is a switching controller; "
                                  "evaluate it with fbdsl.semantics.machine")
    missing = [i.name for i in ctl.crisp_inputs if i.name not in inputs]
    if missing:
        raise KeyError(f"missing input(s) for controller '{ctl.name}': {', '.join(missing)}")
    values: dict[str, float] = {}
    for inp in ctl.inputs:
        raw = float(inputs[inp.name]) if inp.expr is None else eval_expr(inp.expr, values)
        values[inp.name] = sanitize(inp, raw)
    degrees = tuple(r.weight * degree(ctl, r.antecedent, values) for r in ctl.rules)
    defuzz = defuzzifier(ctl.operators)
    outputs: dict[str, float] = {}
    defaulted: dict[str, bool] = {}
    for out in ctl.outputs:
        fired = [(_set(out.sets, r.set), w) for r, w in zip(ctl.rules, degrees)
                 if r.output == out.name]
        value = defuzz(ctl.operators, out, fired) if fired else None
        defaulted[out.name] = value is None
        outputs[out.name] = out.default if value is None else value
    env = {**values, **outputs}
    commands = {c.name: clamp(eval_expr(c.expr, env), c.lo, c.hi) for c in ctl.commands}
    results = {n: commands[n] if ctl.commands else outputs[n] for n in ctl.result_names}
    return Trace(values, degrees, outputs, defaulted, commands, results)


def evaluate(ctl: ir.Controller, inputs: Mapping[str, float]) -> dict[str, float]:
    """The results (``ctl.result_names``) for one row of crisp inputs."""
    return trace(ctl, inputs).results


class ReferenceEvaluator:
    """The :class:`~fbdsl.evaluator.Evaluator` of the reference interpreter (row by row)."""

    backend = "ref"

    def __init__(self, ctl: ir.Controller):
        self.controller = ctl

    def evaluate(self, inputs: Mapping[str, npt.ArrayLike]) -> dict[str, np.ndarray]:
        batch = as_batch(self.controller, inputs)
        names = list(batch)
        n = len(next(iter(batch.values()))) if batch else 1
        results = {r: np.empty(n) for r in self.controller.result_names}
        for k in range(n):
            row = evaluate(self.controller, {name: float(batch[name][k]) for name in names})
            for r, v in row.items():
                results[r][k] = v
        return results
