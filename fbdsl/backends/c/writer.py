"""The public C code writer every C-family generator builds on (the stateless controller,
the mode machine, the fixed-point build): name mangling, exact literals, comment and
string text, the tables of closed vocabularies with what each entry needs, the step
writer (expressions, memberships, antecedents, defuzzification) and the jinja
environment of ``templates/``.

Everything that reaches the C text from a ``.rules`` file goes through this module:
numbers through :func:`c_literal` (exact: short decimals or hexadecimal floats), names
through :func:`mangle` (struct members and enum constants only; locals and helpers are
numbered, so no user name can collide with them), strings through :func:`c_string` and any
source text put in comments through :func:`comment_text`.  Templates only lay out a file.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from decimal import Decimal
from typing import TypeVar

import jinja2
import numpy as np

from fbdsl import ir
from fbdsl.ir_text import expr_text, rule_text, set_text
from fbdsl.semantics import setmath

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
    "fb_wrap": (),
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


def lookup(table: Mapping[K, V], key: K, what: str) -> V:
    try:
        return table[key]
    except KeyError:
        raise unsupported(f"{what} {key}") from None


# ----------------------------------------------------------------------------- generator


@dataclass
class Field:
    member: str
    doc: str


class StepWriter:
    """Renders one controller's step function; collects helpers, tables and includes."""

    def __init__(self, ctl: ir.Controller, real: str, tag: str = ""):
        if real not in REAL_TYPES:
            raise ValueError(f"real must be one of {', '.join(REAL_TYPES)}, got {real!r}")
        self.ctl = ctl
        self.real = real
        self.tag = tag                 # table name prefix: keeps modes' tables apart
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
    def expr(self, e: ir.Expr, leaf: Callable[[object], str] | None = None) -> str:
        """Render ``e``; ``leaf`` renders the leaves only transition conditions have
        (ScopedVar, Degree)."""
        if isinstance(e, ir.Num):
            return self.lit(e.value)
        if isinstance(e, ir.Var):
            if e.name not in self.var:
                raise unsupported(f"reference to {e.name!r} before it is computed")
            return self.var[e.name]
        if leaf is not None and isinstance(e, ir.ScopedVar | ir.Degree):
            return leaf(e)
        if isinstance(e, ir.Neg):
            return f"(-{self.expr(e.operand, leaf)})"
        if isinstance(e, ir.BinOp):
            op = lookup(BINOP_C, e.op, "binary operator")
            return f"({self.expr(e.left, leaf)} {op} {self.expr(e.right, leaf)})"
        if isinstance(e, ir.Call):
            fmt, helper, needs = lookup(FUNCTION_C, e.func, "function")
            self.use(helper)
            extra = self.math() if needs else {}
            return fmt.format(*(self.expr(a, leaf) for a in e.args), **extra)
        raise unsupported(e)

    # -------------------------------------------------------------- memberships
    def membership(self, fs: ir.FuzzySet, x: str, table_id: str) -> str:
        helper = lookup(SHAPE_C, fs.shape, "shape")
        self.use(helper)
        if fs.shape is ir.Shape.GAUSSIAN:
            self.math()
        if fs.shape is ir.Shape.POINTS:
            knots = [(fs.params[i], fs.params[i + 1]) for i in range(0, len(fs.params), 2)]
            name = f"fb_{self.tag}knots_{table_id}"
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
                fmt, needs = lookup(HEDGE_C, hedge, "hedge")
                value = fmt.format(value, **(self.math() if needs else {}))
            return value
        if isinstance(a, ir.Not):
            return f"({self.lit(1.0)} - {self.antecedent(a.operand, mu)})"
        if isinstance(a, ir.And | ir.Or):
            ops = self.ctl.operators
            fmt, helper = (lookup(AND_C, ops.and_op, "and operator") if isinstance(a, ir.And)
                           else lookup(OR_C, ops.or_op, "or operator"))
            self.use(helper)
            acc = self.antecedent(a.operands[0], mu)
            for operand in a.operands[1:]:
                acc = fmt.format(acc, self.antecedent(operand, mu))
            return acc
        raise unsupported(a)

    # -------------------------------------------------------------- the step body
    def body(self, members_in: dict[str, str], members_out: dict[str, str]) -> list[str]:
        ctl = self.ctl
        used = ir.used_inputs(ctl)
        if not any(i.name in used for i in ctl.crisp_inputs):
            self.emit("(void)in;")
        self.sanitized_inputs(used, members_in)
        mu = self.memberships()
        firing = self.firing(mu)
        for j, out in enumerate(ctl.outputs):
            self.output_block(j, out, firing)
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

    def sanitized_inputs(self, used: set[str], members_in: dict[str, str]) -> None:
        """Emit ``const x<k>`` for the inputs in ``used`` (crisp ones read from ``in->``)."""
        ctl = self.ctl
        self.emit("/* Inputs, sanitized: NaN -> nan value, then clamped to the universe. */")
        self.use("fb_sanitize")
        for k, inp in enumerate(ctl.inputs):
            if inp.name not in used:
                continue
            local = f"x{k}"
            raw = (f"in->{members_in[inp.name]}" if inp.expr is None else self.expr(inp.expr))
            doc = inp.name if inp.expr is None else f"{inp.name} = {expr_text(inp.expr)}"
            self.emit(f"const {self.real} {local} = fb_sanitize({raw}, "
                      f"{self.lit(inp.nan_value)}, {self.lit(inp.lo)}, {self.lit(inp.hi)});"
                      f"  /* {comment_text(doc)} */")
            self.var[inp.name] = local

    def memberships(self, wanted: set[tuple[str, str]] | None = None
                     ) -> dict[tuple[str, str], str]:
        """Emit ``const m<k>_<s>`` for the (input, set) pairs wanted (default: the rules')."""
        ctl = self.ctl
        if wanted is None:
            wanted = {(a.var, a.set) for r in ctl.rules for a in ir.antecedent_leaves(r.antecedent)}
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
                          f"  /* {comment_text(set_text(inp.name, fs))} */")
                mu[inp.name, fs.name] = local
        return mu

    def firing(self, mu: dict[tuple[str, str], str]) -> list[str]:
        if self.ctl.rules:
            self.emit()
            self.emit("/* Firing degree of each rule: weight * antecedent degree. */")
        names = []
        for r, rule in enumerate(self.ctl.rules):
            degree = self.antecedent(rule.antecedent, mu)
            value = degree if rule.weight == 1.0 else f"{self.lit(rule.weight)} * {degree}"
            self.emit(f"const {self.real} f{r} = {value};"
                      f"  /* {comment_text(rule_text(rule))} */")
            names.append(f"f{r}")
        return names

    # -------------------------------------------------------------- defuzzification
    def output_block(self, j: int, out: ir.Output, firing: list[str]) -> None:
        ops = self.ctl.operators
        fired = [(f, set_of(out, rule.set)) for f, rule in zip(firing, self.ctl.rules)
                 if rule.output == out.name]
        self.emit()
        self.emit(f"/* Output {comment_text(out.name)} over [{comment_text(repr(out.lo))}, "
                  f"{comment_text(repr(out.hi))}]: {ops.defuzz.value} ({ops.method.value}). */")
        if not fired:
            self.emit(f"const {self.real} o{j} = {self.lit(out.default)};  /* no rules */")
            return
        render = lookup(DEFUZZ_C, (ops.defuzz, ops.method), "defuzzifier/method")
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
                table = self.pieces_table(out, fs)
                n = len(setmath.pieces(fs, out.lo, out.hi))
                self.emit(f"fb_clipped({f}, {table}, {n}, &den, &num);"
                          f"  /* {comment_text(fs.name)} */", 2)
        else:
            raise unsupported(ops.implication)
        self.ratio(target, "num", "den", out)

    def pieces_table(self, out: ir.Output, fs: ir.FuzzySet) -> str:
        name = f"fb_{self.tag}pieces_o{self.ctl.outputs.index(out)}_s{out.sets.index(fs)}"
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

    def sample_loop(self, out: ir.Output, fired: list[tuple[str, ir.FuzzySet]],
                     body: Iterable[str], depth: int = 2) -> None:
        """``for k``: x = lo + (k + 0.5)*dx, agg = the aggregated implied sets at x."""
        ops = self.ctl.operators
        R = self.real
        imp, imp_helper = lookup(IMPLICATION_C, ops.implication, "implication")
        agg, agg_helper = lookup(AGGREGATION_C, ops.aggregation, "aggregation")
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

    def sampled_header(self, out: ir.Output) -> None:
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
        self.sampled_header(out)
        self.emit(f"{R} num = {z};", 2)
        self.emit(f"{R} total = {z};", 2)
        self.sample_loop(out, fired, ["num += x * agg;", "total += agg;"])
        self.ratio(target, "num", "total", out)

    def bisector(self, target: str, out: ir.Output,
                 fired: list[tuple[str, ir.FuzzySet]]) -> None:
        R, z = self.real, self.zero()
        self.sampled_header(out)
        self.emit(f"{R} total = {z};", 2)
        self.emit(f"{R} c = {z};", 2)
        self.emit(f"{R} half;", 2)
        self.sample_loop(out, fired, ["total += agg;"])
        self.emit(f"{target} = {self.lit(out.default)};", 2)
        self.emit(f"if (total != {z}) {{", 2)
        self.emit(f"half = total / {self.lit(2.0)};", 3)
        self.sample_loop(out, fired, [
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
        self.sampled_header(out)
        self.emit(f"{R} top = {z};", 2)
        self.emit(f"{R} sum = {z};", 2)
        self.emit("long count = 0;", 2)
        # One pass: a new maximum restarts the sum, so the x_k at the top are summed left
        # to right exactly as the reference's second pass does.
        self.sample_loop(out, fired, [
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
               Callable[[StepWriter, str, ir.Output, list[tuple[str, ir.FuzzySet]]], None]] = {
    (ir.Defuzz.CENTROID, ir.Method.EXACT): StepWriter.centroid_exact,
    (ir.Defuzz.CENTROID, ir.Method.SAMPLED): StepWriter.centroid_sampled,
    (ir.Defuzz.BISECTOR, ir.Method.SAMPLED): StepWriter.bisector,
    (ir.Defuzz.MEAN_OF_MAXIMA, ir.Method.SAMPLED): StepWriter.mean_of_maxima,
    (ir.Defuzz.WEIGHTED_AVERAGE, ir.Method.DIRECT): StepWriter.weighted_average,
}


def set_of(out: ir.Output, name: str) -> ir.FuzzySet:
    return next(s for s in out.sets if s.name == name)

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
def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("fbdsl.backends.c", "templates"),
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        autoescape=False,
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


def helper_literals(real: str) -> dict[str, str]:
    lit = {"z": 0.0, "one": 1.0, "two": 2.0, "six": 6.0, "h": 0.5, "half_turn": 180.0,
           "turn": 360.0}
    out = {k: c_literal(v, real) for k, v in lit.items()}
    out["exp"] = MATH_C[real]["exp"]
    return out


def input_doc(inp: ir.Input) -> str:
    return f"{inp.name}: [{inp.lo!r}, {inp.hi!r}], NaN -> {inp.nan_value!r}"


def result_doc(ctl: ir.Controller, name: str) -> str:
    for c in ctl.commands:
        if c.name == name:
            return f"{name} = clamp({expr_text(c.expr)}, {c.lo!r}, {c.hi!r})"
    o = ctl.output(name)
    return f"{name}: [{o.lo!r}, {o.hi!r}], default {o.default!r}"



def helper_functions(real: str, used: Iterable[str]) -> list[str]:
    """The C text of the run-time helpers in ``used`` (templates/helpers.c.j2), in the
    fixed order of :data:`HELPERS`: the one place what the generators used is merged."""
    wanted = set(used)
    module = environment().get_template("helpers.c.j2").make_module(
        {"R": real, **helper_literals(real)})
    return [str(getattr(module, h)()).strip("\n") for h in HELPERS if h in wanted]


def real_check(real: str) -> None:
    """Reject a real type the generators do not know."""
    if real not in REAL_TYPES:
        raise ValueError(f"real must be one of {', '.join(REAL_TYPES)}, got {real!r}")
