"""Checks over the lowered IR: what needs the whole controller to be known.

Errors: outputs no rule concludes about.  Warnings (never fail a compile): sets no rule
uses, rules that can never fire.
"""

from __future__ import annotations

from fbdsl import ir
from fbdsl.diagnostics import Diagnostics


def _support(fs: ir.FuzzySet) -> tuple[float, float] | None:
    """Where the set is non-zero (closed interval), for sets with bounded support."""
    p = fs.params
    if fs.shape in (ir.Shape.TRIANGLE, ir.Shape.TRAPEZOID, ir.Shape.RECTANGLE):
        return p[0], p[-1]
    if fs.shape is ir.Shape.SINGLETON:
        return p[0], p[0]
    return None


def _conjoined(a: ir.Antecedent) -> list[ir.Is]:
    """The plain (un-negated) tests that must all hold for an ``and`` antecedent."""
    if isinstance(a, ir.Is):
        return [] if a.any else [a]     # ``x is any`` requires nothing
    if isinstance(a, ir.And):
        return [t for op in a.operands for t in _conjoined(op)]
    return []


def check(ctl: ir.Controller, diags: Diagnostics) -> None:
    used: set[tuple[str, str]] = set()
    concluded = {r.output for r in ctl.rules}
    variables: tuple[ir.Input | ir.Output, ...] = (*ctl.inputs, *ctl.outputs)
    sets = {(v.name, s.name): s for v in variables for s in v.sets}
    for rule in ctl.rules:
        used.add((rule.output, rule.set))
        tests = ir.antecedent_leaves(rule.antecedent)
        used.update((t.var, t.set) for t in tests)
        if rule.weight == 0.0:
            diags.warning("rule has weight 0 and can never fire", rule.span)
            continue
        by_var: dict[str, list[tuple[float, float]]] = {}
        inputs = {i.name for i in ctl.inputs}
        for t in _conjoined(rule.antecedent):
            if t.var not in inputs:     # a chained test reads an activation, not a value
                continue
            sup = _support(sets[(t.var, t.set)])
            if sup is not None:
                by_var.setdefault(t.var, []).append(sup)
        for var, sups in by_var.items():
            if max(lo for lo, _ in sups) > min(hi for _, hi in sups):
                diags.warning(f"rule can never fire: the sets it requires of '{var}' do not "
                              "overlap", rule.span)
    for out in ctl.outputs:
        if out.name not in concluded:
            diags.error(f"no rule concludes about output '{out.name}'", out.span)
    for variable in variables:
        for s in variable.sets:
            if (variable.name, s.name) not in used:
                diags.warning(f"set '{s.name}' of '{variable.name}' is not used by any rule",
                              s.span)
