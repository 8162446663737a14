"""A fuzzylite Function term's formula -> ``model.Formula``, with the Lark grammar
``fll_formula.lark`` (fuzzylite's precedence); every mistake a located error.

A formula nested deeper than MAX_DEPTH (parentheses, operators, calls) is an error: the
``.rules`` text it becomes is nested as deeply, and fbdsl's front end bounds that.
"""

from __future__ import annotations

from lark import Token, Tree, UnexpectedInput

from fbdsl.diagnostics import Diagnostics, Span
from fbdsl.lang.interchange import model as M
from fbdsl.lang.interchange.located import ImportFailed, grammar, syntax_error

#: The deepest formula accepted (fbdsl's own expressions nest at most 100 deep).
MAX_DEPTH = 90

_BINARY = {"add": "+", "sub": "-", "mul": "*", "div": "/", "mod": "%", "pow": "^"}
_UNARY = {"neg": "neg", "pos": "pos", "lnot": "not"}


def _depth(tree: Tree) -> int:
    """The nesting depth of a parse tree, without recursion (any depth)."""
    deepest, stack = 0, [(tree, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        stack.extend((c, d + 1) for c in node.children if isinstance(c, Tree))
    return deepest


def parse(text: str, span: Span, diags: Diagnostics) -> M.Formula:
    """The formula ``text``, written at ``span`` (one line); ImportFailed after an error."""
    try:
        tree = grammar("fll_formula.lark").parse(text)
    except UnexpectedInput as err:
        diags.items.append(syntax_error(err, span, span.line - 1, span.col - 1))
        raise ImportFailed from None
    if isinstance(tree, Tree) and _depth(tree) > MAX_DEPTH:
        diags.error(f"formula nested deeper than {MAX_DEPTH} levels", span)
        raise ImportFailed
    return _node(tree, span)


def _span(at: Span, item: Tree | Token) -> Span:
    meta = item if isinstance(item, Token) else item.meta
    col = at.col - 1
    return Span(at.file, at.line, meta.column + col, at.line, meta.end_column + col)


def _node(item: Tree | Token, at: Span) -> M.Formula:
    """The Formula of a parse tree (recursive: its depth is bounded by MAX_DEPTH)."""
    sp = _span(at, item)
    if isinstance(item, Token):      # a lone NUMBER or NAME is the whole formula
        kind = "number" if item.type == "NUMBER" else "name"
        return _leaf(kind, item, sp)
    kind = str(item.data)
    if kind in ("number", "name"):
        return _leaf(kind, item.children[0], sp)
    if kind == "call":
        name, *args = item.children
        return M.Formula("call", tuple(_node(a, at) for a in args if a is not None),
                         str(name), sp)
    if kind in _UNARY:
        return M.Formula(_UNARY[kind], (_node(item.children[-1], at),), "", sp)
    left, right = item.children[0], item.children[-1]
    return M.Formula(_BINARY[kind], (_node(left, at), _node(right, at)), "", sp)


def _leaf(kind: str, tok: Token, sp: Span) -> M.Formula:
    if kind == "number":
        return M.Formula("num", (), float(str(tok)), sp)
    return M.Formula("name", (), str(tok), sp)
