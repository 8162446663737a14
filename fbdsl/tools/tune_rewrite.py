"""``tuned.rules``: the input file with only the tuned constants' values replaced in place.

Each value is replaced at the span of its value expression (``ir.ConstSite``), so comments,
layout, includes and every other character stay as they were (the spaces after a value
are widened or narrowed so that an aligned trailing comment keeps its column).  A header of comment lines,
each starting with ``HEADER_PREFIX``, names what was tuned; tuning a tuned file replaces
its old header instead of stacking a second one.  Text from the user (scenario names and
paths) reaches the header only through :func:`comment_text`.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import replace

from fbdsl import ir
from fbdsl.diagnostics import Span

HEADER_PREFIX = "# tuned: "


def comment_text(text: str) -> str:
    """``text`` made safe for one comment line: non-printable characters (newlines
    included) escaped as Python escapes, so nothing a user wrote can end the comment."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def _offset(line_starts: Sequence[int], line: int, col: int) -> int:
    return line_starts[line - 1] + col - 1


def replace_values(text: str, sites: Sequence[ir.ConstSite], values: Mapping[str, str]
                   ) -> str:
    """``text`` with the value expression of each site named in ``values`` replaced by its
    new text; every other character is kept."""
    starts = [0]
    for i, ch in enumerate(text):
        if ch == "\n":
            starts.append(i + 1)
    edits = []
    for site in sites:
        if site.name not in values:
            continue
        sp = site.span
        end_line = sp.end_line or sp.line
        a, b = _offset(starts, sp.line, sp.col), _offset(starts, end_line, sp.end_col)
        if not 0 <= a < b <= len(text):
            raise ValueError(f"span of constant '{site.name}' ({sp}) is outside the file")
        edits.append((a, b, values[site.name]))
    edits.sort()
    for (_, b, _), (a2, _, _) in itertools.pairwise(edits):
        if a2 < b:
            raise ValueError("overlapping constant spans")
    for a, b, new in reversed(edits):
        text = text[:a] + new + _realign(text[b:], len(new) - (b - a))
    return text


def _realign(rest: str, delta: int) -> str:
    """The text after a replaced value, its run of spaces widened or narrowed by ``delta``
    (keeping one) so that an aligned trailing comment stays in its column where it can."""
    spaces = len(rest) - len(rest.lstrip(" "))
    if not spaces or rest[spaces:spaces + 1] in ("", "\n", "\r"):
        return rest
    return " " * max(1, spaces - delta) + rest[spaces:]


def strip_header(text: str) -> str:
    """``text`` without a leading header written by an earlier tuning run."""
    lines = text.splitlines(keepends=True)
    i = 0
    while i < len(lines) and lines[i].startswith(HEADER_PREFIX.rstrip()):
        i += 1
    return "".join(lines[i:])


def header(lines: Sequence[str]) -> str:
    """The header comment block: one ``# tuned: ...`` line per entry, each escaped."""
    return "".join(f"{HEADER_PREFIX}{comment_text(line)}\n" for line in lines)


def tuned_text(text: str, sites: Sequence[ir.ConstSite], values: Mapping[str, str],
               header_lines: Sequence[str]) -> str:
    """The tuned file: ``header_lines`` on top of ``text`` with ``values`` in place."""
    old = strip_header(text)
    shift = text.count("\n", 0, len(text) - len(old))   # lines of the old header
    if shift:
        sites = [ir.ConstSite(s.name, _shifted(s.span, -shift), s.tune) for s in sites]
    return header(header_lines) + replace_values(old, sites, values)


def _shifted(span: Span, lines: int) -> Span:
    return replace(span, line=span.line + lines,
                   end_line=(span.end_line + lines) if span.end_line else 0)
