"""Lark front end: ``.rules`` text -> located AST (``fbdsl.lang.syntax``).

Nothing downstream of this module sees a Lark tree.  Syntax errors become one
:class:`~fbdsl.diagnostics.Diagnostic` pointing at the offending token.
"""

from __future__ import annotations

import functools
from pathlib import Path

from lark import Lark, Token, Transformer, Tree, UnexpectedInput, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken, VisitError

from fbdsl import ir
from fbdsl.lang import syntax as S
from fbdsl.diagnostics import Diagnostic, FbdslError, Span

# How terminals are named in "expected ..." messages.
_TERMINAL_TEXT = {
    "NAME": "a name", "NUMBER": "a number", "STRING": "a quoted file name",
    "LPAR": "'('", "RPAR": "')'", "LSQB": "'['", "RSQB": "']'", "LBRACE": "'{'",
    "RBRACE": "'}'", "COMMA": "','", "EQUAL": "'='", "COLON": "':'", "PLUS": "'+'",
    "MINUS": "'-'", "STAR": "'*'", "SLASH": "'/'", "_AT": "'at'", "_IN": "'in'",
    "NOT": "'not'", "CMP": "a comparison (< <= > >=)", "$END": "end of file",
}


def grammar_path() -> Path:
    """``grammar/fbdsl.lark`` in a source checkout, else the copy installed as package data."""
    package = Path(__file__).resolve().parent.parent
    for candidate in (package.parent / "grammar" / "fbdsl.lark",
                      package / "_grammar" / "fbdsl.lark"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError("fbdsl grammar not found (broken installation?)")


@functools.cache
def _parser() -> Lark:
    text = grammar_path().read_text("utf-8")
    return Lark(text, parser="lalr", lexer="basic", propagate_positions=True, start=["start", "expr"],
                maybe_placeholders=True, cache=False)


def _expected_text(expected: set[str]) -> str:
    names = []
    for term in sorted(expected):
        if term in _TERMINAL_TEXT:
            names.append(_TERMINAL_TEXT[term])
        elif term.startswith("__ANON") or term.startswith("_"):
            continue
        else:
            names.append(f"'{term.lower()}'")
    names = sorted(set(names))
    if not names:
        return ""
    if len(names) > 8:
        names = names[:8] + ["..."]
    return ", expected " + (names[0] if len(names) == 1 else "one of " + ", ".join(names))


def _syntax_error(err: UnexpectedInput, filename: str, text: str) -> Diagnostic:
    line, col = max(err.line, 1), max(err.column, 1)
    if isinstance(err, UnexpectedCharacters):
        ch = text[err.pos_in_stream] if err.pos_in_stream < len(text) else "?"
        msg = f"unexpected character {ch!r}"
    elif isinstance(err, UnexpectedEOF):
        lines = text.splitlines() or [""]
        line, col = len(lines), len(lines[-1]) + 1
        msg = "unexpected end of file" + _expected_text(set(err.expected))
    elif isinstance(err, UnexpectedToken):
        tok = err.token
        if tok.type == "$END":
            lines = text.splitlines() or [""]
            line, col = len(lines), len(lines[-1]) + 1
            msg = "unexpected end of file"
        else:
            msg = f"unexpected {tok.value!r}"
        msg += _expected_text(set(err.accepts or err.expected))
    else:  # pragma: no cover - Lark has no other subclasses
        msg = "syntax error"
    width = len(err.token.value) if isinstance(err, UnexpectedToken) else 1
    return Diagnostic("error", msg, Span(filename, line, col, line, col + max(width, 1)))


def _span(filename: str, node: Tree | Token) -> Span:
    if isinstance(node, Token):
        return Span(filename, node.line or 0, node.column or 0,
                    node.end_line or 0, node.end_column or 0)
    m = node.meta
    if getattr(m, "empty", True):
        return Span(filename, 0, 0)
    return Span(filename, m.line, m.column, m.end_line, m.end_column)


class _Build(Transformer):
    """Bottom-up Lark tree -> AST.  Methods receive (meta, children)."""

    def __init__(self, filename: str):
        super().__init__()
        self.f = filename

    def _sp(self, meta) -> Span:
        return Span(self.f, meta.line, meta.column, meta.end_line, meta.end_column)

    def _name(self, tok: Token | None) -> S.Name | None:
        if tok is None:
            return None
        return S.Name(str(tok), _span(self.f, tok))

    # --- expressions -------------------------------------------------------------------
    @v_args(meta=True)
    def number(self, meta, ch):
        return ir.Num(float(ch[0]), self._sp(meta))

    @v_args(meta=True)
    def name(self, meta, ch):
        return ir.Var(str(ch[0]), self._sp(meta))

    @v_args(meta=True)
    def call(self, meta, ch):
        args = tuple(a for a in ch[1:] if a is not None)
        return ir.Call(str(ch[0]), args, _span(self.f, ch[0]))

    @v_args(meta=True)
    def clamp_call(self, meta, ch):
        args = tuple(a for a in ch if a is not None)
        return ir.Call("clamp", args, Span(self.f, meta.line, meta.column, meta.line,
                                           meta.column + 5))

    @v_args(meta=True)
    def neg(self, meta, ch):
        return ir.Neg(ch[0], self._sp(meta))

    def _bin(op):  # noqa: N805 - helper building the four binary-operator methods
        @v_args(meta=True)
        def build(self, meta, ch):
            return ir.BinOp(op, ch[0], ch[1], self._sp(meta))
        return build

    add, sub, mul, div = _bin("+"), _bin("-"), _bin("*"), _bin("/")

    # --- sets --------------------------------------------------------------------------
    @v_args(meta=True)
    def point(self, meta, ch):
        return S.PointArg(ch[0], ch[1], self._sp(meta))

    @v_args(meta=True)
    def shape(self, meta, ch):
        args = tuple(a for a in ch[1:] if a is not None)
        return S.ShapeCall(self._name(ch[0]), args, self._sp(meta))

    @v_args(meta=True)
    def setdef(self, meta, ch):
        return S.SetDef(self._name(ch[0]), ch[1], self._sp(meta))

    def setblock(self, ch):
        return tuple(ch)

    @v_args(meta=True)
    def range(self, meta, ch):
        return S.Range(ch[0], ch[1], self._sp(meta))

    def side(self, ch):
        return self._name(ch[0])

    def like(self, ch):
        return ("like", self._name(ch[0]))

    def nan(self, ch):
        return ch[0]

    def nan_skip(self, ch):
        return S.NAN_SKIP

    def default(self, ch):
        return ch[0]

    def default_nan(self, ch):
        return S.DEFAULT_NAN

    def options(self, ch):
        return frozenset(ch)

    def unclamped(self, ch):
        return "unclamped"

    def clamped(self, ch):
        return "clamped"

    def overhang(self, ch):
        return "overhang"

    def clamp(self, ch):
        return ch[0]

    def weight(self, ch):
        return ch[0]

    # --- statements --------------------------------------------------------------------
    @v_args(meta=True)
    def include(self, meta, ch):
        return S.Include(str(ch[0])[1:-1], self._sp(meta))

    @v_args(meta=True)
    def const(self, meta, ch):
        return S.Const(self._name(ch[0]), ch[1], self._sp(meta))

    def knot(self, ch):
        return (ch[0], ch[1])

    def table(self, ch):
        return ("table", tuple(k for k in ch if k is not None))

    @v_args(meta=True)
    def curve(self, meta, ch):
        name, param, body = self._name(ch[0]), self._name(ch[1]), ch[2]
        if isinstance(body, tuple) and body and body[0] == "table":
            return S.Curve(name, param, None, body[1], self._sp(meta))
        return S.Curve(name, param, body, (), self._sp(meta))

    @v_args(meta=True)
    def family(self, meta, ch):
        return S.Family(self._name(ch[0]), self._name(ch[1]), ch[2], self._sp(meta))

    @v_args(meta=True)
    def sensor(self, meta, ch):
        at = (ch[4], ch[5]) if ch[4] is not None else None
        return S.SensorDecl(self._name(ch[0]), self._name(ch[1]), self._name(ch[2]), ch[3],
                            at, self._sp(meta))

    @v_args(meta=True)
    def sensors(self, meta, ch):
        return S.SensorsDecl(ch[0], ch[1], ch[2] or (), self._sp(meta))

    @staticmethod
    def _sets_or_like(x):
        if isinstance(x, tuple) and len(x) == 2 and x[0] == "like":
            return (), x[1]
        return (x or ()), None

    @v_args(meta=True)
    def input(self, meta, ch):
        sets, like = self._sets_or_like(ch[6])
        return S.InputDecl(self._name(ch[0]), ch[1], ch[2], ch[3], ch[5], sets, like,
                           self._sp(meta), ch[4])

    @v_args(meta=True)
    def output(self, meta, ch):
        sets, like = self._sets_or_like(ch[5])
        return S.OutputDecl(self._name(ch[0]), ch[1], ch[2], ch[4], sets, like,
                            self._sp(meta), ch[3])

    @v_args(meta=True)
    def command(self, meta, ch):
        return S.CommandDecl(self._name(ch[0]), ch[1], ch[2], self._sp(meta))

    def _setting(key):  # noqa: N805 - helper building the setting methods
        @v_args(meta=True)
        def build(self, meta, ch):
            method, samples = None, None
            if len(ch) > 1 and ch[1] is not None:
                method, samples = ch[1]
            return S.Setting(key, self._name(ch[0]), method, samples, self._sp(meta))
        return build

    conjunction = _setting("conjunction")
    disjunction = _setting("disjunction")
    implication = _setting("implication")
    aggregation = _setting("aggregation")
    defuzzify = _setting("defuzzify")

    @v_args(meta=True)
    def activation(self, meta, ch):
        return S.ActivationDecl(self._name(ch[0]), ch[1], ch[2], None, self._sp(meta))

    @v_args(meta=True)
    def activation_threshold(self, meta, ch):
        kind = S.Name("threshold", self._sp(meta))
        return S.ActivationDecl(kind, None, ch[1], str(ch[0]), self._sp(meta))

    def exact(self, ch):
        return ("exact", None)

    def sampled(self, ch):
        return ("inclusive" if ch[1] is not None else "sampled", ch[0])

    # --- rules -------------------------------------------------------------------------
    def very(self, ch):
        return ir.Hedge.VERY

    def somewhat(self, ch):
        return ir.Hedge.SOMEWHAT

    def extremely(self, ch):
        return ir.Hedge.EXTREMELY

    def seldom(self, ch):
        return ir.Hedge.SELDOM

    @v_args(meta=True)
    def is_cond(self, meta, ch):
        var, negated, *hedges, set_ = ch
        cond = S.IsCond(self._name(var), self._name(set_),
                        tuple(h for h in hedges if h is not None), self._sp(meta))
        return S.NotCond(cond, self._sp(meta)) if negated is not None else cond

    @v_args(meta=True)
    def not_cond(self, meta, ch):
        return S.NotCond(ch[0], self._sp(meta))

    @v_args(meta=True)
    def and_cond(self, meta, ch):
        return S.AndCond(tuple(ch), self._sp(meta))

    @v_args(meta=True)
    def or_cond(self, meta, ch):
        return S.OrCond(tuple(ch), self._sp(meta))

    @v_args(meta=True)
    def consequent(self, meta, ch):
        return S.Consequent(self._name(ch[0]), self._name(ch[1]), self._sp(meta))

    @v_args(meta=True)
    def rule(self, meta, ch):
        *cons, weight = ch
        return S.RuleDecl(ch[0], tuple(cons[1:]), weight, self._sp(meta))

    def area_source(self, ch):
        return ("area", self._name(ch[0]))

    def var_source(self, ch):
        return ("vars", tuple(self._name(t) for t in ch))

    @v_args(meta=True)
    def connect(self, meta, ch):
        (kind, src), set_, target, conn, weight = ch
        area = src if kind == "area" else None
        sources = src if kind == "vars" else ()
        return S.ConnectDecl(area, sources, self._name(set_), self._name(target),
                             self._name(conn), weight, self._sp(meta))

    # --- switching ---------------------------------------------------------------------
    @v_args(meta=True)
    def degree(self, meta, ch):
        return S.DegreeExpr(ch[0], self._sp(meta))

    @v_args(meta=True)
    def comparison(self, meta, ch):
        return S.CompareCond(str(ch[1]), ch[0], ch[2], self._sp(meta))

    def _bool(op):  # noqa: N805 - helper building the boolean-condition methods
        @v_args(meta=True)
        def build(self, meta, ch):
            return S.BoolCond(op, tuple(ch), self._sp(meta))
        return build

    w_or, w_and, w_not = _bool("or"), _bool("and"), _bool("not")

    def uses(self, ch):
        return ("uses", str(ch[0])[1:-1], _span(self.f, ch[0]), self._name(ch[1]))

    def halt(self, ch):
        return ("halt",)

    def turn_go(self, ch):
        return ch[0]

    def dwell(self, ch):
        return ch[0]

    def after(self, ch):
        return ch[0]

    @v_args(meta=True)
    def mode(self, meta, ch):
        name, body, dwell = self._name(ch[0]), ch[1], ch[2]
        uses = uses_span = turn_go = None
        halt = False
        if body is not None and body[0] == "uses":
            _, uses, uses_span, turn_go = body
        elif body is not None:
            halt = True
        return S.ModeDecl(name, uses, uses_span, halt, turn_go, dwell, self._sp(meta))

    @v_args(meta=True)
    def initial(self, meta, ch):
        return S.InitialDecl(self._name(ch[0]), self._sp(meta))

    def named_source(self, ch):
        return self._name(ch[0])

    def any_source(self, ch):
        return None

    @v_args(meta=True)
    def transition(self, meta, ch):
        return S.TransitionDecl(ch[0], self._name(ch[1]), ch[2], ch[3], self._sp(meta))

    def start(self, ch):
        return tuple(ch)


def parse_text(text: str, filename: str) -> tuple[S.Statement, ...]:
    """Parse one file's text (includes are *not* followed here)."""
    try:
        tree = _parser().parse(text, start="start")
    except UnexpectedInput as err:
        raise FbdslError([_syntax_error(err, filename, text)], {filename: text}) from None
    try:
        return _Build(filename).transform(tree)
    except VisitError as err:  # pragma: no cover - a bug in _Build, not in the user's file
        raise err.orig_exc from None


def parse_expr(text: str, filename: str = "<command line>") -> ir.Expr:
    """Parse a standalone expression (used for ``--set NAME=EXPR`` overrides)."""
    try:
        tree = _parser().parse(text, start="expr")
    except UnexpectedInput as err:
        raise FbdslError([_syntax_error(err, filename, text)], {filename: text}) from None
    return _Build(filename).transform(tree)
