"""``fbdsl explain``: what lowering decided, and (for given inputs) what each rule did."""

from __future__ import annotations

from collections.abc import Mapping

from fbdsl import ir


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _ante(a: ir.Antecedent) -> str:
    if isinstance(a, ir.Is):
        hedges = "".join(h.value + " " for h in a.hedges)
        return f"{a.var} is {hedges}{a.set}"
    if isinstance(a, ir.Not):
        return f"not ({_ante(a.operand)})"
    word = " and " if isinstance(a, ir.And) else " or "
    return "(" + word.join(_ante(o) for o in a.operands) + ")"


def _set(fs: ir.FuzzySet) -> str:
    if fs.shape is ir.Shape.POINTS:
        pts = zip(fs.params[0::2], fs.params[1::2])
        args = ", ".join(f"({_fmt(x)}, {_fmt(y)})" for x, y in pts)
    else:
        args = ", ".join(_fmt(p) for p in fs.params)
    origin = f"   [from {fs.family}]" if fs.family else ""
    return f"{fs.name} = {fs.shape.value}({args}){origin}"


def describe(ctl: ir.Controller) -> list[str]:
    """The static part: operators, sensors with a_alpha/b_alpha, variables, expanded rules."""
    ops = ctl.operators
    method = ops.method.value + (f", {ops.samples} samples" if ops.method is
                                 ir.Method.SAMPLED else "")
    lines = [f"controller {ctl.name}",
             f"  conjunction {ops.and_op.value}, disjunction {ops.or_op.value}, implication "
             f"{ops.implication.value}, aggregation {ops.aggregation.value}, defuzzify "
             f"{ops.defuzz.value} ({method})", ""]
    if ctl.sensors:
        lines.append("sensors (side, area, alpha, theta, position; NEAR-like sets a_alpha, b_alpha)")
        for inp in ctl.crisp_inputs:
            s = inp.sensor
            if s is None:
                continue
            pos = f"({_fmt(s.x)}, {_fmt(s.y)})" if s.x is not None else "-"
            sets = "; ".join(_set(fs) for fs in inp.sets)
            lines.append(f"  {s.name:<6} {s.side.value:<5} {s.area.value:<3} alpha={_fmt(s.angle):<6}"
                         f" theta={_fmt(s.theta):<7} at {pos:<14} {sets}")
        lines.append("")
    lines.append("inputs")
    for inp in ctl.inputs:
        if inp.sensor is not None:
            continue
        how = "" if inp.expr is None else "  (derived)"
        side = f" side {inp.side.value}" if inp.side else ""
        lines.append(f"  {inp.name}{side} in [{_fmt(inp.lo)}, {_fmt(inp.hi)}] nan "
                     f"{_fmt(inp.nan_value)}{how}")
        lines += [f"      {_set(fs)}" for fs in inp.sets]
    lines.append("outputs")
    for out in ctl.outputs:
        side = f" side {out.side.value}" if out.side else ""
        lines.append(f"  {out.name}{side} in [{_fmt(out.lo)}, {_fmt(out.hi)}] default "
                     f"{_fmt(out.default)}")
        lines += [f"      {_set(fs)}" for fs in out.sets]
    lines.append(f"rules ({len(ctl.rules)} after expanding connections)")
    for k, r in enumerate(ctl.rules):
        w = "" if r.weight == 1.0 else f" with {_fmt(r.weight)}"
        lines.append(f"  #{k:<3} if {_ante(r.antecedent)} then {r.output} is {r.set}{w}"
                     f"    [{r.origin}]")
    return lines


def explain(ctl: ir.Controller, inputs: Mapping[str, float] | None = None) -> str:
    """The text ``fbdsl explain`` prints; with ``inputs``, also a trace of one evaluation.

    Inputs not given are taken as their NaN value (e.g. a sensor seeing nothing)."""
    lines = describe(ctl)
    if inputs is not None:
        from fbdsl.reference import trace

        values = {i.name: inputs.get(i.name, float("nan")) for i in ctl.crisp_inputs}
        t = trace(ctl, values)
        lines += ["", "evaluation", "  inputs (sanitized): " + ", ".join(
            f"{k}={_fmt(v)}" for k, v in t.inputs.items())]
        for k, (r, deg) in enumerate(zip(ctl.rules, t.degrees)):
            if deg > 0:
                lines.append(f"  #{k:<3} fires {_fmt(deg):<10} {r.output} is {r.set}")
        fired = sum(1 for d in t.degrees if d > 0)
        lines.append(f"  ({fired} of {len(ctl.rules)} rules fire)")
        for name, value in t.outputs.items():
            note = "  (no rule fired: default)" if t.defaulted.get(name) else ""
            lines.append(f"  {name} = {_fmt(value)}{note}")
        for name, value in t.commands.items():
            lines.append(f"  {name} = {_fmt(value)}")
    return "\n".join(lines)
