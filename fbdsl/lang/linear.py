"""Linear forms: a lowered expression over inputs as ``k + sum(c_i * x_i)``.

A Takagi-Sugeno consequent is written as an expression, ``linear(2*food + service - 1)``;
lowering folds its constants and this module reads the coefficients off the result, or says
why the expression is not linear in the inputs.
"""

from __future__ import annotations

from fbdsl import ir
from fbdsl.diagnostics import Span


class NotLinear(Exception):
    """The expression is not an affine function of the variables; ``span`` says where."""

    def __init__(self, message: str, span: Span | None):
        super().__init__(message)
        self.span = span


Form = tuple[dict[str, float], float]


def linear_form(e: ir.Expr) -> Form:
    """``({variable: coefficient}, constant)`` of an affine expression (variables in order of
    first appearance); raises NotLinear on a product of variables, a division by one, or a
    function call with a variable argument."""
    if isinstance(e, ir.Num):
        return {}, e.value
    if isinstance(e, ir.Var):
        return {e.name: 1.0}, 0.0
    if isinstance(e, ir.Neg):
        coefs, k = linear_form(e.operand)
        return {v: -c for v, c in coefs.items()}, -k
    if isinstance(e, ir.BinOp):
        (lc, lk), (rc, rk) = linear_form(e.left), linear_form(e.right)
        if e.op in "+-":
            sign = 1.0 if e.op == "+" else -1.0
            coefs = dict(lc)
            for v, c in rc.items():
                coefs[v] = coefs.get(v, 0.0) + sign * c
            return coefs, lk + sign * rk
        if e.op == "*":
            if lc and rc:
                raise NotLinear("a product of two variables is not linear", e.span)
            scale, (coefs, k) = (rk, (lc, lk)) if not rc else (lk, (rc, rk))
            return {v: c * scale for v, c in coefs.items()}, k * scale
        if e.op == "/":
            if rc:
                raise NotLinear("a division by a variable is not linear", e.span)
            return {v: c / rk for v, c in lc.items()}, lk / rk
    if isinstance(e, ir.Call):
        raise NotLinear(f"'{e.func}' of a variable is not linear", e.span)
    raise NotLinear("not a linear expression", getattr(e, "span", None))
