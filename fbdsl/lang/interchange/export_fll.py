"""IR -> the FuzzyLite Language (``fbdsl export --to fll``).

Exported from the lowered IR, so set families are already one set per sensor and
Braitenberg connections already rules (the header says so).  What FLL cannot say is an
:class:`ExportError` naming the construct; what it says differently is translated with a
comment: an exact centroid becomes ``Centroid`` at a stated resolution, a weighted average
over fuzzy sets becomes Constant terms at the sets' centroids, and a NaN input (fbdsl's
``nan`` value, where the file has no ``nan skip``) fires no rule in fuzzylite.
"""

from __future__ import annotations

import math
import re

from fbdsl import ir
from fbdsl.semantics import setmath

DEFAULT_RESOLUTION = 1000


class ExportError(Exception):
    """The controller uses a construct the target format cannot express."""


T_NORMS = {"min": "Minimum", "product": "AlgebraicProduct",
           "bounded_difference": "BoundedDifference", "drastic": "DrasticProduct",
           "einstein": "EinsteinProduct", "hamacher": "HamacherProduct",
           "nilpotent": "NilpotentMinimum"}
S_NORMS = {"max": "Maximum", "probsum": "AlgebraicSum", "bounded_sum": "BoundedSum",
           "drastic": "DrasticSum", "einstein": "EinsteinSum", "hamacher": "HamacherSum",
           "nilpotent": "NilpotentMaximum", "normalized_sum": "NormalizedSum",
           "sum": "UnboundedSum"}
DEFUZZ = {ir.Defuzz.CENTROID: "Centroid", ir.Defuzz.BISECTOR_NEAREST: "Bisector",
          ir.Defuzz.MEAN_OF_MAXIMA: "MeanOfMaximum",
          ir.Defuzz.SMALLEST_OF_MAXIMA: "SmallestOfMaximum",
          ir.Defuzz.LARGEST_OF_MAXIMA: "LargestOfMaximum",
          ir.Defuzz.WEIGHTED_AVERAGE: "WeightedAverage", ir.Defuzz.WEIGHTED_SUM: "WeightedSum"}
SHAPES = {ir.Shape.TRIANGLE: "Triangle", ir.Shape.TRAPEZOID: "Trapezoid",
          ir.Shape.RECTANGLE: "Rectangle", ir.Shape.GAUSSIAN: "Gaussian",
          ir.Shape.BELL: "Bell", ir.Shape.COSINE: "Cosine", ir.Shape.CONCAVE: "Concave",
          ir.Shape.PI_SHAPE: "PiShape", ir.Shape.SIGMOID: "Sigmoid",
          ir.Shape.SIGMOID_DIFFERENCE: "SigmoidDifference",
          ir.Shape.SIGMOID_PRODUCT: "SigmoidProduct", ir.Shape.SPIKE: "Spike",
          ir.Shape.S_SHAPE: "SShape", ir.Shape.Z_SHAPE: "ZShape", ir.Shape.ARC: "Arc",
          ir.Shape.SEMI_ELLIPSE: "SemiEllipse", ir.Shape.GAUSSIAN_PRODUCT: "GaussianProduct",
          ir.Shape.CONSTANT: "Constant"}


def num(v: float) -> str:
    """Exactly the float, in FLL's (and FIS's) spelling: nan, inf, -inf."""
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return str(int(v)) if v == int(v) and abs(v) < 1e15 else repr(float(v))


def comment(text: str) -> str:
    """Text safe inside a one-line '#' comment."""
    return re.sub(r"[\x00-\x1f\x7f#]", " ", text)


def check_exportable(ctl: ir.Controller, fmt: str) -> None:
    """The errors every format shares: switching, derived inputs, commands."""
    if ctl.machine is not None:
        raise ExportError(f"'{ctl.name}' is a switching controller (modes): {fmt} has no "
                          "mode machines")
    for inp in ctl.inputs:
        if inp.expr is not None:
            raise ExportError(f"derived input '{inp.name}' (an expression of other inputs) "
                              f"cannot be expressed in {fmt}")
    if ctl.commands:
        raise ExportError(f"command(s) {', '.join(c.name for c in ctl.commands)} (crisp "
                          f"results computed from the outputs) cannot be expressed in {fmt}")


def _term(fs: ir.FuzzySet, out: ir.Output | None, ctl: ir.Controller,
          weighted: bool) -> tuple[str, str]:
    """``(FLL term, comment)``."""
    p, shape = fs.params, fs.shape
    if weighted and out is not None and shape not in (ir.Shape.CONSTANT, ir.Shape.LINEAR):
        value = setmath.centroid(fs, out.lo, out.hi)
        return (f"Constant {num(value)}",
                f"{shape.value}{tuple(p)}: its centroid, as fbdsl's weighted average reads it")
    if shape is ir.Shape.LINEAR:
        coefs = dict(zip(fs.vars, p))
        names = [i.name for i in ctl.crisp_inputs]
        return "Linear " + " ".join(num(coefs.get(n, 0.0)) for n in names) + f" {num(p[-1])}", ""
    if shape is ir.Shape.LEFT_SHOULDER:
        a, b = p
        return (f"Ramp {num(b)} {num(a)}", "") if a < b else \
            (f"Discrete {num(a)} 1 {num(a)} 0", "left_shoulder with a vertical edge")
    if shape is ir.Shape.RIGHT_SHOULDER:
        a, b = p
        return (f"Ramp {num(a)} {num(b)}", "") if a < b else \
            (f"Discrete {num(a)} 0 {num(a)} 1", "right_shoulder with a vertical edge")
    if shape is ir.Shape.POINTS:
        return "Discrete " + " ".join(num(v) for v in p), ""
    if shape is ir.Shape.SINGLETON:
        raise ExportError(f"singleton set '{fs.name}' outside a weighted defuzzifier has no "
                          "FLL term")
    if shape not in SHAPES:
        raise ExportError(f"shape {shape.value} of '{fs.name}' has no FLL term")
    return SHAPES[shape] + " " + " ".join(num(v) for v in p), ""


def _antecedent(a: ir.Antecedent) -> str:
    if isinstance(a, ir.Is):     # `x is [hedges] any`: Any is the last hedge, no set
        return " ".join(w for w in [a.var, "is", *(h.value for h in a.hedges), a.set] if w)
    if isinstance(a, ir.Not):
        inner = a.operand
        if isinstance(inner, ir.Is):
            return " ".join(w for w in [inner.var, "is", "not",
                                        *(h.value for h in inner.hedges), inner.set] if w)
        raise ExportError("'not (...)' over a compound condition has no FLL form (fuzzylite "
                          "negates single propositions only)")
    word = " and " if isinstance(a, ir.And) else " or "
    parts = [_antecedent(o) if isinstance(o, ir.Is | ir.Not) else f"({_antecedent(o)})"
             for o in a.operands]
    return word.join(parts)


def export(ctl: ir.Controller, resolution: int = DEFAULT_RESOLUTION) -> str:
    """The FLL text of a controller; ExportError for what FLL cannot express."""
    check_exportable(ctl, "FLL")
    ops = ctl.operators
    notes: list[str] = []
    if ops.inclusive:
        raise ExportError("'sampled N inclusive' (samples at both ends) has no fuzzylite "
                          "defuzzifier (fuzzylite samples cell midpoints)")
    if ops.defuzz is ir.Defuzz.BISECTOR:
        raise ExportError("fbdsl's bisector interpolates inside a cell; fuzzylite's Bisector "
                          "is 'defuzzify bisector_nearest': use that to export")
    weighted = ops.defuzz in ir.WEIGHTED
    if ops.method is ir.Method.EXACT:
        res = resolution
        notes.append(f"fbdsl's exact centroid is fuzzylite's Centroid sampled at {res} "
                     "cell midpoints here (within about 1e-6 of the range).")
    else:
        res = ops.samples
    if any(not i.nan_skip for i in ctl.crisp_inputs):
        notes.append("NaN inputs differ: fbdsl replaces them by the input's nan value, "
                     "fuzzylite fires no rule testing them.")
    if ctl.sensors:
        notes.append("Set families and Braitenberg connections are expanded: one term per "
                     "sensor, one rule per connection and sensor.")
    lines = [(f"# Exported by `fbdsl export` from {comment(ctl.span.file.split('/')[-1])} "
             f"(controller '{comment(ctl.name)}')."), *(f"# {comment(n)}" for n in notes),
             f"Engine: {ctl.name}"]
    for inp in ctl.inputs:
        lines += [f"InputVariable: {inp.name}", "  enabled: true",
                  f"  range: {num(inp.lo)} {num(inp.hi)}",
                  f"  lock-range: {'true' if inp.clamp else 'false'}"]
        for fs in inp.sets:
            term, note = _term(fs, None, ctl, False)
            term += "" if fs.height == 1.0 else f" {num(fs.height)}"
            lines.append(f"  term: {fs.name} {term}" + (f"  # {comment(note)}" if note else ""))
    for out in ctl.outputs:
        defuzz = DEFUZZ.get(ops.defuzz)
        if defuzz is None:   # pragma: no cover - every other member is handled above
            raise ExportError(f"defuzzifier {ops.defuzz.value} has no FLL form")
        agg = "none" if weighted else S_NORMS[ops.aggregation.value]
        lines += [f"OutputVariable: {out.name}", "  enabled: true",
                  f"  range: {num(out.lo)} {num(out.hi)}",
                  f"  lock-range: {'true' if out.clamp else 'false'}",
                  f"  aggregation: {agg}",
                  f"  defuzzifier: {defuzz}" + ("" if weighted else f" {res}"),
                  f"  default: {num(out.default)}", "  lock-previous: false"]
        for fs in out.sets:
            term, note = _term(fs, out, ctl, weighted)
            if fs.height != 1.0 and not weighted:
                term += f" {num(fs.height)}"
            lines.append(f"  term: {fs.name} {term}" + (f"  # {comment(note)}" if note else ""))
    act = ops.activation
    activation = {
        ir.Activation.GENERAL: "General", ir.Activation.PROPORTIONAL: "Proportional",
        ir.Activation.HIGHEST: f"Highest {act.rules}", ir.Activation.LOWEST: f"Lowest {act.rules}",
        ir.Activation.FIRST: f"First {act.rules} {num(act.threshold)}",
        ir.Activation.LAST: f"Last {act.rules} {num(act.threshold)}",
        ir.Activation.THRESHOLD: f"Threshold {act.compare} {num(act.threshold)}",
    }[act.kind]
    lines += ["RuleBlock: rules", "  enabled: true",
              f"  conjunction: {T_NORMS[ops.and_op.value]}",
              f"  disjunction: {S_NORMS[ops.or_op.value]}",
              f"  implication: {'none' if weighted else T_NORMS[ops.implication.value]}",
              f"  activation: {activation}"]
    for rule in ctl.rules:
        weight = "" if rule.weight == 1.0 else f" with {num(rule.weight)}"
        lines.append(f"  rule: if {_antecedent(rule.antecedent)} then {rule.output} is "
                     f"{rule.set}{weight}")
    return "\n".join(lines) + "\n"
