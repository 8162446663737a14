"""The document outline: one entry per statement of the document (not of included files),
the sets of a variable as its children."""

from __future__ import annotations

from dataclasses import dataclass, field

from fbdsl.diagnostics import Span
from fbdsl.lang import syntax as S
from fbdsl.lsp.index import Index

_MAX_NAME = 60


@dataclass
class Outline:
    name: str
    kind: str
    span: Span             # the whole statement
    name_span: Span        # what to select
    detail: str = ""
    children: list[Outline] = field(default_factory=list)


def _short(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= _MAX_NAME else text[:_MAX_NAME - 1] + "…"


def _sets(ix: Index, sets: tuple[S.SetDef, ...]) -> list[Outline]:
    return [Outline(sd.name.text, "set", sd.span, sd.name.span, _short(ix.text_of(sd.shape.span)))
            for sd in sets]


def outline(ix: Index) -> list[Outline]:
    """The outline of the indexed document, in source order."""
    out = []
    for st in ix.statements.get(ix.path, ()):
        span = st.span
        name = getattr(st, "name", None)
        if isinstance(st, (S.Const, S.CommandDecl)):
            kind = "constant" if isinstance(st, S.Const) else "command"
            expr = st.value if isinstance(st, S.Const) else st.expr
            out.append(Outline(st.name.text, kind, span, st.name.span,
                               _short(ix.text_of(expr.span))))
        elif isinstance(st, (S.Curve, S.Family)):
            kind = "curve" if isinstance(st, S.Curve) else "family"
            out.append(Outline(f"{st.name.text}({st.param.text})", kind, span, st.name.span))
        elif isinstance(st, S.SensorDecl):
            out.append(Outline(st.name.text, "sensor", span, st.name.span,
                               f"{st.side.text} {st.area.text} {ix.text_of(st.angle.span)}"))
        elif isinstance(st, S.SensorsDecl):
            out.append(Outline("sensors", "sensors", span, span,
                               _short(ix.text_of(st.universe.span)), _sets(ix, st.sets)))
        elif isinstance(st, (S.InputDecl, S.OutputDecl)):
            kind = "input" if isinstance(st, S.InputDecl) else "output"
            detail = ix.text_of(st.universe.span)
            if st.like is not None:
                detail += f" like {st.like.text}"
            out.append(Outline(st.name.text, kind, span, st.name.span, detail,
                               _sets(ix, st.sets)))
        elif isinstance(st, S.Setting):
            out.append(Outline(st.key, "setting", span, st.value.span, st.value.text))
        elif isinstance(st, (S.RuleDecl, S.ConnectDecl)):
            kind = "rule" if isinstance(st, S.RuleDecl) else "connect"
            out.append(Outline(_short(ix.text_of(span)), kind, span, span))
        elif isinstance(st, S.Include):
            out.append(Outline(st.path, "include", span, span))
        elif isinstance(st, S.ModeDecl):
            detail = f"uses {st.uses}" if st.uses else ("halt" if st.halt else "")
            out.append(Outline(st.name.text, "mode", span, st.name.span, detail))
        elif isinstance(st, S.InitialDecl):
            out.append(Outline(f"initial {st.name.text}", "initial", span, st.name.span))
        elif isinstance(st, S.TransitionDecl):
            src = st.source.text if st.source is not None else "*"
            out.append(Outline(f"{src} -> {st.target.text}", "transition", span,
                               st.target.span, _short(ix.text_of(st.cond.span))))
        elif isinstance(name, S.Name):  # a statement kind added later: still listed
            out.append(Outline(name.text, type(st).__name__.lower(), span, name.span))
    return out
