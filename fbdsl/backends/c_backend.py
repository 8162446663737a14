"""IR -> freestanding C99 source: ``<name>.h`` (the documented API) and ``<name>.c``.

The generated code needs no heap, no stdio and no mutable globals; it includes only
``<stddef.h>`` (for ``size_t``) and ``<math.h>`` when a function truly needs it at run time
(gaussian ``exp``, the ``somewhat`` hedge's ``sqrt``, ``sqrt``/``exp``/``cos``/``sin`` in a
derived input or command).  Every set constant (areas, moments, clipped-integral pieces,
centroids) comes from :mod:`fbdsl.setmath` and is folded here; the run-time arithmetic
mirrors :mod:`fbdsl.reference` operation for operation (same order, same association) and
the generated file turns FMA contraction off itself, so the double build reproduces the
reference bit for bit (tested: Koala, every feature, random rule files).

Everything that reaches the C text from a ``.rules`` file goes through this module:
numbers through :func:`c_literal` (exact: short decimals or hexadecimal floats), names
through :func:`mangle` (struct members and enum constants only; locals and helpers are
numbered, so no user name can collide with them), and any source text put in comments
through :func:`comment_text`.  Templates (``templates/*.j2``) only lay out the file.

Stateful controllers (the switching issue) will get a ``<name>_state`` struct, a
``<name>_init(<name>_state *)`` and a state pointer as the first argument of ``_step`` and
``_step_batch``; a stateless controller (every one today) has neither, so none is emitted.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import TypeVar

import jinja2
import numpy as np

from fbdsl import ir, setmath
from fbdsl.fsutil import write_atomic

BACKEND = "c"
REAL_TYPES = ("double", "float")

# ----------------------------------------------------------------------------- names

#: C99/C11 keywords, C++ keywords (the header is usable from C++) and identifiers that
#: <stddef.h>, <stdint.h> and <math.h> define as typedefs or object-like macros: none of
#: them may be a struct member or part of an enum constant.
_RESERVED_WORDS = """
auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef
union unsigned void volatile while _Bool _Complex _Imaginary _Alignas _Alignof _Atomic
_Generic _Noreturn _Static_assert _Thread_local
alignas alignof and and_eq asm bitand bitor bool catch char16_t char32_t char8_t class
compl concept consteval constexpr constinit const_cast co_await co_return co_yield decltype
delete dynamic_cast explicit export false friend mutable namespace new noexcept not not_eq
nullptr operator or or_eq private protected public reinterpret_cast requires static_assert
static_cast template this thread_local throw true try typeid typename using virtual
wchar_t xor xor_eq
NULL offsetof size_t ptrdiff_t max_align_t wint_t errno math_errhandling
HUGE_VAL HUGE_VALF HUGE_VALL INFINITY NAN DECIMAL_DIG EDOM ERANGE EILSEQ
float_t double_t fpclassify isfinite isinf isnan isnormal signbit
"""
RESERVED = frozenset(_RESERVED_WORDS.split())

#: Name patterns reserved by the C standard or taken by the headers / this generator:
#: leading underscore, double underscore, ``*_t`` typedefs, <stdint.h> / <math.h> macro
#: families and the ``FBDSL_`` prefix of the header guard and the driver's macros.
RESERVED_PATTERN = re.compile(
    r"^_|__|_t$|^(U?INT|SIZE_|PTRDIFF_|WCHAR_|WINT_|SIG_ATOMIC_|FP_|MATH_ERR|M_|FBDSL_)"
)

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _sanitize_ident(name: str) -> str:
    """``name`` reduced to C identifier characters (others spelled as ``_xHH_``)."""
    out = "".join(ch if ch.isascii() and (ch.isalnum() or ch == "_") else f"_x{ord(ch):X}_"
                  for ch in name)
    if not out or out[0].isdigit():
        out = "n" + out
    return out


def is_safe_ident(name: str) -> bool:
    """True when ``name`` can be used verbatim as a C identifier in generated code."""
    return bool(_IDENT.match(name)) and name not in RESERVED and not RESERVED_PATTERN.search(name)


def mangle(names: Sequence[str]) -> dict[str, str]:
    """Map each name to a distinct, safe C identifier, deterministically.

    Safe names keep their spelling.  Others become a safe spelling (``int`` -> ``v_int_``,
    ``_Bool`` -> ``v_Bool``, ``a__b`` -> ``a_0_b``) and, if that is taken, get ``2``,
    ``3``, ... (``_2`` after a letter) in the order given.  Safe names are placed first so a mangled name never
    displaces a name the user wrote verbatim.
    """
    taken: set[str] = {n for n in names if is_safe_ident(n)}
    result: dict[str, str] = {n: n for n in names if n in taken}
    for name in names:
        if name in result:
            continue
        base = _sanitize_ident(name)
        base = base.replace("__", "_0_").replace("__", "_0_")
        if base.startswith("_"):
            base = "v" + base
        if base.endswith("_t") or base in RESERVED or RESERVED_PATTERN.search(base):
            base = "v_" + base + "_"
        base = base.replace("__", "_0_")
        if not is_safe_ident(base):
            raise AssertionError(f"{BACKEND} backend: cannot mangle {name!r} (got {base!r})")
        candidate, k = base, 1
        while candidate in taken:
            k += 1
            candidate = f"{base}{k}" if base.endswith("_") else f"{base}_{k}"
        taken.add(candidate)
        result[name] = candidate
    return result


_COMMENT_OK = re.compile(r"[^A-Za-z0-9 _.,:;()\[\]{}+\-*/=<>!#%&|^~'\"@$`]")


def comment_text(text: str) -> str:
    """``text`` made safe inside a ``/* ... */`` comment.

    Only printable ASCII survives (no backslash: no line splices; no ``?``: no trigraphs;
    no newline), and ``*``/``/`` pairs are split so no comment can end or nest early.
    """
    s = _COMMENT_OK.sub("_", text)
    s = re.sub(r"\*(?=/)", "* ", s)
    s = re.sub(r"/(?=\*)", "/ ", s)
    return s


def c_string(text: str) -> str:
    """A C string literal for ``text``: letters, digits and ``_`` verbatim, all else octal."""
    body = "".join(ch if ch.isascii() and (ch.isalnum() or ch == "_") else
                   "".join(f"\\{b:03o}" for b in ch.encode("utf-8")) for ch in text)
    return f'"{body}"'


# ----------------------------------------------------------------------------- literals


def _round_real(value: float, real: str) -> float:
    if real == "float":
        with np.errstate(over="ignore"):
            return float(np.float32(value))
    return float(value)


def c_literal(value: float, real: str = "double") -> str:
    """An exact C literal for ``value`` in the real type (float: rounded to nearest).

    Values whose shortest decimal form is exact (``60.0``, ``-112.5``) are written in
    decimal; others as hexadecimal floats, which C99 converts exactly (a decimal constant
    may legally be off by one ulp).  Negative values are parenthesized; infinities and
    NaN are constant expressions (no <math.h>).
    """
    v = _round_real(value, real)
    suffix = "f" if real == "float" else ""
    if math.isnan(v):
        return f"(0.0{suffix} / 0.0{suffix})"
    if math.isinf(v):
        return f"({'-' if v < 0 else ''}1.0{suffix} / 0.0{suffix})"
    text = repr(v)
    if Decimal(text) != Decimal(v) or (real == "float" and len(text.lstrip("-")) > 12):
        text = v.hex()
        mant, exp = text.split("p")
        if "." in mant:
            mant = mant.rstrip("0").rstrip(".")
        text = f"{mant}p{exp}"
    if "." not in text and "e" not in text and "p" not in text:
        text += ".0"
    text += suffix
    return f"({text})" if text.startswith("-") else text


# ----------------------------------------------------------------------------- tables

#: Run-time helper functions (templates/helpers.c.j2, one macro each, emitted in this
#: order and only when used) and the helpers each one calls.
HELPERS: dict[str, tuple[str, ...]] = {
    "fb_sanitize": (),
    "fb_min": (),
    "fb_max": (),
    "fb_clamp": (),
    "fb_abs": (),
    "fb_probsum": (),
    "fb_bounded_sum": (),
    "fb_triangle": (),
    "fb_trapezoid": (),
    "fb_left_shoulder": (),
    "fb_right_shoulder": (),
    "fb_rectangle": (),
    "fb_singleton": (),
    "fb_gaussian": (),
    "fb_points": (),
    "fb_trapezoid_integrals": (),
    "fb_clipped": ("fb_trapezoid_integrals",),
}

#: Membership shapes -> helper (its parameters follow ``x`` in FuzzySet.params order).
SHAPE_C: dict[ir.Shape, str] = {
    ir.Shape.TRIANGLE: "fb_triangle",
    ir.Shape.TRAPEZOID: "fb_trapezoid",
    ir.Shape.LEFT_SHOULDER: "fb_left_shoulder",
    ir.Shape.RIGHT_SHOULDER: "fb_right_shoulder",
    ir.Shape.RECTANGLE: "fb_rectangle",
    ir.Shape.GAUSSIAN: "fb_gaussian",
    ir.Shape.SINGLETON: "fb_singleton",
    ir.Shape.POINTS: "fb_points",
}

#: Binary C operators (the reference's IEEE division is C's ``/``).
BINOP_C: dict[str, str] = {"+": "+", "-": "-", "*": "*", "/": "/"}

#: Expression functions -> (C format over rendered arguments, helper or None, needs <math.h>).
#: ``{deg}`` is pi/180 as the reference's ``math.radians`` multiplies by it.
FUNCTION_C: dict[str, tuple[str, str | None, bool]] = {
    "min": ("fb_min({0}, {1})", "fb_min", False),
    "max": ("fb_max({0}, {1})", "fb_max", False),
    "clamp": ("fb_clamp({0}, {1}, {2})", "fb_clamp", False),
    "abs": ("fb_abs({0})", "fb_abs", False),
    "sqrt": ("{sqrt}({0})", None, True),
    "exp": ("{exp}({0})", None, True),
    "cos": ("{cos}({0} * {deg})", None, True),
    "sin": ("{sin}({0} * {deg})", None, True),
}

#: Hedges -> (C format over the inner degree, needs <math.h>).
HEDGE_C: dict[ir.Hedge, tuple[str, bool]] = {
    ir.Hedge.VERY: ("({0} * {0})", False),
    ir.Hedge.SOMEWHAT: ("{sqrt}({0})", True),
}

#: Fold operators -> (C format over accumulated and next operand, helper or None).
AND_C: dict[ir.AndOp, tuple[str, str | None]] = {
    ir.AndOp.MIN: ("fb_min({0}, {1})", "fb_min"),
    ir.AndOp.PRODUCT: ("({0} * {1})", None),
}
OR_C: dict[ir.OrOp, tuple[str, str | None]] = {
    ir.OrOp.MAX: ("fb_max({0}, {1})", "fb_max"),
    ir.OrOp.PROBSUM: ("fb_probsum({0}, {1})", "fb_probsum"),
}
IMPLICATION_C: dict[ir.Implication, tuple[str, str | None]] = {
    ir.Implication.MIN: ("fb_min({0}, {1})", "fb_min"),
    ir.Implication.PRODUCT: ("{0} * {1}", None),
}
AGGREGATION_C: dict[ir.Aggregation, tuple[str, str | None]] = {
    ir.Aggregation.SUM: ("{0} + {1}", None),
    ir.Aggregation.MAX: ("fb_max({0}, {1})", "fb_max"),
    ir.Aggregation.BOUNDED_SUM: ("fb_bounded_sum({0}, {1})", "fb_bounded_sum"),
    ir.Aggregation.PROBSUM: ("fb_probsum({0}, {1})", "fb_probsum"),
}

#: <math.h> function names per real type.
MATH_C: dict[str, dict[str, str]] = {
    "double": {"sqrt": "sqrt", "exp": "exp", "cos": "cos", "sin": "sin"},
    "float": {"sqrt": "sqrtf", "exp": "expf", "cos": "cosf", "sin": "sinf"},
}


def unsupported(what: object) -> NotImplementedError:
    """The loud failure for an IR node or enum member this backend has no rendering for."""
    return NotImplementedError(f"{BACKEND} backend: unsupported {what!r}")


K = TypeVar("K")
V = TypeVar("V")


def _lookup(table: Mapping[K, V], key: K, what: str) -> V:
    try:
        return table[key]
    except KeyError:
        raise unsupported(f"{what} {key}") from None


# ----------------------------------------------------------------------------- generator


@dataclass
class _Field:
    member: str
    doc: str


@dataclass
class _Code:
    """What the template lays out; everything here is already C text."""

    prefix: str
    guard: str
    real: str
    banner: str
    source_name: str
    header_name: str
    inputs: list[_Field]           # struct members (a placeholder when there are none)
    index_inputs: list[_Field]     # the real inputs, in index order
    outputs: list[_Field]
    input_names: list[str]
    output_names: list[str]
    needs_math: bool
    helpers: list[str]
    tables: list[str]
    body: list[str]
    batch_in: list[str]
    batch_out: list[str]
    real_note: list[str] = field(default_factory=list)


class _Gen:
    """Renders one controller's step function; collects helpers, tables and includes."""

    def __init__(self, ctl: ir.Controller, real: str):
        if real not in REAL_TYPES:
            raise ValueError(f"real must be one of {', '.join(REAL_TYPES)}, got {real!r}")
        self.ctl = ctl
        self.real = real
        self.helpers: set[str] = set()
        self.needs_math = False
        self.tables: dict[str, str] = {}   # static const table name -> definition
        self.var: dict[str, str] = {}          # IR variable name -> C local
        self.lines: list[str] = []

    # -------------------------------------------------------------- small renderings
    def lit(self, value: float) -> str:
        return c_literal(value, self.real)

    def use(self, helper: str | None) -> None:
        if helper is None or helper in self.helpers:
            return
        self.helpers.add(helper)
        for dep in HELPERS[helper]:
            self.use(dep)

    def math(self) -> dict[str, str]:
        self.needs_math = True
        return {**MATH_C[self.real], "deg": self.lit(math.pi / 180.0)}

    def emit(self, line: str = "", depth: int = 1) -> None:
        self.lines.append(("    " * depth + line) if line else "")

    # -------------------------------------------------------------- expressions
    def expr(self, e: ir.Expr) -> str:
        if isinstance(e, ir.Num):
            return self.lit(e.value)
        if isinstance(e, ir.Var):
            if e.name not in self.var:
                raise unsupported(f"reference to {e.name!r} before it is computed")
            return self.var[e.name]
        if isinstance(e, ir.Neg):
            return f"(-{self.expr(e.operand)})"
        if isinstance(e, ir.BinOp):
            op = _lookup(BINOP_C, e.op, "binary operator")
            return f"({self.expr(e.left)} {op} {self.expr(e.right)})"
        if isinstance(e, ir.Call):
            fmt, helper, needs = _lookup(FUNCTION_C, e.func, "function")
            self.use(helper)
            extra = self.math() if needs else {}
            return fmt.format(*(self.expr(a) for a in e.args), **extra)
        raise unsupported(e)

    # -------------------------------------------------------------- memberships
    def membership(self, fs: ir.FuzzySet, x: str, table_id: str) -> str:
        helper = _lookup(SHAPE_C, fs.shape, "shape")
        self.use(helper)
        if fs.shape is ir.Shape.GAUSSIAN:
            self.math()
        if fs.shape is ir.Shape.POINTS:
            knots = [(fs.params[i], fs.params[i + 1]) for i in range(0, len(fs.params), 2)]
            name = f"fb_knots_{table_id}"
            rows = ", ".join(f"{{{self.lit(a)}, {self.lit(b)}}}" for a, b in knots)
            self.tables.setdefault(
                name, f"static const {self.real} {name}[{len(knots)}][2] = {{{rows}}};")
            return f"{helper}({x}, {name}, {len(knots)})"
        return f"{helper}({x}, {', '.join(self.lit(p) for p in fs.params)})"

    # -------------------------------------------------------------- antecedents
    def antecedent(self, a: ir.Antecedent, mu: dict[tuple[str, str], str]) -> str:
        if isinstance(a, ir.Is):
            value = mu[a.var, a.set]
            for hedge in reversed(a.hedges):
                fmt, needs = _lookup(HEDGE_C, hedge, "hedge")
                value = fmt.format(value, **(self.math() if needs else {}))
            return value
        if isinstance(a, ir.Not):
            return f"({self.lit(1.0)} - {self.antecedent(a.operand, mu)})"
        if isinstance(a, ir.And | ir.Or):
            ops = self.ctl.operators
            fmt, helper = (_lookup(AND_C, ops.and_op, "and operator") if isinstance(a, ir.And)
                           else _lookup(OR_C, ops.or_op, "or operator"))
            self.use(helper)
            acc = self.antecedent(a.operands[0], mu)
            for operand in a.operands[1:]:
                acc = fmt.format(acc, self.antecedent(operand, mu))
            return acc
        raise unsupported(a)

    # -------------------------------------------------------------- the step body
    def body(self, members_in: dict[str, str], members_out: dict[str, str]) -> list[str]:
        ctl = self.ctl
        used = _used_variables(ctl)
        if not any(i.name in used for i in ctl.crisp_inputs):
            self.emit("(void)in;")
        self.emit("/* Inputs, sanitized: NaN -> nan value, then clamped to the universe. */")
        self.use("fb_sanitize")
        for k, inp in enumerate(ctl.inputs):
            if inp.name not in used:
                continue
            local = f"x{k}"
            raw = (f"in->{members_in[inp.name]}" if inp.expr is None else self.expr(inp.expr))
            doc = inp.name if inp.expr is None else f"{inp.name} = {_expr_text(inp.expr)}"
            self.emit(f"const {self.real} {local} = fb_sanitize({raw}, "
                      f"{self.lit(inp.nan_value)}, {self.lit(inp.lo)}, {self.lit(inp.hi)});"
                      f"  /* {comment_text(doc)} */")
            self.var[inp.name] = local
        mu = self._memberships()
        firing = self._firing(mu)
        for j, out in enumerate(ctl.outputs):
            self._output(j, out, firing)
            self.var[out.name] = f"o{j}"
        self.emit()
        if ctl.commands:
            self.use("fb_clamp")
            self.emit("/* Commands: clamp(expr, lo, hi). */")
            for c in ctl.commands:
                self.emit(f"out->{members_out[c.name]} = fb_clamp({self.expr(c.expr)}, "
                          f"{self.lit(c.lo)}, {self.lit(c.hi)});")
        else:
            for j, out in enumerate(ctl.outputs):
                self.emit(f"out->{members_out[out.name]} = o{j};")
        return self.lines

    def _memberships(self) -> dict[tuple[str, str], str]:
        ctl = self.ctl
        wanted = {(a.var, a.set) for r in ctl.rules for a in _leaves(r.antecedent)}
        mu: dict[tuple[str, str], str] = {}
        if wanted:
            self.emit()
            self.emit("/* Memberships of the input sets the rules use. */")
        for k, inp in enumerate(ctl.inputs):
            for s, fs in enumerate(inp.sets):
                if (inp.name, fs.name) not in wanted:
                    continue
                local = f"m{k}_{s}"
                call = self.membership(fs, self.var[inp.name], f"x{k}_{s}")
                self.emit(f"const {self.real} {local} = {call};"
                          f"  /* {comment_text(_set_text(inp.name, fs))} */")
                mu[inp.name, fs.name] = local
        return mu

    def _firing(self, mu: dict[tuple[str, str], str]) -> list[str]:
        if self.ctl.rules:
            self.emit()
            self.emit("/* Firing degree of each rule: weight * antecedent degree. */")
        names = []
        for r, rule in enumerate(self.ctl.rules):
            degree = self.antecedent(rule.antecedent, mu)
            value = degree if rule.weight == 1.0 else f"{self.lit(rule.weight)} * {degree}"
            self.emit(f"const {self.real} f{r} = {value};"
                      f"  /* {comment_text(_rule_text(rule))} */")
            names.append(f"f{r}")
        return names

    # -------------------------------------------------------------- defuzzification
    def _output(self, j: int, out: ir.Output, firing: list[str]) -> None:
        ops = self.ctl.operators
        fired = [(f, _set_of(out, rule.set)) for f, rule in zip(firing, self.ctl.rules)
                 if rule.output == out.name]
        self.emit()
        self.emit(f"/* Output {comment_text(out.name)} over [{comment_text(repr(out.lo))}, "
                  f"{comment_text(repr(out.hi))}]: {ops.defuzz.value} ({ops.method.value}). */")
        if not fired:
            self.emit(f"const {self.real} o{j} = {self.lit(out.default)};  /* no rules */")
            return
        render = _lookup(DEFUZZ_C, (ops.defuzz, ops.method), "defuzzifier/method")
        self.emit(f"{self.real} o{j};")
        self.emit("{")
        render(self, f"o{j}", out, fired)
        self.emit("}")

    def zero(self) -> str:
        return self.lit(0.0)

    def ratio(self, target: str, num: str, den: str, out: ir.Output) -> None:
        self.emit(f"{target} = {den} != {self.zero()} ? {num} / {den} : "
                  f"{self.lit(out.default)};", 2)

    def centroid_exact(self, target: str, out: ir.Output,
                       fired: list[tuple[str, ir.FuzzySet]]) -> None:
        ops = self.ctl.operators
        if ops.aggregation is not ir.Aggregation.SUM:
            raise unsupported(f"exact centroid with aggregation {ops.aggregation}")
        R, z = self.real, self.zero()
        self.emit(f"{R} num = {z};", 2)
        self.emit(f"{R} den = {z};", 2)
        if ops.implication is ir.Implication.PRODUCT:
            for f, fs in fired:
                area, moment = setmath.area_moment(fs, out.lo, out.hi)
                self.emit(f"num += {f} * {self.lit(moment)};  /* {comment_text(fs.name)}: "
                          f"moment {comment_text(repr(moment))} */", 2)
                self.emit(f"den += {f} * {self.lit(area)};  /* area "
                          f"{comment_text(repr(area))} */", 2)
        elif ops.implication is ir.Implication.MIN:
            self.use("fb_clipped")
            for f, fs in fired:
                table = self._pieces(out, fs)
                n = len(setmath.pieces(fs, out.lo, out.hi))
                self.emit(f"fb_clipped({f}, {table}, {n}, &den, &num);"
                          f"  /* {comment_text(fs.name)} */", 2)
        else:
            raise unsupported(ops.implication)
        self.ratio(target, "num", "den", out)

    def _pieces(self, out: ir.Output, fs: ir.FuzzySet) -> str:
        name = f"fb_pieces_o{self.ctl.outputs.index(out)}_s{out.sets.index(fs)}"
        if name not in self.tables:
            pieces = setmath.pieces(fs, out.lo, out.hi)
            if not pieces:
                raise unsupported(f"set {fs.name} with no piece inside its universe")
            rows = ",\n    ".join("{" + ", ".join(self.lit(v) for v in p) + "}"
                                  for p in pieces)
            self.tables[name] = (f"/* Linear pieces {{x0, x1, y0, y1}} of "
                               f"{comment_text(out.name)}.{comment_text(fs.name)} on its "
                               f"universe. */\nstatic const {self.real} {name}"
                               f"[{len(pieces)}][4] = {{\n    {rows}\n}};")
        return name

    def weighted_average(self, target: str, out: ir.Output,
                         fired: list[tuple[str, ir.FuzzySet]]) -> None:
        R, z = self.real, self.zero()
        self.emit(f"{R} num = {z};", 2)
        self.emit(f"{R} den = {z};", 2)
        for f, fs in fired:
            p = setmath.centroid(fs, out.lo, out.hi)
            self.emit(f"num += {f} * {self.lit(p)};  /* {comment_text(fs.name)} */", 2)
            self.emit(f"den += {f};", 2)
        self.ratio(target, "num", "den", out)

    def _sample_loop(self, out: ir.Output, fired: list[tuple[str, ir.FuzzySet]],
                     body: Iterable[str], depth: int = 2) -> None:
        """``for k``: x = lo + (k + 0.5)*dx, agg = the aggregated implied sets at x."""
        ops = self.ctl.operators
        R = self.real
        imp, imp_helper = _lookup(IMPLICATION_C, ops.implication, "implication")
        agg, agg_helper = _lookup(AGGREGATION_C, ops.aggregation, "aggregation")
        self.use(imp_helper)
        self.use(agg_helper)
        self.emit(f"for (k = 0; k < {ops.samples}L; ++k) {{", depth)
        self.emit(f"const {R} x = {self.lit(out.lo)} + (({R})k + {self.lit(0.5)}) * dx;",
                  depth + 1)
        self.emit(f"{R} agg = {self.zero()};", depth + 1)
        oi = self.ctl.outputs.index(out)
        for f, fs in fired:
            mu = self.membership(fs, "x", f"o{oi}_s{out.sets.index(fs)}")
            self.emit(f"agg = {agg.format('agg', imp.format(f, mu))};", depth + 1)
        for line in body:
            self.emit(line, depth + 1)
        self.emit("}", depth)

    def _sampled_header(self, out: ir.Output) -> None:
        R = self.real
        n = self.ctl.operators.samples
        if n < 1:
            raise unsupported(f"sampled defuzzification with {n} samples")
        self.emit(f"const {R} dx = ({self.lit(out.hi)} - {self.lit(out.lo)}) / "
                  f"{self.lit(float(n))};", 2)
        self.emit("long k;", 2)

    def centroid_sampled(self, target: str, out: ir.Output,
                         fired: list[tuple[str, ir.FuzzySet]]) -> None:
        R, z = self.real, self.zero()
        self._sampled_header(out)
        self.emit(f"{R} num = {z};", 2)
        self.emit(f"{R} total = {z};", 2)
        self._sample_loop(out, fired, ["num += x * agg;", "total += agg;"])
        self.ratio(target, "num", "total", out)

    def bisector(self, target: str, out: ir.Output,
                 fired: list[tuple[str, ir.FuzzySet]]) -> None:
        R, z = self.real, self.zero()
        self._sampled_header(out)
        self.emit(f"{R} total = {z};", 2)
        self.emit(f"{R} c = {z};", 2)
        self.emit(f"{R} half;", 2)
        self._sample_loop(out, fired, ["total += agg;"])
        self.emit(f"{target} = {self.lit(out.default)};", 2)
        self.emit(f"if (total != {z}) {{", 2)
        self.emit(f"half = total / {self.lit(2.0)};", 3)
        self._sample_loop(out, fired, [
            f"const {R} prev = c;",
            "c += agg;",
            "if (c >= half) {",
            f"    {target} = {self.lit(out.lo)} + dx * (({R})k + (half - prev) / agg);",
            "    break;",
            "}",
        ], depth=3)
        self.emit("}", 2)

    def mean_of_maxima(self, target: str, out: ir.Output,
                       fired: list[tuple[str, ir.FuzzySet]]) -> None:
        R, z = self.real, self.zero()
        self._sampled_header(out)
        self.emit(f"{R} top = {z};", 2)
        self.emit(f"{R} sum = {z};", 2)
        self.emit("long count = 0;", 2)
        # One pass: a new maximum restarts the sum, so the x_k at the top are summed left
        # to right exactly as the reference's second pass does.
        self._sample_loop(out, fired, [
            "if (k == 0 || agg > top) {",
            "    top = agg;",
            "    sum = x;",
            "    count = 1;",
            "} else if (agg == top) {",
            "    sum += x;",
            "    count += 1;",
            "}",
        ])
        self.emit(f"{target} = top != {z} ? sum / ({R})count : {self.lit(out.default)};", 2)


#: (defuzzifier, method) -> renderer of the output block.
DEFUZZ_C: dict[tuple[ir.Defuzz, ir.Method],
               Callable[[_Gen, str, ir.Output, list[tuple[str, ir.FuzzySet]]], None]] = {
    (ir.Defuzz.CENTROID, ir.Method.EXACT): _Gen.centroid_exact,
    (ir.Defuzz.CENTROID, ir.Method.SAMPLED): _Gen.centroid_sampled,
    (ir.Defuzz.BISECTOR, ir.Method.SAMPLED): _Gen.bisector,
    (ir.Defuzz.MEAN_OF_MAXIMA, ir.Method.SAMPLED): _Gen.mean_of_maxima,
    (ir.Defuzz.WEIGHTED_AVERAGE, ir.Method.DIRECT): _Gen.weighted_average,
}


# ----------------------------------------------------------------------------- IR helpers


def _leaves(a: ir.Antecedent) -> Iterable[ir.Is]:
    if isinstance(a, ir.Is):
        yield a
    elif isinstance(a, ir.Not):
        yield from _leaves(a.operand)
    elif isinstance(a, ir.And | ir.Or):
        for op in a.operands:
            yield from _leaves(op)
    else:
        raise unsupported(a)


def _expr_vars(e: ir.Expr) -> Iterable[str]:
    if isinstance(e, ir.Var):
        yield e.name
    elif isinstance(e, ir.Neg):
        yield from _expr_vars(e.operand)
    elif isinstance(e, ir.BinOp):
        yield from _expr_vars(e.left)
        yield from _expr_vars(e.right)
    elif isinstance(e, ir.Call):
        for a in e.args:
            yield from _expr_vars(a)


def _used_variables(ctl: ir.Controller) -> set[str]:
    """Inputs the rules or commands need, directly or through derived inputs."""
    used = {a.var for r in ctl.rules for a in _leaves(r.antecedent)}
    used |= {v for c in ctl.commands for v in _expr_vars(c.expr)}
    for inp in reversed(ctl.inputs):
        if inp.name in used and inp.expr is not None:
            used |= set(_expr_vars(inp.expr))
    return used


def _set_of(out: ir.Output, name: str) -> ir.FuzzySet:
    return next(s for s in out.sets if s.name == name)


def _expr_text(e: ir.Expr) -> str:
    """The expression as fbdsl-like text, for comments (sanitized by the caller)."""
    if isinstance(e, ir.Num):
        return repr(e.value)
    if isinstance(e, ir.Var):
        return e.name
    if isinstance(e, ir.Neg):
        return f"-{_expr_text(e.operand)}"
    if isinstance(e, ir.BinOp):
        return f"({_expr_text(e.left)} {e.op} {_expr_text(e.right)})"
    if isinstance(e, ir.Call):
        return f"{e.func}({', '.join(_expr_text(a) for a in e.args)})"
    raise unsupported(e)


def _set_text(var: str, fs: ir.FuzzySet) -> str:
    params = ", ".join(repr(p) for p in fs.params)
    return f"{var} is {fs.name}: {fs.shape.value}({params})"


def _ante_text(a: ir.Antecedent) -> str:
    if isinstance(a, ir.Is):
        return " ".join([a.var, "is", *(h.value for h in a.hedges), a.set])
    if isinstance(a, ir.Not):
        return f"not ({_ante_text(a.operand)})"
    if isinstance(a, ir.And | ir.Or):
        word = " and " if isinstance(a, ir.And) else " or "
        return "(" + word.join(_ante_text(o) for o in a.operands) + ")"
    raise unsupported(a)


def _rule_text(rule: ir.Rule) -> str:
    w = "" if rule.weight == 1.0 else f" with {rule.weight!r}"
    return f"{_ante_text(rule.antecedent)} -> {rule.output} is {rule.set}{w}"


# ----------------------------------------------------------------------------- files


def prefix_of(ctl: ir.Controller) -> str:
    """The C identifier prefix (and file stem) of a controller's generated code.

    Trailing underscores are dropped so ``<prefix>_step`` never contains ``__`` (reserved
    in C++, which may include the header)."""
    return mangle([ctl.name])[ctl.name].rstrip("_") or "fb"


def members(ctl: ir.Controller) -> tuple[dict[str, str], dict[str, str]]:
    """Struct member names: crisp input name -> member, result name -> member."""
    return mangle([i.name for i in ctl.crisp_inputs]), mangle(list(ctl.result_names))


@functools.cache
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("fbdsl.backends", "templates"),
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        autoescape=False,
    )


def _code(ctl: ir.Controller, real: str) -> _Code:
    if ctl.machine is not None:
        raise unsupported(f"switching controller '{ctl.name}' (mode machine): the C backend "
                          "compiles stateless controllers only so far")
    gen = _Gen(ctl, real)
    prefix = prefix_of(ctl)
    crisp = [i.name for i in ctl.crisp_inputs]
    results = list(ctl.result_names)
    members_in, members_out = members(ctl)
    body = gen.body(members_in, members_out)
    inputs = [_Field(members_in[n], comment_text(_input_doc(ctl.input(n)))) for n in crisp]
    outputs = [_Field(members_out[n], comment_text(_result_doc(ctl, n))) for n in results]
    if not inputs:   # C99 forbids empty structs
        inputs_fields = [_Field("fbdsl_no_inputs", "placeholder: the controller has no inputs")]
    else:
        inputs_fields = inputs
    module = _environment().get_template("helpers.c.j2").make_module(
        {"R": real, **_helper_literals(real)})
    helpers = [str(getattr(module, h)()).strip("\n") for h in HELPERS if h in gen.helpers]
    source = comment_text(Path(ctl.span.file).name)
    return _Code(
        prefix=prefix,
        guard=f"FBDSL_{prefix.upper()}_H",
        real=real,
        banner=f"Generated by fbdsl from {source} (controller {comment_text(ctl.name)}, "
               f"real = {real}). Do not edit: edit the .rules file and regenerate.",
        source_name=f"{prefix}.c",
        header_name=f"{prefix}.h",
        inputs=inputs_fields,
        index_inputs=inputs,
        outputs=outputs,
        input_names=[c_string(n) for n in crisp] or ["NULL"],
        output_names=[c_string(n) for n in results] or ["NULL"],
        needs_math=gen.needs_math,
        helpers=helpers,
        tables=list(gen.tables.values()),
        body=body,
        batch_in=[f"x.{f.member} = in[{prefix}_IN_{f.member}][i];" for f in inputs]
        or [f"x.fbdsl_no_inputs = {c_literal(0.0, real)};"],
        batch_out=[f"out[{prefix}_OUT_{f.member}][i] = y.{f.member};" for f in outputs],
        real_note=REAL_NOTES[real],
    )


#: What the real type promises, for the header (the float bound is asserted by the tests).
REAL_NOTES: dict[str, list[str]] = {
    "double": [
        "real = double: the same IEEE operations as the reference interpreter, so results",
        "are equal to it (to the last bit where no libm function is involved).",
    ],
    "float": [
        "real = float: every constant rounded to the nearest float and every operation in",
        "single precision.  Centroid and weighted-average results stay within 2e-6 of the",
        "output universe's width of the double reference (tested on the Koala controller);",
        "sampled bisector and mean-of-maxima can move by a sample step where values tie.",
    ],
}


def _helper_literals(real: str) -> dict[str, str]:
    lit = {"z": 0.0, "one": 1.0, "two": 2.0, "six": 6.0, "h": 0.5}
    out = {k: c_literal(v, real) for k, v in lit.items()}
    out["exp"] = MATH_C[real]["exp"]
    return out


def _input_doc(inp: ir.Input) -> str:
    return f"{inp.name}: [{inp.lo!r}, {inp.hi!r}], NaN -> {inp.nan_value!r}"


def _result_doc(ctl: ir.Controller, name: str) -> str:
    for c in ctl.commands:
        if c.name == name:
            return f"{name} = clamp({_expr_text(c.expr)}, {c.lo!r}, {c.hi!r})"
    o = ctl.output(name)
    return f"{name}: [{o.lo!r}, {o.hi!r}], default {o.default!r}"


def generate(ctl: ir.Controller, real: str = "double") -> dict[str, str]:
    """The generated files, ``{"<name>.h": text, "<name>.c": text}``, byte-deterministic."""
    code = _code(ctl, real)
    env = _environment()
    return {
        code.header_name: env.get_template("controller.h.j2").render(c=code),
        code.source_name: env.get_template("controller.c.j2").render(c=code),
    }


def write(ctl: ir.Controller, out_dir: str | Path, real: str = "double") -> list[Path]:
    """Write ``<name>.h`` and ``<name>.c`` into ``out_dir`` atomically; the paths written
    (unchanged files are left untouched, mtime included)."""
    out = Path(out_dir)
    paths = []
    for name, text in generate(ctl, real).items():
        write_atomic(out / name, text)
        paths.append(out / name)
    return paths
