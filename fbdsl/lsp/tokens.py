"""A tolerant tokenizer of ``.rules`` text: works on any text (half-typed, broken), never
fails, and knows only what completion and diagnostics routing need (words, numbers, quoted
strings, comments, punctuation), with 1-based line/column positions like the front end's."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

_TOKEN = re.compile(r'(?P<string>"[^"\n]*"?)|(?P<comment>#[^\n]*)'
                    r'|(?P<word>[A-Za-z_][A-Za-z_0-9]*)'
                    r'|(?P<number>(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?)'
                    r'|(?P<op>->|<=|>=|[^\sA-Za-z_0-9"#])|(?P<nl>\n)')


@dataclass(frozen=True, slots=True)
class Token:
    kind: str              # string | word | number | op
    text: str
    offset: int            # index into the text
    line: int
    col: int

    @property
    def end(self) -> int:
        return self.offset + len(self.text)


def tokenize(text: str, start: int = 0, end: int | None = None) -> Iterator[Token]:
    """Tokens of ``text[start:end]`` (comments skipped); positions refer to all of ``text``."""
    line = text.count("\n", 0, start) + 1
    line_start = text.rfind("\n", 0, start) + 1
    for m in _TOKEN.finditer(text, start, len(text) if end is None else end):
        kind = m.lastgroup or "op"
        if kind == "nl":
            line += 1
            line_start = m.end()
            continue
        if kind == "comment":
            continue
        yield Token(kind, m.group(), m.start(), line, m.start() - line_start + 1)


def file_references(text: str) -> list[tuple[str, str, tuple[int, int, int, int]]]:
    """``(keyword, quoted path, (line, col, end_line, end_col))`` for every ``include "x"``
    (span: the statement) and ``uses "x"`` (span: the string) in ``text``."""
    out = []
    prev: Token | None = None
    for tok in tokenize(text):
        if (tok.kind == "string" and prev is not None and prev.kind == "word"
                and prev.text in ("include", "uses") and tok.text.endswith('"')
                and len(tok.text) >= 2):
            first = prev if prev.text == "include" else tok
            out.append((prev.text, tok.text[1:-1],
                        (first.line, first.col, tok.line, tok.col + len(tok.text))))
        prev = tok
    return out


def keyword_starts(text: str, keywords: frozenset[str]) -> list[tuple[int, int, int]]:
    """``(offset, line, col)`` of every occurrence of one of ``keywords`` as a word outside
    comments and strings (a faster :func:`tokenize` for just these words)."""
    rx = _keyword_regex(keywords)
    out = []
    line, line_start, last = 1, 0, 0
    for m in rx.finditer(text):
        if m.lastgroup != "kw":
            continue
        pos = m.start()
        nl = text.count("\n", last, pos)
        if nl:
            line += nl
            line_start = text.rfind("\n", last, pos) + 1
        last = pos
        out.append((pos, line, pos - line_start + 1))
    return out


_KEYWORD_RX: dict[frozenset[str], re.Pattern[str]] = {}


def _keyword_regex(keywords: frozenset[str]) -> re.Pattern[str]:
    rx = _KEYWORD_RX.get(keywords)
    if rx is None:
        words = "|".join(sorted(keywords, key=lambda w: (-len(w), w)))
        rx = re.compile(r'"[^"\n]*"?|#[^\n]*|[A-Za-z_0-9]*[0-9_][A-Za-z_0-9]*'
                        rf"|(?<![A-Za-z_0-9])(?P<kw>{words})(?![A-Za-z_0-9])")
        _KEYWORD_RX[keywords] = rx
    return rx
